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
from .exceptions import ValidationError

__all__ = [
    "figure_path",
    "animation_path",
    "save_figure",
    "plot_promp",
    "plot_adaptation",
    "animate_adaptation",
    "plot_avoidance",
    "plot_disturbances",
    "plot_paper_segmentation",
    "plot_reconstruction",
    "plot_reconstruction_comparison",
    "plot_conditioning",
    "plot_segmentation",
    "plot_embedding",
    "plot_skill",
    "plot_skill_rollout",
]


def _pyplot() -> Any:
    matplotlib = require("matplotlib", "plot", "Plotting")
    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_path(path: str | Path) -> Path:
    """The file a figure is written to: no suffix becomes ``.png``; a format matplotlib cannot write is refused.

    Call it before any work, so that a bad name fails early and leaves no file behind.
    """
    require("matplotlib", "plot", "Plotting")
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(path)
    if not path.suffix:
        return path.with_suffix(".png")
    formats = FigureCanvasBase.get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in formats:
        raise ValidationError(
            f"cannot write a figure as {path.suffix!r} ({path}); use one of {', '.join('.' + f for f in sorted(formats))}"
        )
    return path


def animation_path(path: str | Path) -> Path:
    """The file an animation is written to: a ``.gif`` (pillow); anything else is refused."""
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValidationError(f"animations are written as GIF: the name must end in .gif, got {str(path)!r}")
    return path


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (see :func:`figure_path`; parent folders created) and close it; returns the path written."""
    from .io import atomic_path

    plt = _pyplot()
    path = figure_path(path)
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=dpi, bbox_inches="tight", format=path.suffix.lstrip(".").lower())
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

    Top: the paper's baseline, peaks of ``|y|`` coloured by their k-means cluster and the change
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
    top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    labels = np.asarray(labels)
    bounds = np.concatenate([[0], np.asarray(change_points, dtype=int), [len(y)]])
    for start, stop in zip(bounds[:-1], bounds[1:]):
        bottom.axvspan(t[start], t[stop - 1], color=f"C{int(labels[start]) % 10}", alpha=0.18)
    bottom.plot(t, y, color="C0", lw=0.8, label="y")
    _change_point_lines(bottom, t, change_points, true_change_points)
    bottom.set_xlabel("t [rad]")
    bottom.set_ylabel("y")
    bottom.set_title("segpromp: spectral segmentation (eq. 2), states shaded")
    bottom.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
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


def _band(ax: Any, z: np.ndarray, mean: np.ndarray, std: np.ndarray, color: Any, label: str, alpha: float = 0.2) -> None:
    ax.fill_between(z, mean - 2 * std, mean + 2 * std, color=color, alpha=alpha, lw=0, label=f"{label} ±2σ")
    ax.plot(z, mean, color=color, lw=1.8, label=f"{label} mean")


def plot_promp(
    promp: Any,
    z: Any = None,
    n_samples: int = 0,
    noise: bool = False,
    ax: Any = None,
    label: str = "ProMP",
    random_state: Any = 0,
) -> Any:
    """A ProMP over phase: mean ± 2σ per dimension (paper eq. 4), optionally with sample trajectories.

    ``noise=True`` includes the observation noise ε in the band and the samples.
    """
    from ._validation import check_phase

    fig, ax = _new_axes(ax)
    phases = check_phase(z, default_steps=200)
    mean, std = promp.mean(phases), np.sqrt(promp.var(phases, noise=noise))
    samples = promp.sample(n_samples, phases, random_state=random_state, noise=noise) if n_samples else None
    for d in range(mean.shape[1]):
        name = label if mean.shape[1] == 1 else f"{label} dim {d}"
        _band(ax, phases, mean[:, d], std[:, d], f"C{d}", name)
        if samples is not None:
            ax.plot(phases, samples[:, :, d].T, color=f"C{d}", lw=0.6, alpha=0.5)
    ax.set_xlabel("phase z")
    ax.set_ylabel("value")
    ax.legend(loc="best", fontsize="small")
    return fig


def _draw_adaptation(
    ax: Any,
    z: np.ndarray,
    executed: np.ndarray,
    n_observed: int,
    prior: tuple[np.ndarray, np.ndarray],
    posterior: tuple[np.ndarray, np.ndarray],
    truth: np.ndarray | None,
    events: np.ndarray | None = None,
    replanned: tuple[np.ndarray, np.ndarray, tuple[float, float]] | None = None,
) -> None:
    ax.clear()
    _band(ax, z, prior[0], prior[1], "0.5", "prior", alpha=0.15)
    _band(ax, z, posterior[0], posterior[1], "C1", "adapted")
    if truth is not None:
        ax.plot(z, truth, color="k", lw=0.8, ls="--", label="true execution")
    ax.plot(z[:n_observed], executed[:n_observed], ".", color="C0", ms=2, label="observed")
    ax.axvline(z[max(n_observed - 1, 0)], color="C0", lw=0.8)
    seen = [] if events is None else [e for e in events if e <= z[max(n_observed - 1, 0)]]
    if seen:
        ax.plot(seen, np.full(len(seen), min(prior[0].min() - 2 * prior[1].max(), executed.min())), "|", color="C3",
                ms=10, label="detector fired")
    if replanned is not None:
        rest, mean, (low, high) = replanned
        ax.fill_between([rest[0], rest[-1]], low, high, color="C3", alpha=0.2, lw=0, label="obstacle")
        ax.plot(rest, mean, color="C2", lw=2.0, label="re-planned remainder")
    ax.set_xlabel("phase z")
    ax.set_ylabel("value")
    ax.set_title(f"online adaptation: {n_observed} of {len(z)} steps observed")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")  # beside the plot: it covers no data


def plot_adaptation(
    z: Any,
    executed: Any,
    n_observed: int,
    prior: tuple[Any, Any],
    posterior: tuple[Any, Any],
    truth: Any = None,
    ax: Any = None,
    events: Any = None,
    replanned: tuple[Any, Any, tuple[float, float]] | None = None,
) -> Any:
    """One frame of the dynamic trajectory visualisation: the part of the execution observed so
    far, the prior prediction and the adapted prediction (``(mean, std)`` pairs of ``(T,)``
    arrays) with their ±2σ bands, and optionally the true execution, the phases where the
    disturbance detector fired (``events``) and a re-planned remainder
    ``(phases, mean, (low, high))`` around an obstacle interval."""
    fig, ax = _new_axes(ax)
    _draw_adaptation(
        ax,
        np.asarray(z),
        np.asarray(executed),
        int(n_observed),
        (np.asarray(prior[0]), np.asarray(prior[1])),
        (np.asarray(posterior[0]), np.asarray(posterior[1])),
        None if truth is None else np.asarray(truth),
        None if events is None else np.asarray(events, dtype=float),
        None if replanned is None else (np.asarray(replanned[0]), np.asarray(replanned[1]), replanned[2]),
    )
    return fig


def animate_adaptation(
    z: Any,
    executed: Any,
    frames: list[tuple[int, Any, Any]],
    path: str | Path,
    prior: tuple[Any, Any],
    truth: Any = None,
    fps: int = 8,
    events: Any = None,
    replanned: tuple[Any, Any, tuple[float, float]] | None = None,
) -> Path:
    """Write the dynamic trajectory visualisation as an animated GIF (pillow).

    ``frames`` is a list of ``(n_observed, mean, std)``: after ``n_observed`` steps, the adapted
    prediction over all phases ``z``. Each frame marks the detector's ``events`` so far; the
    last one also shows the ``replanned`` remainder, as in :func:`plot_adaptation`. Returns
    the path written.
    """
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    require("PIL", "plot", "Writing GIF animations")
    z, executed = np.asarray(z), np.asarray(executed)
    prior_arrays = (np.asarray(prior[0]), np.asarray(prior[1]))
    truth_array = None if truth is None else np.asarray(truth)
    low = min(executed.min(), (prior_arrays[0] - 2 * prior_arrays[1]).min())
    high = max(executed.max(), (prior_arrays[0] + 2 * prior_arrays[1]).max())
    fig, ax = plt.subplots(figsize=(10, 4))
    fig.subplots_adjust(right=0.76)  # room for the legend beside the plot

    event_array = None if events is None else np.asarray(events, dtype=float)

    def draw(index: int) -> list[Any]:
        n_observed, mean, std = frames[index]
        last = replanned if index == len(frames) - 1 else None
        _draw_adaptation(ax, z, executed, n_observed, prior_arrays, (np.asarray(mean), np.asarray(std)), truth_array, event_array, last)
        ax.set_ylim(low - 0.1 * (high - low), high + 0.1 * (high - low))
        return []

    from .io import atomic_path

    path = animation_path(path)
    with atomic_path(path) as temporary:
        FuncAnimation(fig, draw, frames=len(frames), blit=False).save(temporary, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


def plot_avoidance(
    original: Any,
    adapted: Any,
    centers: Any,
    radii: Any,
    margin: float = 0.0,
    z: Any = None,
    ax: Any = None,
) -> Any:
    """Obstacle avoidance: original and adapted mean with their ±2σ bands, and the obstacles.

    2-D (and higher) models are drawn in the plane of the first two dimensions, the bands as
    2σ ellipses at a few phases; 1-D models over phase, the obstacles as intervals.
    """
    from ._validation import check_phase

    fig, ax = _new_axes(ax, figsize=(6, 5))
    from matplotlib.patches import Circle, Ellipse

    phases = check_phase(z, default_steps=200)
    c = np.atleast_2d(np.asarray(centers, dtype=float))
    r = np.broadcast_to(np.asarray(radii, dtype=float), (c.shape[0],))
    models = [(original, "0.4", "original"), (adapted, "C1", "adapted")]
    if c.shape[1] == 1:
        for model, color, name in models:
            _band(ax, phases, model.mean(phases)[:, 0], np.sqrt(model.var(phases)[:, 0]), color, name)
        for index, (center, radius) in enumerate(zip(c[:, 0], r)):
            ax.axhspan(center - radius, center + radius, color="C3", alpha=0.3, label="obstacle" if index == 0 else None)
            if margin > 0:
                ax.axhspan(center - radius - margin, center + radius + margin, color="C3", alpha=0.1)
        ax.set_xlabel("phase z")
        ax.set_ylabel("value")
    else:
        marks = np.linspace(0, len(phases) - 1, 15).astype(int)
        for model, color, name in models:
            mean, cov = model.mean(phases), model.cov(phases)
            ax.plot(mean[:, 0], mean[:, 1], color=color, lw=1.8, label=f"{name} mean")
            for count, i in enumerate(marks):
                evals, evecs = np.linalg.eigh(cov[i, :2, :2])
                angle = np.degrees(np.arctan2(evecs[1, 1], evecs[0, 1]))
                width, height = 4 * np.sqrt(np.maximum(evals[::-1], 0))
                ax.add_patch(Ellipse(mean[i, :2], width, height, angle=angle, color=color, alpha=0.15, lw=0,
                                     label=f"{name} ±2σ" if count == 0 else None))
        for index, (center, radius) in enumerate(zip(c, r)):
            ax.add_patch(Circle(center[:2], radius, color="C3", alpha=0.4, label="obstacle" if index == 0 else None))
            if margin > 0:
                ax.add_patch(Circle(center[:2], radius + margin, color="C3", alpha=0.1, lw=0))
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.set_xlabel("dimension 0")
        ax.set_ylabel("dimension 1")
    ax.legend(loc="best", fontsize="small")
    return fig


def plot_conditioning(
    prior: Any,
    posterior: Any,
    demos: list[Any] | None = None,
    phases: list[Any] | None = None,
    via_z: Any = None,
    via_y: Any = None,
    z: Any = None,
    names: list[str] | None = None,
) -> Any:
    """Prior and conditioned ProMP, one panel per dimension: demonstrations, both ±2σ bands, via-points."""
    from ._validation import check_phase

    plt = _pyplot()
    phase = check_phase(z, default_steps=200)
    n_dims = prior.n_dims_
    fig, axes = plt.subplots(n_dims, 1, figsize=(9, 2.8 * n_dims), sharex=True, squeeze=False)
    prior_mean, prior_std = prior.mean(phase), np.sqrt(prior.var(phase))
    post_mean, post_std = posterior.mean(phase), np.sqrt(posterior.var(phase))
    for d, ax in enumerate(axes[:, 0]):
        for index, demo in enumerate(demos or []):
            demo_z = np.linspace(0, 1, len(demo)) if phases is None else np.asarray(phases[index])
            ax.plot(demo_z, np.asarray(demo)[:, d], color="0.7", lw=0.7, label="demonstrations" if index == 0 else None)
        _band(ax, phase, prior_mean[:, d], prior_std[:, d], "C0", "prior", alpha=0.15)
        _band(ax, phase, post_mean[:, d], post_std[:, d], "C3", "conditioned", alpha=0.25)
        if via_z is not None:
            ax.scatter(np.atleast_1d(via_z), np.atleast_2d(via_y)[:, d], color="k", marker="x", s=60, zorder=4, label="via-points")
        ax.set_ylabel(names[d] if names else f"dim {d}")
    axes[0, 0].legend(loc="best", fontsize="small", ncol=2)
    axes[-1, 0].set_xlabel("phase z")
    fig.tight_layout()
    return fig


def plot_segmentation(
    signal: Any,
    change_points: Any,
    labels: Any = None,
    true_change_points: Any = None,
    t: Any = None,
    ax: Any = None,
) -> Any:
    """A (multi-dimensional) recording with its segmentation.

    Every channel is drawn (z-scored, so channels in different units share the axis);
    segments are shaded by state when ``labels`` (``(T,)``) is given; detected change
    points are solid black lines, true ones dashed red lines.
    """
    from ._validation import check_change_points, check_labels, check_times, check_trajectory

    x = check_trajectory(signal, "signal")
    n = x.shape[0]
    time = np.arange(n) if t is None else check_times(t, n)
    detected = check_change_points(change_points, n)
    truth = None if true_change_points is None else check_change_points(true_change_points, n, "true_change_points")
    lab = None if labels is None else check_labels(labels, n_steps=n)
    fig, ax = _new_axes(ax)
    sd = x.std(axis=0)
    scaled = (x - x.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
    if lab is not None:
        bounds = np.concatenate([[0], np.flatnonzero(lab[1:] != lab[:-1]) + 1, [n]])
        seen: set[int] = set()
        for a, b in zip(bounds[:-1], bounds[1:]):
            state = int(lab[a])
            ax.axvspan(time[a], time[b - 1], color=f"C{state % 10}", alpha=0.15, lw=0,
                       label=None if state in seen else f"state {state}")
            seen.add(state)
    for d in range(x.shape[1]):
        ax.plot(time, scaled[:, d], lw=0.8, color="0.25" if x.shape[1] == 1 else None,
                label=f"dim {d}" if x.shape[1] <= 8 else None)
    for i, c in enumerate(detected):
        ax.axvline(time[c], color="k", lw=1.2, label="detected" if i == 0 else None)
    if truth is not None:
        for i, c in enumerate(truth):
            ax.axvline(time[c], color="red", ls="--", lw=1.2, label="true" if i == 0 else None)
    ax.set_xlabel("time step" if t is None else "time")
    ax.set_ylabel("z-scored signal")
    ax.legend(loc="upper right", fontsize="small", ncol=3)
    return fig


def plot_embedding(hidden_states: Any, labels: Any, ax: Any = None) -> Any:
    """The hidden states projected on their first two principal components, coloured by state."""
    fig, ax = _new_axes(ax, figsize=(6, 5))
    h = np.asarray(hidden_states, dtype=np.float64)
    lab = np.asarray(labels).reshape(-1)
    if h.ndim != 2 or lab.shape[0] != h.shape[0]:
        from .exceptions import ValidationError

        raise ValidationError(f"labels must have one entry per row of the 2-D hidden_states {h.shape}, got {lab.shape[0]}")
    centred = h - h.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    proj = centred @ vt[:2].T
    if proj.shape[1] == 1:
        proj = np.column_stack([proj, np.zeros(len(proj))])
    for state in np.unique(lab):
        pick = lab == state
        ax.scatter(proj[pick, 0], proj[pick, 1], s=6, color=f"C{int(state) % 10}", label=f"state {int(state)}")
    ax.set_xlabel("principal component 1")
    ax.set_ylabel("principal component 2")
    ax.legend(loc="best", fontsize="small")
    return fig


def _phase_graph_axes(ax: Any, graph: Any, kinds: list[str]) -> None:
    """The learned task as a row of phase boxes, with the state graph's transition counts as text."""
    ax.set_axis_off()
    n = len(graph.order)
    for i, state in enumerate(graph.order):
        ax.text(i, 0.6, f"phase {i}\nstate {state}\n{kinds[i]}", ha="center", va="center", fontsize=9,
                bbox={"boxstyle": "round", "facecolor": f"C{i % 10}", "alpha": 0.3})
        if i + 1 < n:
            ax.annotate("", xy=(i + 0.62, 0.6), xytext=(i + 0.38, 0.6), arrowprops={"arrowstyle": "->"})
    edges = [f"{a}→{graph.states[j]}: {int(c)}" for i, a in enumerate(graph.states) for j, c in enumerate(graph.transitions[i]) if c]
    starts = ", ".join(f"{s}: {int(c)}" for s, c in zip(graph.states, graph.starts) if c)
    ends = ", ".join(f"{s}: {int(c)}" for s, c in zip(graph.states, graph.ends) if c)
    ax.text((n - 1) / 2, 0.05, f"transitions {'; '.join(edges) or 'none'}   |   starts {starts}   |   ends {ends}",
            ha="center", va="center", fontsize=8)
    ax.set_xlim(-0.6, n - 0.4)
    ax.set_ylim(-0.1, 1.0)


