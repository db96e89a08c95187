"""Regime changes in the raw windows of a recording: a lag-conditional edge-count scan, found top-down.

**The graph.** A window is the stretch of ``w`` steps centred on a step, each channel's
mean over the window removed (the window's shape and amplitude, its level aside),
resampled to at most ``n_points`` points per channel. Every *query* window (centres every
``step`` steps) is linked to its ``k`` nearest windows (Euclidean) among the windows
centred at every ``database_step``-th step (every step unless the recording is long)
whose centres lie more than ``w`` steps away: closer windows overlap and are trivially
alike. With a window at every step, the nearest windows of a periodic motion are the same
phase in other cycles, as in the subsequence k-NN of ClaSP (Ermshaus et al. 2023).

**The statistic** is an edge count in the spirit of Chen & Zhang (2015, "Graph-based
change-point detection", Ann. Statist. 43(1)): for a split at ``s`` of a stretch of ``n``
steps, ``C(s)`` is the number of edges with one end before ``s`` and the other at or after
it; across a change of regime the neighbours stay on their own side and ``C(s)`` falls
short. The null keeps every edge's time lag ``d`` and puts the edge at any of its ``n - d``
positions with equal probability, so it crosses ``s`` with probability
``p(s; d) = min(s, d, n - s, n - d) / (n - d)`` and ``E(s) = Σ_e p_e(s)``. A query's ``k``
edges are near-duplicates (neighbouring steps of one match), so a query counts as one
unit whose edges cross together: ``V(s) = Σ_q (Σ_{e ∈ q} sqrt(p_e (1 - p_e)))²``, the
largest variance those edges can have. Then ``z(s) = (E(s) - C(s)) / sqrt(ρ V(s))``, with
``ρ`` the integrated autocorrelation time of the query windows about the means of the two
parts (overlapping windows are alike; so are the windows of a slow wander).

Conditioning on the lags, instead of permuting the windows as Chen & Zhang do, has two
consequences: the exclusion zone biases nothing (the pairs it forbids are not in the null
either), and windows that match only windows close in time (a slow drift) are compared
with edges of the same short lags, not with edges between random windows.

**The search** is ClaSP's binary segmentation: the best split of a stretch is the ``s``
with the largest ``z`` that leaves both parts at least ``min_size`` steps and two windows
(a shorter part has no windows apart from each other, so no edges of its own); it is kept when
``z`` exceeds ``threshold``, and both parts are searched again on graphs of their own.
A regime that recurs after another (A B A) is split only when the change is strong: the
first split of the whole stretch has A on both sides.

Memory is ``O(T L D / database_step + m k)`` for ``m`` query windows of ``L`` points and
``D`` channels, never ``T x T``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from sklearn import config_context
from sklearn.neighbors import NearestNeighbors

from .._validation import check_finite_array, check_int, check_real, check_trajectory
from ..exceptions import ValidationError

__all__ = ["cut_profile", "graph_cut_change_points", "integrated_autocorrelation_time", "split_statistic"]


def integrated_autocorrelation_time(x: Any) -> float:
    """Integrated autocorrelation time ``τ = 1 + 2 Σ_{l=1}^{M} ρ_l`` of a multichannel sequence.

    ``ρ_l`` is the autocorrelation at lag ``l`` of the rows about their mean (summed over
    channels, so channels weigh by their variance), and ``M`` Sokal's self-consistent
    window, the smallest ``M >= 5 τ(M)``. ``τ`` is the factor by which dependence inflates
    the variance of a sum over the rows (1 for independent rows); it is at least 1 here.

    Parameters
    ----------
    x : array-like of shape (n,) or (n, F)

    Returns
    -------
    float
    """
    r = check_finite_array(x, "x")
    r = r.reshape(r.shape[0], -1)
    n = r.shape[0]
    r = r - r.mean(axis=0)
    spectrum = np.fft.rfft(r, n=2 * n, axis=0)
    acov = np.fft.irfft(np.abs(spectrum) ** 2, n=2 * n, axis=0)[:n].sum(axis=1)
    if n < 2 or acov[0] <= 0.0:
        return 1.0
    cumulative = 1.0 + 2.0 * np.cumsum(acov[1:] / acov[0])  # τ(M) for M = 1 .. n-1
    window = np.flatnonzero(np.arange(1, n) >= 5.0 * cumulative)
    tau = cumulative[window[0]] if window.size else cumulative[-1]
    return max(1.0, float(tau))


def _window_vectors(x: np.ndarray, window: int, centres: np.ndarray, n_points: int) -> np.ndarray:
    """Windows of ``window`` steps centred at ``centres`` (clipped at the ends), channel means removed,
    resampled to ``n_points`` points per channel: an ``(len(centres), n_points·D)`` float32 array."""
    offsets = np.floor((np.arange(n_points) + 0.5) * (window / n_points)).astype(np.intp) - window // 2
    idx = np.clip(centres[:, None] + offsets[None, :], 0, x.shape[0] - 1)
    win = x[idx]  # (n, L, D)
    win = win - win.mean(axis=1, keepdims=True)
    return win.reshape(centres.size, -1).astype(np.float32)


class _Graph:
    """The graph of the windows of ``x`` centred in ``[lo, hi)`` (see the module); times relative to ``lo``.

    A window near the ends of the stretch reaches into the rest of the recording, so that a
    window is the same whichever stretch it is part of.
    """

    def __init__(
        self, x: np.ndarray, lo: int, hi: int, window: int, step: int, n_neighbors: int, n_points: int,
        database_step: int,
    ):
        self.n = hi - lo
        self.queries = np.arange(0, self.n, step)
        database = np.arange(0, self.n, database_step)
        n_points = min(window, n_points)
        self.rows = _window_vectors(x, window, lo + self.queries, n_points)
        reach = math.ceil(window / database_step)
        n_query = min(database.size, n_neighbors + 2 * reach + 1)
        with config_context(working_memory=128):
            index = NearestNeighbors(n_neighbors=n_query).fit(_window_vectors(x, window, lo + database, n_points)).kneighbors(
                self.rows, return_distance=False
            )
        eligible = np.abs(database[index] - self.queries[:, None]) > window
        order = np.argsort(~eligible, axis=1, kind="stable")[:, :n_neighbors]  # nearest eligible first
        self.valid = np.take_along_axis(eligible, order, 1)
        ends = database[np.take_along_axis(index, order, 1)]
        self.first = np.minimum(self.queries[:, None], ends)
        self.last = np.maximum(self.queries[:, None], ends)

    def profile(self) -> dict[str, np.ndarray]:
        """Crossings, null mean and variance and their ``z`` at every query centre as a split (see the module)."""
        n, splits = float(self.n), self.queries.astype(np.float64)
        crossings = np.zeros(splits.size)
        expected = np.zeros(splits.size)
        variance = np.zeros(splits.size)
        for start in range(0, splits.size, 64):  # 64 queries at a time: O(64 k m) memory
            part = slice(start, start + 64)
            first, last, valid = self.first[part, :, None], self.last[part, :, None], self.valid[part, :, None]
            lag = (last - first).astype(np.float64)
            s = splits[None, None, :]
            crossings += np.sum(valid & (first < s) & (last >= s), axis=(0, 1))
            p = np.minimum(np.minimum(s, lag), np.minimum(n - s, n - lag)) / np.maximum(n - lag, 1.0)
            p = np.where(valid, np.clip(p, 0.0, 1.0), 0.0)
            expected += p.sum(axis=(0, 1))
            variance += (np.sqrt(p * (1.0 - p)).sum(axis=1) ** 2).sum(axis=0)
        z = (expected - crossings) / np.sqrt(np.maximum(variance, 1e-12))
        return {"splits": self.queries, "crossings": crossings, "expected": expected, "variance": variance, "z": z}

    def inflation(self, split_row: int) -> float:
        """``ρ``: the integrated autocorrelation time of the query windows about their parts' means."""
        a, b = self.rows[:split_row], self.rows[split_row:]
        return integrated_autocorrelation_time(np.concatenate([a - a.mean(axis=0), b - b.mean(axis=0)]))


