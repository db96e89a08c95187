"""The online-adaptation demonstration behind ``segpromp adapt``: disturbances no demonstration showed.

The ProMP is learned from demonstrations of the paper's base path ``sin(t)`` at amplitudes
between 0.7 and 1.3. The execution is then disturbed in a way none of them shows: an
obstacle halves the motion from 40 % of the way on (:func:`disturbed_paper_trajectory`, as
in the paper's Algorithm 2, where disturbances scale windows of the path). The
:class:`~segpromp.adapt.OnlineAdapter` lets its weights drift (``drift="auto"``), its
detector reports when the execution leaves the demonstrated distribution, and when a new
obstacle appears on the predicted path the remainder is re-planned around it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import check_int, check_random_state, check_real
from .adapt import OnlineAdapter
from .datasets import paper_trajectory
from .exceptions import ValidationError
from ._progress import progress
from .io import write_text
from .promp import ProMP

__all__ = ["amplitude_family", "disturbed_paper_trajectory", "disturbed_paper_family", "run_adapt_demo"]


def disturbed_paper_trajectory(
    num_points: int = 1000,
    onset: float = 0.4,
    factor: float = 0.5,
    noise_level: float = 0.1,
    random_state: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's trajectory (Algorithm 2, noise first) with one obstacle scaling it from ``onset`` on.

    Parameters
    ----------
    num_points : int
        Number of samples ``T``.
    onset : float
        Fraction of the movement at which the obstacle appears, in ``[0, 1]``.
    factor : float
        The factor that multiplies the trajectory from the onset to the end.
    noise_level : float
        Standard deviation of the Gaussian noise.
    random_state : None, int or RandomState
        Seed of the noise.

    Returns
    -------
    t : ndarray of shape (T,)
    y : ndarray of shape (T,)
        The noisy, disturbed execution.
    clean : ndarray of shape (T,)
        The same without noise.
    """
    onset = check_real(onset, "onset", minimum=0.0, maximum=1.0)
    factor = check_real(factor, "factor")
    t, y, truth = paper_trajectory(num_points=num_points, num_obstacles=0, noise_level=noise_level, random_state=random_state)
    scale = np.ones(t.size)
    scale[int(round(onset * t.size)) :] = factor
    return t, y * scale, truth.clean * scale