def plot_skill(skill: Any, dims: Any = None) -> Any:
    """Each phase's primitive (mean ± 2σ of every dimension over the phase's typical duration) and the phase graph.

    ``dims`` chooses the columns drawn (default: at most the first three). Quaternion columns
    are drawn as the quaternion components.
    """
    plt = _pyplot()
    from ._validation import check_fitted

    check_fitted(skill, "primitives_")
    columns = list(range(min(3, skill.n_dims_))) if dims is None else [int(d) for d in dims]
    n = skill.n_phases_
    fig = plt.figure(figsize=(max(8, 3.2 * n), 2.2 * len(columns) + 1.6))
    grid = fig.add_gridspec(len(columns) + 1, n, height_ratios=[1.0] * len(columns) + [0.7])
    for phase in range(n):
        run = skill.generate(phases=[phase])
        for row, d in enumerate(columns):
            ax = fig.add_subplot(grid[row, phase])
            _band(ax, run.t, run.trajectory[:, d], run.std[:, d], f"C{phase % 10}", f"dim {d}")
            if row == 0:
                ax.set_title(f"phase {phase} (state {skill.phase_order_.order[phase]}, {skill.kinds_[phase]})", fontsize=9)
            if phase == 0:
                ax.set_ylabel(f"dim {d}")
            if row == len(columns) - 1:
                ax.set_xlabel("time in phase")
    _phase_graph_axes(fig.add_subplot(grid[-1, :]), skill.phase_order_, skill.kinds_)
    fig.tight_layout()
    return fig


