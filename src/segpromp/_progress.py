"""A small progress display on stderr for long-running commands."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Stages:
    """Numbered stage messages with elapsed time: ``[2/5] segmenting ... (1.3 s)``.

    Parameters
    ----------
    total : int
        Number of stages.
    enabled : bool
        Print nothing when False.
    stream : file, optional
        Where to write (default: stderr).
    """

    def __init__(self, total: int, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.total = total
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.count = 0
        self.start = time.perf_counter()

    def step(self, message: str) -> None:
        """Announce the next stage."""
        self.count += 1
        if self.enabled:
            elapsed = time.perf_counter() - self.start
            print(f"[{self.count}/{self.total}] {message} ({elapsed:.1f} s)", file=self.stream, flush=True)
