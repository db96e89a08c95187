"""Matplotlib figures. matplotlib is imported inside the functions (extra ``segpromp[plot]``).

Every function draws into a new figure (or the ``ax`` given), labels its axes, adds a
legend where there is more than one series, and returns the figure; ``save_figure``
writes it as a PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._optional import require

__all__ = ["save_figure"]


def _pyplot() -> Any:
    matplotlib = require("matplotlib", "plot", "Plotting")
    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (parent folders created) and close it; returns the path."""
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path
