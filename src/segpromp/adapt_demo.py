"""The online-adaptation demonstration behind ``segpromp adapt``: disturbed paper trajectories.

The paper's disturbances (Algorithm 2) multiply a window of the sinusoid by a factor drawn
from ``uniform(-1, 1)``. Here an obstacle that appears during the movement scales
everything from its onset to the end, so that what was observed says something about what
is still to come. A ProMP learned from such executions knows *that* an obstacle may scale
the rest of the motion; :class:`~segpromp.adapt.OnlineAdapter` infers online *when* and
*by how much* in the execution at hand.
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
from .promp import ProMP

__all__ = ["disturbed_paper_trajectory", "disturbed_paper_family", "run_adapt_demo"]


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

    Without ``model``, a ProMP (20 bases) is learned from 40 executions of
    :func:`disturbed_paper_family` and adapted to :func:`disturbed_paper_trajectory`
    (onset 0.4, factor 0.5, 1000 steps). With a ``model`` (a ProMP or a model file), the
    execution is a sample of the model scaled by 0.5 from 40% of the movement on, plus its
    observation noise. Each step is folded in with :class:`~segpromp.adapt.OnlineAdapter`;
    after ``observed_fraction`` of the steps, the predicted remainder is compared with the
    truth, against the unadapted prediction.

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
        ``rmse_prior`` and ``rmse_adapted`` (remainder, against the noise-free execution),
        their ratio ``improvement``, update latency ``update_us_median`` / ``update_us_p99``,
        and the paths written.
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
        say("learning a ProMP from 40 disturbed paper trajectories")
        _, Y, _ = disturbed_paper_family(40, 1000, random_state=rng)
        promp = ProMP(n_basis=20).fit(Y[:, :, None])
        _, executed, clean = disturbed_paper_trajectory(1000, onset=0.4, factor=0.5, random_state=rng)
        executed, clean = executed[:, None], clean[:, None]
        source = "built-in disturbed paper trajectory"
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
    frame_at = set(np.linspace(1, n_steps, n_frames).round().astype(int).tolist())

    prior = (promp.mean(z)[:, 0], np.sqrt(promp.var(z, noise=True)[:, 0]))
    adapter = OnlineAdapter(promp)
    frames: list[tuple[int, np.ndarray, np.ndarray]] = []
    latencies = np.empty(n_steps)
    snapshot = None
    say(f"adapting online to {n_steps} steps")
    for i in range(n_steps):
        start = time.perf_counter_ns()
        adapter.update(z[i], executed[i])
        latencies[i] = (time.perf_counter_ns() - start) / 1e3
        if i + 1 in frame_at or i + 1 == n_observed:
            state = (i + 1, adapter.mean(z)[:, 0], np.sqrt(adapter.var(z, noise=True)[:, 0]))
            if i + 1 in frame_at:
                frames.append(state)
            if i + 1 == n_observed:
                snapshot = (state, adapter.mean(z[n_observed:]))

    (_, post_mean, post_std), remainder = snapshot
    truth = clean[n_observed:]
    rmse_prior = float(np.sqrt(np.mean((promp.mean(z[n_observed:]) - truth) ** 2)))
    rmse_adapted = float(np.sqrt(np.mean((remainder - truth) ** 2)))
    summary: dict[str, Any] = {
        "source": source,
        "n_steps": n_steps,
        "n_dims": int(promp.n_dims_),
        "observed_fraction": observed_fraction,
        "rmse_prior": rmse_prior,
        "rmse_adapted": rmse_adapted,
        "improvement": rmse_prior / max(rmse_adapted, np.finfo(float).tiny),
        "update_us_median": float(np.median(latencies)),
        "update_us_p99": float(np.percentile(latencies, 99)),
    }

    from .plotting import animate_adaptation, plot_adaptation, save_figure

    fig = plot_adaptation(z, executed[:, 0], n_observed, prior, (post_mean, post_std), truth=clean[:, 0])
    summary["png"] = str(save_figure(fig, out_dir / "adapt.png"))
    summary["gif"] = None
    if animate is not None:
        say(f"writing the animation ({len(frames)} frames)")
        summary["gif"] = str(animate_adaptation(z, executed[:, 0], frames, animate, prior, truth=clean[:, 0]))
    (out_dir / "adapt_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    say(
        f"remainder after {observed_fraction:.0%}: RMSE {rmse_adapted:.3f} adapted vs {rmse_prior:.3f} "
        f"unadapted ({summary['improvement']:.1f}x)"
    )
    return summary
