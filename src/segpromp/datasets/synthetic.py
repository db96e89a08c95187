"""Synthetic trajectories with ground truth: the paper's Algorithm 2 generator and long multi-phase tasks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .._validation import check_int, check_random_state, check_real
from ..exceptions import ValidationError

__all__ = ["GroundTruth", "TaskTruth", "DemoSet", "paper_trajectory", "synthetic_task", "grating_task", "STATE_KINDS"]

#: the kinds of motion a state of :func:`synthetic_task` can be, in the order they are dealt
STATE_KINDS = ("reach", "oscillation", "hold", "circle")


@dataclass(frozen=True)
class GroundTruth:
    """What a synthetic generator knows about the trajectory it made.

    Attributes
    ----------
    clean : ndarray of shape (T,)
        The trajectory without observation noise (obstacle windows applied).
    windows : list of (start, stop, factor)
        Each obstacle window, half-open ``[start, stop)``, and the factor it multiplied by.
    change_points : ndarray of int
        The window edges strictly inside ``(0, T)``, sorted and unique.
    labels : ndarray of int, shape (T,)
        State per step: 0 where no window applies; steps sharing the same combined factor
        share a label, numbered 1, 2, ... in order of first appearance.
    """

    clean: np.ndarray
    windows: list[tuple[int, int, float]]
    change_points: np.ndarray
    labels: np.ndarray = field(repr=False)


def paper_trajectory(
    num_points: int = 1000,
    num_obstacles: int = 5,
    noise_level: float = 0.1,
    random_state: Any = None,
) -> tuple[np.ndarray, np.ndarray, GroundTruth]:
    """The paper's Algorithm 2: a noisy sinusoid disturbed by random "obstacles".

    ``t = linspace(0, 4π, num_points)`` and ``y = sin(t) + N(0, noise_level²)``; then, for
    each of ``num_obstacles`` random centres ``o`` (``randint(0, num_points)``), the window
    ``[max(0, o - 50), min(num_points, o + 50))`` is multiplied by ``uniform(-1, 1)``.
    Noise is added first, then the windows are applied, in that order.

    Parameters
    ----------
    num_points : int
        Number of samples ``T``.
    num_obstacles : int
        Number of obstacle windows.
    noise_level : float
        Standard deviation of the Gaussian noise.
    random_state : None, int or RandomState
        Seed of NumPy's legacy generator (the paper's ``np.random`` calls, in order:
        noise, obstacle centres, one factor per obstacle).

    Returns
    -------
    t : ndarray of shape (T,)
    y : ndarray of shape (T,)
    truth : GroundTruth
    """
    num_points = check_int(num_points, "num_points", minimum=2)
    num_obstacles = check_int(num_obstacles, "num_obstacles", minimum=0)
    noise_level = check_real(noise_level, "noise_level", minimum=0.0)
    rng = check_random_state(random_state)

    t = np.linspace(0.0, 4.0 * np.pi, num_points)
    clean = np.sin(t)
    y = clean + rng.normal(0.0, noise_level, num_points)
    centers = rng.randint(0, num_points, num_obstacles) if num_obstacles else np.zeros(0, dtype=int)
    factor = np.ones(num_points)
    windows = []
    for center in centers:
        start, stop = max(0, int(center) - 50), min(num_points, int(center) + 50)
        scale = float(rng.uniform(-1.0, 1.0))
        y[start:stop] *= scale
        factor[start:stop] *= scale
        windows.append((start, stop, scale))
    clean = clean * factor

    edges = {edge for start, stop, _ in windows for edge in (start, stop) if 0 < edge < num_points}
    change_points = np.array(sorted(edges), dtype=np.intp)
    bounds = np.concatenate([[0], change_points, [num_points]])
    labels = np.zeros(num_points, dtype=np.intp)
    seen: dict[float, int] = {1.0: 0}
    for start, stop in zip(bounds[:-1], bounds[1:]):
        key = float(factor[start])
        if key not in seen:
            seen[key] = len(seen)
        labels[start:stop] = seen[key]
    return t, y, GroundTruth(clean=clean, windows=windows, change_points=change_points, labels=labels)


@dataclass(frozen=True)
class TaskTruth:
    """What :func:`synthetic_task` knows about the recording it made.

    Attributes
    ----------
    clean : ndarray of shape (T, D)
        The recording without observation noise.
    change_points : ndarray of int
        First sample of every segment but the first, sorted, strictly inside ``(0, T)``.
    labels : ndarray of int, shape (T,)
        The state of every step; recurring states share a label.
    segments : list of (start, stop, state)
        Half-open segments covering ``[0, T)``.
    kinds : list of str
        The kind of each state (one of ``STATE_KINDS``), indexed by state.
    periods : list of float
        Each state's period in steps (oscillations and circles; ``nan`` otherwise).
    """

    clean: np.ndarray
    change_points: np.ndarray
    labels: np.ndarray = field(repr=False)
    segments: list[tuple[int, int, int]]
    kinds: list[str]
    periods: list[float]


def _unit(rng: np.random.RandomState, n_dims: int) -> np.ndarray:
    v = rng.standard_normal(n_dims)
    return v / np.linalg.norm(v)


def _minimum_jerk(n: int) -> np.ndarray:
    """The minimum-jerk profile ``10τ³ - 15τ⁴ + 6τ⁵`` from 0 to 1 over ``n`` steps (Flash & Hogan 1985)."""
    tau = np.linspace(0.0, 1.0, n)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def synthetic_task(
    n_steps: int = 20_000,
    n_segments: int = 10,
    n_dims: int = 7,
    n_states: int | None = None,
    noise_level: float = 0.02,
    period_range: tuple[float, float] = (20.0, 200.0),
    random_state: Any = None,
    kinds: Sequence[str] | None = None,
) -> tuple[np.ndarray, TaskTruth]:
    """A long multi-dimensional recording made of many phases of a few recurring states.

    ``n_states`` states are dealt the kinds of ``STATE_KINDS`` in a random order
    (cycling when there are more than four), or the ``kinds`` given, each with parameters
    fixed for the state:

    * ``reach``: a minimum-jerk move to a new target, drawn per instance uniformly in
      ``[-d, d]^D`` (``d`` the state's reach, ``U(0.5, 1.5)``);
    * ``oscillation``: ``a sin(2π k / P)`` along a fixed unit direction about where the
      phase starts (period ``P`` log-uniform in ``period_range``, amplitude ``U(0.2, 1)``);
    * ``hold``: the position where the phase starts;
    * ``circle``: a circle of radius ``U(0.2, 1)`` and period ``P`` in a fixed random plane,
      starting where the phase starts.

    Every phase starts where the previous one ended, so the clean recording is continuous.
    The sequence of states is a random walk that never repeats a state twice in a row;
    segment lengths are ``2 max(period_range)`` plus a Dirichlet(4) share of the rest, so
    every phase holds at least two cycles of the slowest oscillation. Gaussian noise of
    standard deviation ``noise_level`` is added to every channel.

    Parameters
    ----------
    n_steps : int
        Number of steps ``T``.
    n_segments : int
        Number of segments (phases).
    n_dims : int
        Number of channels ``D`` (at least 2: a circle needs a plane).
    n_states : int, optional
        Number of distinct states (at least 2, at most ``n_segments`` unless that is 1); when
        None, as many as ``kinds``, or 4.
    noise_level : float
        Standard deviation of the observation noise.
    period_range : (float, float)
        Smallest and largest period of the oscillations and circles, in steps.
    random_state : None, int or RandomState
    kinds : sequence of str, optional
        The kind of each state, from ``STATE_KINDS`` (a kind may recur: two kinds of reach
        differ in their reach); e.g. ``("hold", "reach")``: moves between holds, as a
        pick-and-place recording. When None, dealt at random.

    Returns
    -------
    y : ndarray of shape (T, D)
    truth : TaskTruth
    """
    n_steps = check_int(n_steps, "n_steps", minimum=2)
    n_segments = check_int(n_segments, "n_segments", minimum=1)
    n_dims = check_int(n_dims, "n_dims", minimum=2)
    if kinds is not None:
        kinds = list(kinds) if not isinstance(kinds, str) else [kinds]
        if not kinds or any(kind not in STATE_KINDS for kind in kinds):
            raise ValidationError(f"kinds must be a sequence of state kinds from {STATE_KINDS}, got {kinds!r}")
        if n_states is not None and n_states != len(kinds):
            raise ValidationError(f"n_states must be the number of kinds given ({len(kinds)}), got {n_states!r}")
    n_states = (4 if kinds is None else len(kinds)) if n_states is None else n_states
    n_states = check_int(n_states, "n_states", minimum=1 if n_segments == 1 else 2, maximum=max(2, n_segments))
    noise_level = check_real(noise_level, "noise_level", minimum=0.0)
    if np.ndim(period_range) != 1 or np.size(period_range) != 2:
        raise ValidationError(f"period_range must be a pair (shortest, longest) of periods in steps, got {period_range!r}")
    low = check_real(period_range[0], "period_range[0]", minimum=2.0)
    high = check_real(period_range[1], "period_range[1]", minimum=low)
    shortest = int(np.ceil(2 * high))
    if n_segments * shortest > n_steps:
        raise ValidationError(
            f"n_steps must allow {n_segments} segments of at least {shortest} steps (two of the longest "
            f"periods), i.e. n_steps >= {n_segments * shortest}, got {n_steps}"
        )
    rng = check_random_state(random_state)

    if kinds is None:
        kinds = [STATE_KINDS[i % len(STATE_KINDS)] for i in rng.permutation(max(n_states, len(STATE_KINDS)))][:n_states]
    params = []
    for kind in kinds:
        params.append({
            "period": float(np.exp(rng.uniform(np.log(low), np.log(high)))),
            "size": float(rng.uniform(0.2, 1.0)),
            "reach": float(rng.uniform(0.5, 1.5)),
            "u": _unit(rng, n_dims),
            "v": _unit(rng, n_dims),
        })
        u, v = params[-1]["u"], params[-1]["v"]
        v = v - (v @ u) * u  # the circle's plane: two orthonormal directions
        params[-1]["v"] = v / np.linalg.norm(v)

    sequence = [int(rng.randint(n_states))]
    for _ in range(n_segments - 1):
        sequence.append(int(rng.choice([s for s in range(n_states) if s != sequence[-1]])))
    shares = rng.dirichlet(np.full(n_segments, 4.0))
    lengths = shortest + np.floor(shares * (n_steps - n_segments * shortest)).astype(np.intp)
    lengths[-1] += n_steps - int(lengths.sum())

    clean = np.empty((n_steps, n_dims))
    position = rng.uniform(-0.5, 0.5, n_dims)
    segments, start = [], 0
    for state, length in zip(sequence, lengths):
        kind, p = kinds[state], params[state]
        k = np.arange(1, length + 1, dtype=np.float64)[:, None]
        theta = 2.0 * np.pi * k / p["period"]
        if kind == "reach":
            target = rng.uniform(-p["reach"], p["reach"], n_dims)
            part = position + _minimum_jerk(length)[:, None] * (target - position)
        elif kind == "oscillation":
            part = position + p["size"] * np.sin(theta) * p["u"]
        elif kind == "circle":
            part = position + p["size"] * ((np.cos(theta) - 1.0) * p["u"] + np.sin(theta) * p["v"])
        else:
            part = np.repeat(position[None, :], length, axis=0)
        clean[start : start + length] = part
        position = part[-1]
        segments.append((start, start + int(length), state))
        start += int(length)

    y = clean + rng.normal(0.0, noise_level, clean.shape)
    labels = np.repeat(np.asarray(sequence, dtype=np.intp), lengths)
    change_points = np.array([s for s, _, _ in segments[1:]], dtype=np.intp)
    periods = [p["period"] if kind in ("oscillation", "circle") else float("nan") for kind, p in zip(kinds, params)]
    return y, TaskTruth(clean, change_points, labels, segments, kinds, periods)


@dataclass(frozen=True)
class DemoSet:
    """Demonstrations of one task with the phase of every step.

    Attributes
    ----------
    demos : list of ndarray, each (T_i, D)
    labels : list of ndarray of int, each (T_i,)
        The phase of every step, numbered in the order the task runs through them.
    contexts : ndarray of shape (n_demos, n_context)
        What varied from one demonstration to the next.
    """

    demos: list[np.ndarray]
    labels: list[np.ndarray] = field(repr=False)
    contexts: np.ndarray = field(repr=False)


def grating_task(
    n_demos: int = 6,
    amplitude: float = 0.03,
    spread: float = 0.1,
    quaternions: bool = False,
    random_state: Any = None,
) -> DemoSet:
    """Short demonstrations of reach → grate → retreat, a synthetic kin of the KUKA grating demos.

    Each demonstration (about 600 steps, positions in metres) reaches with a minimum-jerk
    move (110–129 steps) from near ``(0, 0, 0.5)`` to a work point whose ``x`` is
    ``0.4 + c``, ``c ~ U(-spread, spread)`` (the context); grates for 370–429 steps, an
    oscillation of ``amplitude`` along ``(1, 0.3, 0)`` with a period of 38–42 steps, in a
    random phase, faded in and out over 20 steps, while sinking 2 cm; and retreats with a
    minimum-jerk move (80–99 steps) to ``(0, 0.2, 0.4)``. Gaussian noise of 0.1 mm is added.
    The oscillation is small against the strokes, and each phase lasts only a few of its
    own time scales: the kind of short demonstration a kinesthetic-teaching session records.

    Parameters
    ----------
    n_demos : int
        Number of demonstrations.
    amplitude : float
        Amplitude of the grating oscillation, in metres.
    spread : float
        Half-range of the work point's ``x`` offset ``c``, in metres.
    quaternions : bool
        Append an orientation, a unit quaternion ``xyzw`` turning about ``z`` by 0 to 0.6 rad
        over the demonstration (plus a small random offset): ``D = 7`` instead of 3.
    random_state : None, int or RandomState

    Returns
    -------
    DemoSet
        Labels 0 (reach), 1 (grate), 2 (retreat); ``contexts`` holds each demonstration's ``c``.
    """
    n_demos = check_int(n_demos, "n_demos", minimum=1)
    amplitude = check_real(amplitude, "amplitude", minimum=0.0)
    spread = check_real(spread, "spread", minimum=0.0)
    rng = check_random_state(random_state)

    def stroke(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
        return a + (b - a) * _minimum_jerk(n)[:, None]

    demos, labels, contexts = [], [], []
    for _ in range(n_demos):
        c = rng.uniform(-spread, spread)
        start = np.array([0.0, 0.0, 0.5]) + rng.normal(0, 0.01, 3)
        work = np.array([0.4 + c, 0.1, 0.1]) + rng.normal(0, 0.005, 3)
        reach = stroke(start, work, 120 + rng.randint(-10, 10))
        n_grate, period = 400 + rng.randint(-30, 30), 40.0 * rng.uniform(0.95, 1.05)
        tau = np.arange(n_grate)
        envelope = np.minimum(1.0, tau / 20.0) * np.minimum(1.0, (n_grate - 1 - tau) / 20.0)
        wave = amplitude * envelope * np.sin(2 * np.pi * tau / period + rng.uniform(0, 2 * np.pi))
        grate = work + np.outer(wave, [1.0, 0.3, 0.0])
        grate[:, 2] -= np.linspace(0.0, 0.02, n_grate)
        retreat = stroke(grate[-1], np.array([0.0, 0.2, 0.4]), 90 + rng.randint(-10, 10))
        y = np.vstack([reach, grate, retreat])
        y = y + rng.normal(0, 1e-4, y.shape)
        if quaternions:
            from scipy.spatial.transform import Rotation

            angles = np.linspace(0.0, 0.6, len(y)) + rng.normal(0, 0.01)
            y = np.hstack([y, Rotation.from_rotvec(np.outer(angles, [0.0, 0.0, 1.0])).as_quat()])
        demos.append(y)
        labels.append(np.repeat([0, 1, 2], [len(reach), n_grate, len(retreat)]))
        contexts.append([c])
    return DemoSet(demos, labels, np.array(contexts))