def _check_graph_params(window: Any, step: Any, n_neighbors: Any, n_points: Any, database_step: Any) -> tuple[int, ...]:
    return (
        check_int(window, "window", minimum=2),
        check_int(step, "step", minimum=1),
        check_int(n_neighbors, "n_neighbors", minimum=1),
        check_int(n_points, "n_points", minimum=1),
        check_int(database_step, "database_step", minimum=1),
    )


def _searchable(n: int, window: int, n_neighbors: int, database_step: int) -> bool:
    """Whether a stretch of ``n`` steps has enough windows beyond the overlap for every query's edges."""
    return n // database_step > n_neighbors + 2 * math.ceil(window / database_step) + 1


def cut_profile(
    signal: Any, window: int, step: int = 1, n_neighbors: int = 10, n_points: int = 24, database_step: int = 1
) -> dict[str, np.ndarray]:
    """Edge crossings of every split of a recording, with their null mean and variance (see the module).

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
        The (scaled) recording.
    window : int
        Window length ``w`` in steps.
    step : int
        Steps between query windows; the splits are their centres.
    n_neighbors : int
        ``k``: edges per query window.
    n_points : int
        Most points per channel a window is resampled to.
    database_step : int
        Steps between the windows a query may be linked to.

    Returns
    -------
    dict
        ``"splits"`` (the query centres), ``"crossings"``, ``"expected"``, ``"variance"`` and
        ``"z"`` (before the inflation ``ρ``), each of the same length.
    """
    x = check_trajectory(signal, "signal")
    window, step, k, n_points, database_step = _check_graph_params(window, step, n_neighbors, n_points, database_step)
    if not _searchable(x.shape[0], window, k, database_step):
        raise ValidationError(
            f"signal of {x.shape[0]} steps is too short for windows of {window} steps and {k} neighbours"
        )
    return _Graph(x, 0, x.shape[0], window, step, k, n_points, database_step).profile()