def plot_skill_rollout(demos: Any, rollout: Any, dims: Any = None, title: str | None = None) -> Any:
    """Demonstrations (grey) and a generated rollout coloured by phase, per dimension over time, with its ±2σ band."""
    plt = _pyplot()
    columns = list(range(min(3, rollout.trajectory.shape[1]))) if dims is None else [int(d) for d in dims]
    fig, axes = plt.subplots(len(columns), 1, figsize=(10, 2.2 * len(columns)), sharex=True, squeeze=False)
    for ax, d in zip(axes[:, 0], columns):
        for i, demo in enumerate(demos):
            demo = np.asarray(demo)
            ax.plot(np.arange(len(demo)) * (rollout.t[-1] / max(len(rollout.t) - 1, 1)), demo[:, d], color="0.7", lw=0.7,
                    label="demonstrations" if i == 0 else None)
        for phase in np.unique(rollout.phases):
            mask = rollout.phases == phase
            t, y, s = rollout.t[mask], rollout.trajectory[mask, d], rollout.std[mask, d]
            ax.fill_between(t, y - 2 * s, y + 2 * s, color=f"C{phase % 10}", alpha=0.2, lw=0)
            ax.plot(t, y, color=f"C{phase % 10}", lw=1.5, label=f"rollout, phase {phase}")
        ax.set_ylabel(f"dim {d}")
    axes[0, 0].legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    axes[-1, 0].set_xlabel("time")
    if title:
        axes[0, 0].set_title(title)
    fig.tight_layout()
    return fig