def disturbed_paper_family(
    n_demos: int = 40,
    num_points: int = 1000,
    onset_range: tuple[float, float] = (0.2, 0.55),
    noise_level: float = 0.1,
    random_state: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Demonstrations for :func:`disturbed_paper_trajectory`: onsets uniform in ``onset_range``,
    factors uniform in ``(-1, 1)`` as in the paper.

    Returns
    -------
    t : ndarray of shape (T,)
    Y : ndarray of shape (N, T)
    clean : ndarray of shape (N, T)
    """
    n_demos = check_int(n_demos, "n_demos", minimum=1)
    low = check_real(onset_range[0], "onset_range[0]", minimum=0.0, maximum=1.0)
    high = check_real(onset_range[1], "onset_range[1]", minimum=low, maximum=1.0)
    rng = check_random_state(random_state)
    runs = [
        disturbed_paper_trajectory(num_points, rng.uniform(low, high), rng.uniform(-1.0, 1.0), noise_level, rng)
        for _ in range(n_demos)
    ]
    return runs[0][0], np.stack([r[1] for r in runs]), np.stack([r[2] for r in runs])


def amplitude_family(
    n_demos: int = 40,
    num_points: int = 1000,
    amplitude_range: tuple[float, float] = (0.7, 1.3),
    noise_level: float = 0.1,
    random_state: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undisturbed demonstrations: the paper's ``sin(t)``, ``t ∈ [0, 4π]``, at amplitudes uniform in ``amplitude_range``.

    Returns
    -------
    t : ndarray of shape (T,)
    Y : ndarray of shape (N, T)
        The noisy demonstrations (Gaussian noise of standard deviation ``noise_level``).
    clean : ndarray of shape (N, T)
    """
    n_demos = check_int(n_demos, "n_demos", minimum=1)
    low = check_real(amplitude_range[0], "amplitude_range[0]")
    high = check_real(amplitude_range[1], "amplitude_range[1]", minimum=low)
    noise_level = check_real(noise_level, "noise_level", minimum=0.0)
    rng = check_random_state(random_state)
    t = np.linspace(0.0, 4.0 * np.pi, check_int(num_points, "num_points", minimum=2))
    clean = rng.uniform(low, high, (n_demos, 1)) * np.sin(t)[None]
    return t, clean + noise_level * rng.normal(size=clean.shape), clean


def _load_model(model: Any) -> ProMP:
    if isinstance(model, ProMP):
        return model
    if isinstance(model, (str, Path)):
        return ProMP.load(model)
    raise ValidationError(f"model must be None, a ProMP or the path of a ProMP file, got {type(model).__name__}")


def run_adapt_demo(
    model: Any = None,
    out_dir: str | Path = "results/adapt",
    animate: str | Path | None = None,
    random_state: Any = 0,
    verbose: bool = True,
    observed_fraction: float = 0.6,
    n_frames: int = 40,
) -> dict[str, Any]:
    """Adapt a ProMP online to a disturbed execution; write the figure (and a GIF) and summarise.

    Without ``model``, a ProMP (20 bases) is learned from 40 demonstrations of
    :func:`amplitude_family` and adapted to :func:`disturbed_paper_trajectory` (onset 0.4,
    factor 0.5, 1000 steps), a disturbance none of them shows. With a ``model`` (a ProMP or
    a model file), the execution is a sample of the model scaled by 0.5 from 40 % of the
    movement on, plus its observation noise. Each step is folded in with an
    :class:`~segpromp.adapt.OnlineAdapter` (``drift="auto"``); after ``observed_fraction``
    of the steps, the predicted remainder is compared with the truth, against the
    unadapted prediction and exact conditioning. Then an obstacle appears that the predicted
    remainder reaches into (an interval of half-width 0.1 of the first dimension, centred
    0.05 below its lowest point), and :meth:`~segpromp.adapt.OnlineAdapter.avoid` re-plans
    the remainder around it.

    Parameters
    ----------
    model : None, ProMP or path
        The model to adapt (default: learned from the built-in family).
    out_dir : str or Path
        Folder for ``adapt.png`` (the state after ``observed_fraction``; first dimension)
        and ``adapt_summary.json``.
    animate : str or Path, optional
        Also write the step-by-step animation to this GIF.
    random_state : None, int or RandomState
        Seed of the demonstrations and the execution.
    verbose : bool
        Progress lines on stderr.
    observed_fraction : float
        Fraction of the execution observed before the remainder is scored, in ``(0, 1)``.
    n_frames : int
        Frames of the animation.

    Returns
    -------
    dict
        ``rmse_prior``, ``rmse_exact`` and ``rmse_adapted`` (remainder, against the noise-free
        execution), ``improvement`` (prior over adapted), the drift rate chosen, the phase at
        which the detector first fired, the re-planned remainder's clearance, update latency
        ``update_us_median`` / ``update_us_p99``, and the paths written.
    """
    observed_fraction = check_real(observed_fraction, "observed_fraction", minimum=0.0, maximum=1.0, strict=True)
    if observed_fraction >= 1.0:
        raise ValidationError(f"observed_fraction must be < 1, got {observed_fraction}")
    n_frames = check_int(n_frames, "n_frames", minimum=2)
    if animate is not None:
        from .plotting import animation_path

        animate = animation_path(animate)  # a bad name fails before anything is written
    rng = check_random_state(random_state)
    out_dir = Path(out_dir)

    def say(message: str) -> None:
        if verbose:
            print(f"[segpromp adapt] {message}", file=sys.stderr, flush=True)

    if model is None:
        say("learning a ProMP from 40 undisturbed demonstrations of amplitudes 0.7-1.3")
        _, Y, _ = amplitude_family(40, 1000, random_state=rng)
        promp = ProMP(n_basis=20).fit(Y[:, :, None])
        _, executed, clean = disturbed_paper_trajectory(1000, onset=0.4, factor=0.5, random_state=rng)
        executed, clean = executed[:, None], clean[:, None]
        source = "built-in paper trajectory, halved from 40 % on (no demonstration shows it)"
    else:
        promp = _load_model(model)
        n_steps = 500
        phases = np.linspace(0.0, 1.0, n_steps)
        scale = np.where(phases >= 0.4, 0.5, 1.0)[:, None]
        clean = promp.sample(1, phases, random_state=rng)[0] * scale
        executed = clean + rng.normal(size=clean.shape) * np.sqrt(promp.noise_var_)
        source = str(model) if isinstance(model, (str, Path)) else "given ProMP"
    n_steps = executed.shape[0]
    z = np.linspace(0.0, 1.0, n_steps)
    n_observed = int(round(observed_fraction * n_steps))
    frame_at = set(np.linspace(1, n_observed, n_frames).round().astype(int).tolist())

    prior = (promp.mean(z)[:, 0], np.sqrt(promp.var(z, noise=True)[:, 0]))
    adapter, exact = OnlineAdapter(promp, drift="auto"), OnlineAdapter(promp)
    frames: list[tuple[int, np.ndarray, np.ndarray]] = []
    latencies = np.empty(n_steps)
    snapshot = None
    bar = progress(n_observed, "segpromp adapt: online updates", enabled=verbose, unit="step")
    for i in range(n_steps):
        start = time.perf_counter_ns()
        adapter.update(z[i], executed[i])
        latencies[i] = (time.perf_counter_ns() - start) / 1e3
        if i < n_observed:
            exact.update(z[i], executed[i])
            bar.update()
        if i + 1 in frame_at or i + 1 == n_observed:
            state = (i + 1, adapter.mean(z)[:, 0], np.sqrt(adapter.var(z, noise=True)[:, 0]))
            if i + 1 in frame_at:
                frames.append(state)
            if i + 1 == n_observed:
                snapshot = (state, adapter.mean(z[n_observed:]), adapter.drift_, list(adapter.events_))
                break
    bar.close()
    (_, post_mean, post_std), remainder, drift_rate, events = snapshot
    truth = clean[n_observed:]
    rmse_prior = float(np.sqrt(np.mean((promp.mean(z[n_observed:]) - truth) ** 2)))
    rmse_exact = float(np.sqrt(np.mean((exact.mean(z[n_observed:]) - truth) ** 2)))
    rmse_adapted = float(np.sqrt(np.mean((remainder - truth) ** 2)))

    # an obstacle appears under the lowest point of the predicted remainder (an interval of the
    # first dimension that it reaches into by half its width): re-plan the remainder around it
    rest = z[n_observed - 1 :]
    predicted_rest = adapter.mean(rest)[:, 0]
    center = float(predicted_rest.min()) - 0.05
    replanned = adapter.avoid([center], 0.1, z_now=float(z[n_observed - 1]))
    replanned_rest = replanned.mean(rest)[:, 0]
    clearance = float(np.min(np.abs(replanned_rest - center)) - 0.1)
    summary: dict[str, Any] = {
        "source": source,
        "n_steps": n_steps,
        "n_dims": int(promp.n_dims_),
        "observed_fraction": observed_fraction,
        "rmse_prior": rmse_prior,
        "rmse_exact": rmse_exact,
        "rmse_adapted": rmse_adapted,
        "improvement": rmse_prior / max(rmse_adapted, np.finfo(float).tiny),
        "drift": drift_rate,
        "detector_first_fired_at": events[0][0] if events else None,
        "disturbance_onset": 0.4,
        "obstacle": {"center": center, "half_width": 0.1, "replanned_clearance": clearance},
        "update_us_median": float(np.median(latencies[:n_observed])),
        "update_us_p99": float(np.percentile(latencies[:n_observed], 99)),
    }

    from .plotting import animate_adaptation, plot_adaptation, save_figure

    alarms = [e[0] for e in events]
    drawn = (rest, replanned_rest, (center - 0.1, center + 0.1))
    fig = plot_adaptation(z, executed[:, 0], n_observed, prior, (post_mean, post_std), truth=clean[:, 0], events=alarms, replanned=drawn)
    summary["png"] = str(save_figure(fig, out_dir / "adapt.png"))
    summary["gif"] = None
    if animate is not None:
        say(f"writing the animation ({len(frames)} frames)")
        summary["gif"] = str(
            animate_adaptation(z, executed[:, 0], frames, animate, prior, truth=clean[:, 0], events=alarms, replanned=drawn)
        )
    write_text(out_dir / "adapt_summary.json", json.dumps(summary, indent=2) + "\n")
    say(
        f"remainder after {observed_fraction:.0%}: RMSE {rmse_adapted:.3f} adapted vs {rmse_prior:.3f} "
        f"unadapted ({summary['improvement']:.1f}x) and {rmse_exact:.3f} by exact conditioning; detector fired at "
        f"{summary['detector_first_fired_at']}; re-planned clearance {clearance:.3f}"
    )
    return summary
