"""Progress display for long-running work, through tqdm.

On a terminal it is tqdm's live bar. When stderr is not a terminal (a log file, CI, a
batch worker) there are no ``\\r`` frames: each display is a line of its own, at most one
per 10 % of the work (plus the first and the last). ``enabled=False`` (``verbose=False``,
``--quiet``) shows nothing. tqdm is imported only here, when a display is made, so
``import segpromp`` stays light.
"""

from __future__ import annotations

import math
import sys
from typing import Any, TextIO

__all__ = ["progress", "Stages"]


class _Lines:
    """A stream for tqdm that writes each refresh as one line instead of overwriting it with ``\\r``."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.shown = ""  # the part before the timings of the last line written

    def write(self, text: str) -> None:
        line = text.replace("\r", "").strip()
        progress_part = line.split(" [", 1)[0]
        if line and progress_part != self.shown:  # tqdm's closing refresh repeats the last count
            self.stream.write(line + "\n")
            self.shown = progress_part

    def flush(self) -> None:
        self.stream.flush()


def progress(total: int, description: str, enabled: bool = True, unit: str = "it", stream: TextIO | None = None) -> Any:
    """A tqdm bar over ``total`` steps of ``description`` (call ``update``/``set_postfix_str``, then ``close``).

    Parameters
    ----------
    total : int
        Number of steps.
    description : str
        What is being done.
    enabled : bool
        Show nothing when False.
    unit : str
        Name of one step.
    stream : file, optional
        Where to write (default: stderr at the time of the call).
    """
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    terminal = bool(getattr(stream, "isatty", lambda: False)())
    common = dict(total=total, desc=description, unit=unit, disable=not enabled, leave=True)
    if terminal:
        return tqdm(file=stream, dynamic_ncols=True, **common)
    # a log: one plain line per tenth of the work, never a carriage return
    return tqdm(file=_Lines(stream), miniters=max(1, math.ceil(total / 10)), mininterval=0.0, maxinterval=float("inf"),
                ncols=80, ascii=True, **common)


class Stages:
    """Named stages of one job on a :func:`progress` bar: ``step(message)`` starts the next one."""

    def __init__(self, total: int, description: str, enabled: bool = True) -> None:
        self._bar = progress(total, description, enabled=enabled, unit="stage")
        self._started = False

    def step(self, message: str) -> None:
        """Count the stage that ran (if any) and show the next one."""
        self._bar.set_postfix_str(message, refresh=not self._started)
        if self._started:
            self._bar.update()
        self._started = True

    def close(self) -> None:
        """Count the last stage and end the display."""
        if self._started:
            self._bar.update()
        self._bar.close()
