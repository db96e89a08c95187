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

__all__ = [
    "save_figure",
    "plot_disturbances",
    "plot_paper_segmentation",
    "plot_reconstruction",
    "plot_reconstruction_comparison",
]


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


def _new_axes(ax: Any, figsize: tuple[float, float] = (10, 4)) -> tuple[Any, Any]:
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
        return fig, ax
    return ax.figure, ax


def plot_disturbances(t: Any, y: Any, truth: Any, ax: Any = None) -> Any:
    """The paper's Fig. 1: the disturbed trajectory over the sinusoidal base path, obstacle windows shaded."""
    fig, ax = _new_axes(ax)
    t, y = np.asarray(t), np.asarray(y)
    ax.plot(t, np.sin(t), color="0.6", lw=1.5, ls="--", label="base path sin(t)")
    ax.plot(t, y, color="C0", lw=0.8, label="disturbed trajectory (noise 0.1)")
    for index, (start, stop, factor) in enumerate(truth.windows):
        ax.axvspan(t[start], t[stop - 1], color="C3", alpha=0.15, label="obstacle window" if index == 0 else None)
        ax.text(t[(start + stop - 1) // 2], ax.get_ylim()[1] * 0.92, f"x{factor:+.2f}", ha="center", fontsize=8, color="C3")
    ax.set_xlabel("t [rad]")
    ax.set_ylabel("y")
    ax.set_title("Fig. 1 — trajectory with random obstacles (windows scaled by uniform(-1, 1))")
    ax.legend(loc="lower left", fontsize=8)
    return fig


def _change_point_lines(ax: Any, t: np.ndarray, detected: Any, truth: Any) -> None:
    for index, cp in enumerate(np.asarray(truth, dtype=int)):
        ax.axvline(t[cp], color="k", ls="--", lw=1.0, alpha=0.7, label="true change point" if index == 0 else None)
    for index, cp in enumerate(np.asarray(detected, dtype=int)):
        ax.axvline(t[cp], color="C3", lw=1.5, alpha=0.8, label="detected change point" if index == 0 else None)


def plot_paper_segmentation(
    t: Any,
    y: Any,
    peaks: Any,
    peak_labels: Any,
    baseline_change_points: Any,
    change_points: Any,
    labels: Any,
    true_change_points: Any,
) -> Any:
    """The paper's Fig. 2 and the project's segmentation, one above the other.

    Top: the paper's baseline, peaks of |y| coloured by their k-means cluster and the change
    points derived from them. Bottom: the project's segmentation, states as coloured spans.
    Both show the true change points dashed.
    """
    plt = _pyplot()
    t, y, peaks = np.asarray(t), np.asarray(y), np.asarray(peaks, dtype=int)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    top.plot(t, np.abs(y), color="0.5", lw=0.7, label="|y|")
    for cluster in np.unique(peak_labels):
        chosen = peaks[np.asarray(peak_labels) == cluster]
        top.scatter(t[chosen], np.abs(y[chosen]), s=18, color=f"C{int(cluster) % 10}", zorder=3, label=f"peak cluster {int(cluster)}")
    _change_point_lines(top, t, baseline_change_points, true_change_points)
    top.set_ylabel("|y|")
    top.set_title("Fig. 2 — paper baseline: find_peaks(|y|, height=std) + KMeans(3)")
    top.legend(loc="upper right", fontsize=7, ncol=3)
    labels = np.asarray(labels)
    bounds = np.concatenate([[0], np.asarray(change_points, dtype=int), [len(y)]])
    for start, stop in zip(bounds[:-1], bounds[1:]):
        bottom.axvspan(t[start], t[stop - 1], color=f"C{int(labels[start]) % 10}", alpha=0.18)
    bottom.plot(t, y, color="C0", lw=0.8, label="y")
    _change_point_lines(bottom, t, change_points, true_change_points)
    bottom.set_xlabel("t [rad]")
    bottom.set_ylabel("y")
    bottom.set_title("segpromp: spectral segmentation (eq. 2), states shaded")
    bottom.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    return fig


def plot_reconstruction(t: Any, y: Any, reconstruction: Any, std: Any, clean: Any = None, ax: Any = None, title: str | None = None) -> Any:
    """The paper's Fig. 3: original vs reconstructed trajectory with the ProMP ±2σ band."""
    fig, ax = _new_axes(ax)
    t, y, rec, std = (np.asarray(a, dtype=float).reshape(len(t)) for a in (t, y, reconstruction, std))
    ax.plot(t, y, color="0.55", lw=0.7, label="original (noisy)")
    if clean is not None:
        ax.plot(t, np.asarray(clean), color="k", lw=1.0, ls=":", label="clean")
    ax.fill_between(t, rec - 2 * std, rec + 2 * std, color="C1", alpha=0.25, label="ProMP ±2σ")
    ax.plot(t, rec, color="C1", lw=1.6, label="reconstruction")
    ax.set_xlabel("t [rad]")
    ax.set_ylabel("y")
    ax.set_title(title or "Fig. 3 — original vs reconstructed trajectory")
    ax.legend(loc="lower left", fontsize=8)
    return fig


def plot_reconstruction_comparison(t: Any, clean: Any, reconstructions: dict[str, Any], ax: Any = None) -> Any:
    """Reconstructions of several methods against the clean trajectory, with their errors in the legend."""
    plt = _pyplot()
    t, clean = np.asarray(t), np.asarray(clean)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    top.plot(t, clean, color="k", lw=1.2, label="clean trajectory")
    for index, (name, rec) in enumerate(reconstructions.items()):
        rec = np.asarray(rec).reshape(len(t))
        mse = float(np.mean((rec - clean) ** 2))
        top.plot(t, rec, color=f"C{index}", lw=1.0, label=f"{name} (MSE vs clean {mse:.4f})")
        bottom.plot(t, rec - clean, color=f"C{index}", lw=0.8, label=name)
    top.set_ylabel("y")
    top.set_title("Reconstruction: paper baseline vs segpromp")
    top.legend(loc="lower left", fontsize=8)
    bottom.axhline(0, color="k", lw=0.5)
    bottom.set_xlabel("t [rad]")
    bottom.set_ylabel("error")
    fig.tight_layout()
    return fig
