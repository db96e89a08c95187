"""The library's boundary stage before 2026-12-23, kept for ``segmentation_boundaries.py`` to compare against.

DeepSegmenter then decided its change points in two steps: first the state path of minimum
description length (each state a Gaussian ``N(μ_k, Σ)`` over the window features, one
pooled Ledoit–Wolf covariance, a change point costing ``β = log(n / τ) + log(K − 1)`` nats,
every run at least ``m`` windows, solved by a semi-Markov Viterbi), then that path's runs
grouped into regimes (:func:`segpromp.segmentation.boundaries.regime_paths`). The library
now groups the clustering's window states into regimes directly.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from segpromp._validation import check_int, check_real
from segpromp.exceptions import ValidationError

__all__ = ["segment_states", "state_costs", "change_point_penalty", "minimum_description_path"]


def state_costs(features: list[np.ndarray], labels: list[np.ndarray], tau: float) -> list[np.ndarray]:
    """Per-window code length of every state, in nats.

    Parameters
    ----------
    features : list of ndarray, each (n_i, F)
        Window features of each recording, rows in time order.
    labels : list of ndarray of int, each (n_i,)
        A state for every window, ``0 .. K-1``; a state without windows gets ``inf``.
    tau : float
        Windows that one independent window is worth (``>= 1``).

    Returns
    -------
    list of ndarray, each (n_i, K)
        ``½ (x_t − μ_k)ᵀ Σ⁻¹ (x_t − μ_k) / τ`` (the constants common to all states dropped).
    """
    from sklearn.covariance import LedoitWolf

    x = np.concatenate(features)
    lab = np.concatenate(labels).astype(np.intp)
    n_states = int(lab.max()) + 1
    used = np.bincount(lab, minlength=n_states) > 0
    means = np.stack([x[lab == k].mean(axis=0) if used[k] else np.zeros(x.shape[1]) for k in range(n_states)])
    cov = LedoitWolf(assume_centered=True).fit(x - means[lab]).covariance_
    ridge = 1e-12 * max(float(np.trace(cov)) / cov.shape[0], np.finfo(float).tiny)
    factor = np.linalg.cholesky(cov + ridge * np.eye(cov.shape[0]))
    # L⁻¹ (x − μ): Mahalanobis distances become Euclidean ones
    white_x, white_means = np.linalg.solve(factor, x.T).T, np.linalg.solve(factor, means.T).T
    sq = (white_x**2).sum(axis=1)[:, None] - 2.0 * white_x @ white_means.T + (white_means**2).sum(axis=1)[None, :]
    costs = np.where(used[None, :], 0.5 * np.maximum(sq, 0.0) / tau, np.inf)
    return np.split(costs, np.cumsum([len(f) for f in features])[:-1])


def change_point_penalty(n_windows: int, tau: float, n_states: int) -> float:
    """``β = log(n / τ) + log(K − 1)``: the code length of a change point, in nats."""
    n_eff = max(2.0, n_windows / max(tau, 1.0))
    return math.log(n_eff) + math.log(max(1, n_states - 1))


def minimum_description_path(costs: Any, penalty: float, min_length: int) -> np.ndarray:
    """The state path of least total cost plus ``penalty`` per switch, every run ``>= min_length``.

    Parameters
    ----------
    costs : array-like of shape (n, K)
        Cost of state ``k`` at window ``t`` (``inf`` where a state is not allowed).
    penalty : float
        Cost of one switch, ``>= 0``.
    min_length : int
        Shortest run, in windows; a sequence shorter than that is one run.

    Returns
    -------
    ndarray of int, shape (n,)
        The state of every window.
    """
    c = np.asarray(costs, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
        raise ValidationError(f"costs must be a non-empty (n, K) array, got shape {c.shape}")
    if np.any(np.isnan(c)) or not np.all(np.isfinite(c).any(axis=1)):
        raise ValidationError("costs must be numbers, with at least one finite state per window")
    penalty = check_real(penalty, "penalty", minimum=0.0)
    m = check_int(min_length, "min_length", minimum=1)
    n, k = c.shape
    c = np.where(np.isfinite(c), c, np.finfo(np.float64).max / (4.0 * n))  # a forbidden state never pays
    prefix = np.concatenate([np.zeros((1, k)), np.cumsum(c, axis=0)])
    if n < 2 * m or k == 1:
        return np.full(n, int(np.argmin(prefix[n])), dtype=np.intp)
    # best[t, j]: least cost of windows [0, t) whose last run is in state j and at least m long
    best = np.full((n + 1, k), np.inf)
    came_from = np.full((n + 1, k), -1, dtype=np.intp)  # -1: the run goes on; else the state before it
    best[m] = prefix[m]
    came_from[m] = -2  # the first run starts at 0
    states = np.arange(k)
    for t in range(m + 1, n + 1):
        extend = best[t - 1] + c[t - 1]
        before = best[t - m]
        order = np.argsort(before)[:2]
        # the cheapest other state to switch from, for every state j (k >= 2 here)
        source = np.where(states == order[0], order[1], order[0])
        switch = before[source] + penalty + (prefix[t] - prefix[t - m])
        take = switch < extend
        best[t] = np.where(take, switch, extend)
        came_from[t] = np.where(take, source, -1)
    path = np.empty(n, dtype=np.intp)
    t, j = n, int(np.argmin(best[n]))
    while t > 0:
        src = came_from[t, j]
        if src == -1:
            path[t - 1] = j
            t -= 1
        else:
            path[t - m : t] = j
            t -= m
            j = int(src) if src >= 0 else j
    return path


def segment_states(
    features: list[np.ndarray],
    labels: list[np.ndarray],
    tau: float,
    penalty: float = 1.0,
    min_length: int = 1,
    max_iter: int = 20,
    unscored: int = 0,
) -> tuple[list[np.ndarray], float]:
    """The criterion of this module: the state paths of minimum description length.

    The states' means start from the clustering's ``labels`` and are re-estimated from the
    paths until the paths no longer change (hard EM, as segmental k-means does), at most
    ``max_iter`` times; every step lowers the description length.

    Parameters
    ----------
    features : list of ndarray, each (n_i, F)
        Window features of each recording, rows in time order.
    labels : list of ndarray of int, each (n_i,)
        The clustering's state of every window, ``0 .. K-1``.
    tau : float
        Windows that one independent window is worth (``>= 1``).
    penalty : float
        Multiplies ``β``.
    min_length : int
        Shortest run, in windows.
    max_iter : int
        Most re-estimations of the means.
    unscored : int
        Rows at either end of each recording (of more than ``2 unscored`` rows) that cost
        the same in every allowed state, so that their state is the one that continues the
        path: rows whose windows run past the recording's ends and read padding.

    Returns
    -------
    paths : list of ndarray of int, each (n_i,)
    beta : float
        The code length of one change point used, ``penalty · β``.
    """
    tau = check_real(tau, "tau", minimum=1.0)
    penalty = check_real(penalty, "penalty", minimum=0.0)
    unscored = check_int(unscored, "unscored", minimum=0)
    if len(features) != len(labels) or any(len(f) != len(lab) for f, lab in zip(features, labels)):
        raise ValidationError("features and labels must have one row per window of each recording")
    n_states = int(max(np.max(lab) for lab in labels)) + 1
    beta = penalty * change_point_penalty(sum(len(f) for f in features), tau, n_states)
    paths = [np.asarray(lab, dtype=np.intp) for lab in labels]
    for _ in range(max_iter):
        costs = [_unscored_ends(c, unscored) for c in state_costs(features, paths, tau)]
        new = [minimum_description_path(c, beta, min_length) for c in costs]
        if all(np.array_equal(a, b) for a, b in zip(new, paths)):
            break
        paths = new
    return paths, beta


def _unscored_ends(costs: np.ndarray, rows: int) -> np.ndarray:
    """``costs`` with its first and last ``rows`` rows the same (zero) in every allowed state."""
    if rows == 0 or costs.shape[0] <= 2 * rows:
        return costs
    out = costs.copy()
    for ends in (slice(0, rows), slice(-rows, None)):
        out[ends] = np.where(np.isfinite(out[ends]), 0.0, np.inf)
    return out


def majority_regimes(paths: list[np.ndarray], tau: float, penalty: float = 1.0) -> list[np.ndarray]:
    """The regimes of least description length over each path (the library's criterion, without a shortest
    regime), every regime named after its most frequent state (the lowest on a tie), as the library named
    them before 2026-12-23: neighbouring regimes that share that state become one phase."""
    from segpromp.segmentation.boundaries import _regime_bounds, change_point_cost

    paths = [np.asarray(path, dtype=np.intp) for path in paths]
    n_states = int(max(path.max() for path in paths)) + 1
    beta = change_point_cost(sum(path.size for path in paths), tau, penalty)
    named = []
    for path in paths:
        starts, stops, cumulative = _regime_bounds(path, n_states, tau, beta)
        out = np.empty(path.size, dtype=np.intp)
        for start, stop in zip(starts, stops):
            out[start:stop] = int(np.argmax(cumulative[stop] - cumulative[start]))
        named.append(out)
    return named