def _best_split(graph: _Graph, allowed: np.ndarray) -> tuple[int, float]:
    """The allowed split (a query centre) with the largest ``z``, and that ``z`` after inflation."""
    z = np.where(allowed, graph.profile()["z"], -np.inf)
    row = int(np.argmax(z))
    return int(graph.queries[row]), float(z[row]) / math.sqrt(graph.inflation(row))


def split_statistic(
    signal: Any, window: int, split: int, lo: int = 0, hi: int | None = None, step: int = 1, n_neighbors: int = 10,
    n_points: int = 24, database_step: int = 1,
) -> float:
    """``z`` (after inflation) of one given split of a stretch, e.g. to confirm a change found otherwise.

    The split is moved to the nearest query centre (at most ``step / 2`` steps away).

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
        The (scaled) recording.
    window, step, n_neighbors, n_points, database_step
        As for :func:`cut_profile`.
    split : int
        First step of the second part, in ``(lo, hi)``.
    lo, hi : int
        The stretch ``[lo, hi)`` of the recording that is split (default: all of it).

    Returns
    -------
    float
        ``-inf`` when the stretch is too short for the graph or the split too close to an end.
    """
    x = check_trajectory(signal, "signal")
    window, step, k, n_points, database_step = _check_graph_params(window, step, n_neighbors, n_points, database_step)
    hi = x.shape[0] if hi is None else check_int(hi, "hi", minimum=2, maximum=x.shape[0])
    lo = check_int(lo, "lo", minimum=0, maximum=hi - 2)
    split = check_int(split, "split", minimum=lo + 1, maximum=hi - 1)
    if not _searchable(hi - lo, window, k, database_step):
        return -np.inf
    graph = _Graph(x, lo, hi, window, step, k, n_points, database_step)
    row = int(np.argmin(np.abs(graph.queries - (split - lo))))
    if row == 0:
        return -np.inf
    return _best_split(graph, np.arange(graph.queries.size) == row)[1]


def graph_cut_change_points(
    signal: Any,
    window: int,
    min_size: int,
    step: int = 1,
    threshold: float = 3.0,
    n_neighbors: int = 10,
    n_points: int = 24,
    database_step: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Top-down change points where the window graph is cut significantly (see the module).

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
        The (scaled) recording.
    min_size : int
        Fewest steps either side of a split may keep.
    threshold : float
        Smallest ``z`` of a kept split.
    window, step, n_neighbors, n_points, database_step
        As for :func:`cut_profile` (the candidate splits are the query centres).

    Returns
    -------
    change_points : ndarray of int
        Sorted steps, strictly inside ``(0, T)``.
    statistics : ndarray of float
        ``z`` of each change point.
    """
    x = check_trajectory(signal, "signal")
    min_size = check_int(min_size, "min_size", minimum=1)
    threshold = check_real(threshold, "threshold")
    window, step, k, n_points, database_step = _check_graph_params(window, step, n_neighbors, n_points, database_step)
    n_steps = x.shape[0]
    # a part shorter than two windows has no windows apart from each other, so no edges of its own
    part = max(min_size, 2 * window)

    found: list[tuple[int, float]] = []
    stack = [(0, n_steps)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2 * part or not _searchable(hi - lo, window, k, database_step):
            continue
        graph = _Graph(x, lo, hi, window, step, k, n_points, database_step)
        allowed = (graph.queries >= part) & (graph.queries <= hi - lo - part)
        if not allowed.any():
            continue
        split, z = _best_split(graph, allowed)
        if z > threshold:
            found.append((lo + split, z))
            stack += [(lo, lo + split), (lo + split, hi)]
    found.sort()
    return (
        np.array([c for c, _ in found], dtype=np.intp),
        np.array([z for _, z in found], dtype=np.float64),
    )
