"""Synthetic trajectories with ground truth: the paper's Algorithm 2 generator."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import check_int, check_random_state, check_real

__all__ = ["GroundTruth", "paper_trajectory"]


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
