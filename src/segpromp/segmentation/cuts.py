"""Change points from a nearest-neighbour graph: significant cuts in time, found top-down.

This is the graph-based scan statistic of Chen & Zhang (2015, "Graph-based change-point
detection", Ann. Statist. 43(1)) on a k-nearest-neighbour graph, with the binary
segmentation scheme of ClaSP (Ermshaus et al. 2023): the rows of a feature matrix are
time steps in order; each row is linked to its ``k`` nearest rows in feature space,
skipping rows closer than ``exclusion`` steps in time (rows of overlapping windows are
trivially similar). If a stretch is one stationary regime, its rows are exchangeable and
the number of edges crossing a split at ``s`` has the permutation mean ``E(s)`` and
variance ``V(s)`` of :func:`cut_profile`. Across a change of regime neighbours stay on
their own side, so the observed count ``C(s)`` falls short:
``z(s) = (E(s) - C(s)) / sqrt(ρ V(s))``, with ``ρ`` the variance inflation of rows that
are not independent: by default the integrated autocorrelation time of the rows about
their regimes' means (overlapping windows make neighbouring rows alike; a slow wander
within a regime does too). A steady drift that dominates the rows' spread still reads
as a series of changes: the graph cannot tell it from one. The best split of a stretch is the ``s`` with the
largest ``z`` that leaves both parts at least ``min_size`` rows; it is kept when ``z``
exceeds ``threshold``, and both parts are searched again on graphs of their own rows.

Memory is ``O(m k)`` for ``m`` rows, never ``m x m``; more than ``max_nodes`` rows are thinned to evenly spaced ones first.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from sklearn.neighbors import NearestNeighbors

from .._validation import check_finite_array, check_int, check_real
from ..exceptions import ValidationError

__all__ = ["cut_profile", "graph_cut_change_points", "integrated_autocorrelation_time", "split_statistic"]

def _neighbour_edges(h: np.ndarray, k: int, exclusion: int) -> tuple[np.ndarray, np.ndarray]:
    """Directed edges ``(rows, cols)``: each row to its ``k`` nearest rows farther than ``exclusion`` in time."""
    m = h.shape[0]
    n_query = min(m, k + 2 * exclusion + 1)
    index = NearestNeighbors(n_neighbors=n_query).fit(h).kneighbors(h, return_distance=False)
    eligible = np.abs(index - np.arange(m)[:, None]) > exclusion
    order = np.argsort(~eligible, axis=1, kind="stable")[:, :k]  # nearest eligible first
    index = np.take_along_axis(index, order, 1)
    eligible = np.take_along_axis(eligible, order, 1)
    rows = np.repeat(np.arange(m), index.shape[1]).reshape(index.shape)
    return rows[eligible], index[eligible]


def _undirected_edges(h: np.ndarray, k: int, exclusion: int) -> tuple[np.ndarray, np.ndarray]:
    """The kNN graph's edges, each once, as ``(lo, hi)`` row pairs with ``lo < hi``."""
    m = h.shape[0]
    rows, cols = _neighbour_edges(h, k, exclusion)
    pairs = np.unique(np.minimum(rows, cols) * m + np.maximum(rows, cols))
    return pairs // m, pairs % m


def _crossings(a: np.ndarray, b: np.ndarray, m: int) -> np.ndarray:
    """For every split ``s``, the number of edges ``(a, b)`` with one end in ``[0, s)`` and one in ``[s, m)``."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    change = np.bincount(lo + 1, minlength=m + 1) - np.bincount(hi + 1, minlength=m + 1)
    return np.cumsum(change)[:m].astype(np.float64)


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


def cut_profile(features: Any, n_neighbors: int = 10, exclusion: int = 0) -> dict[str, np.ndarray]:
    """Edge crossings of every split of a feature sequence, with their permutation mean and variance.

    The graph is the undirected union of every row's ``k`` nearest eligible rows. The
    moments are Chen & Zhang's (2015, Lemma 3.1) for ``|G|`` edges and degrees ``|G_i|``
    under random permutation of the rows: with ``p1 = 2s(m-s) / (m(m-1))`` and
    ``p2 = 4s(s-1)(m-s)(m-s-1) / (m(m-1)(m-2)(m-3))``::

        E = p1 |G|,    V = p2 |G| + (p1 / 2 - p2) Σ_i |G_i|² + (p2 - p1²) |G|²

    The rows excluded from linking make ``E`` a slight overestimate for a stationary
    stretch (pairs close in time are never linked, so fewer edges cross), i.e. the test is
    conservative by about ``exclusion / m``.

    Parameters
    ----------
    features : array-like of shape (m, F)
        One feature vector per time step, in time order.
    n_neighbors : int
        ``k``: the nearest eligible rows each row is linked to.
    exclusion : int
        Rows at most this many steps apart in time are never linked.

    Returns
    -------
    dict
        ``"crossings"``, ``"expected"`` and ``"variance"``, each ``(m,)``: entry ``s``
        concerns the split into rows ``[0, s)`` and ``[s, m)`` (entry 0 is the empty split).
    """
    h = check_finite_array(features, "features", ndim=2)
    m = h.shape[0]
    k = check_int(n_neighbors, "n_neighbors", minimum=1)
    e = check_int(exclusion, "exclusion", minimum=0)
    if m < 2 * e + 4:
        raise ValidationError(f"features needs at least 2 * exclusion + 4 = {2 * e + 4} rows, got {m}")
    lo, hi = _undirected_edges(h, min(k, m - 1), e)
    crossings = _crossings(lo, hi, m)
    n_edges = float(lo.size)
    degree_squares = float(np.sum((np.bincount(lo, minlength=m) + np.bincount(hi, minlength=m)) ** 2.0))
    s, n = np.arange(m, dtype=np.float64), float(m)
    p1 = 2.0 * s * (n - s) / (n * (n - 1.0))
    p2 = 4.0 * s * (s - 1.0) * (n - s) * (n - s - 1.0) / (n * (n - 1.0) * (n - 2.0) * (n - 3.0))
    expected = p1 * n_edges
    variance = p2 * n_edges + (0.5 * p1 - p2) * degree_squares + (p2 - p1**2) * n_edges**2
    return {"crossings": crossings, "expected": expected, "variance": np.maximum(variance, 0.0)}


def _best_split(stretch: np.ndarray, allowed: np.ndarray, k: int, e: int, rho: float | None) -> tuple[int, float]:
    """The allowed split with the largest ``z`` and its ``z`` after inflation (estimated when ``rho`` is None)."""
    profile = cut_profile(stretch, n_neighbors=k, exclusion=e)
    sd = np.sqrt(np.maximum(profile["variance"], 1e-12))
    z = np.where(allowed, (profile["expected"] - profile["crossings"]) / sd, -np.inf)
    best = int(np.argmax(z))
    if rho is None:
        within = np.concatenate([stretch[:best] - stretch[:best].mean(0), stretch[best:] - stretch[best:].mean(0)])
        rho = integrated_autocorrelation_time(within)
    return best, float(z[best]) / math.sqrt(rho)


def split_statistic(
    features: Any, split: int, exclusion: int = 0, n_neighbors: int = 10, inflation: float | None = None
) -> float:
    """``z`` of one given split of a stretch (see the module), e.g. to confirm a change found otherwise.

    Parameters
    ----------
    features : array-like of shape (m, F)
        The stretch's rows, in time order.
    split : int
        First row of the second part, in ``(0, m)``.
    exclusion, n_neighbors, inflation
        As for :func:`graph_cut_change_points`.

    Returns
    -------
    float
        ``-inf`` when the stretch is too short to build the graph.
    """
    h = check_finite_array(features, "features", ndim=2)
    m = h.shape[0]
    split = check_int(split, "split", minimum=1, maximum=max(1, m - 1))
    e = check_int(exclusion, "exclusion", minimum=0)
    k = check_int(n_neighbors, "n_neighbors", minimum=1)
    rho = None if inflation is None else check_real(inflation, "inflation", minimum=1.0)
    if m < 2 * e + k + 4:
        return -np.inf
    return _best_split(h, np.arange(m) == split, k, e, rho)[1]


def graph_cut_change_points(
    features: Any,
    min_size: int,
    exclusion: int = 0,
    n_neighbors: int = 10,
    threshold: float = 3.0,
    inflation: float | None = None,
    max_nodes: int = 2000,
) -> tuple[np.ndarray, np.ndarray]:
    """Top-down change points where the nearest-neighbour graph is cut significantly (see the module).

    Parameters
    ----------
    features : array-like of shape (m, F)
        One feature vector per time step, in time order.
    min_size : int
        Fewest rows either side of a split may keep.
    exclusion : int
        Rows at most this many steps apart are never linked (overlapping windows).
    n_neighbors : int
        Edges per row.
    threshold : float
        Smallest ``z`` of a kept split.
    inflation : float, optional
        ``ρ``, the variance inflation of dependent rows (>= 1). When None, it is estimated
        for each tested stretch as the :func:`integrated_autocorrelation_time` of its rows
        about the means of the two parts of the best split: the rows' dependence within
        the regimes (overlapping windows, a slow wander), not the change between them. A
        further change inside a part counts as dependence too, so a regime that recurs
        after the next one (A B A) is split only when the change is strong; pass a fixed
        inflation for such data.
    max_nodes : int
        Most rows a graph is built on: longer sequences are thinned to evenly spaced rows
        (``exclusion``, ``min_size`` and a given ``inflation`` shrink with them).

    Returns
    -------
    change_points : ndarray of int
        Sorted row indices, strictly inside ``(0, m)``.
    statistics : ndarray of float
        ``z`` of each change point.
    """
    h = check_finite_array(features, "features", ndim=2)
    min_size = check_int(min_size, "min_size", minimum=1)
    exclusion = check_int(exclusion, "exclusion", minimum=0)
    k = check_int(n_neighbors, "n_neighbors", minimum=1)
    threshold = check_real(threshold, "threshold")
    if inflation is not None:
        inflation = check_real(inflation, "inflation", minimum=1.0)
    max_nodes = check_int(max_nodes, "max_nodes", minimum=2)
    step = max(1, math.ceil(h.shape[0] / max_nodes))
    nodes = h[::step]
    e = math.ceil(exclusion / step)
    size = max(1, math.ceil(min_size / step))
    fixed_rho = None if inflation is None else max(1.0, inflation / step)

    found: list[tuple[int, float]] = []
    stack = [(0, nodes.shape[0])]
    while stack:
        lo, hi = stack.pop()
        m = hi - lo
        if m < 2 * size or m < 2 * e + k + 4:
            continue
        s = np.arange(m)
        best, z_best = _best_split(nodes[lo:hi], (s >= size) & (s <= m - size), k, e, fixed_rho)
        if z_best > threshold:
            found.append((lo + best, z_best))
            stack += [(lo, lo + best), (lo + best, hi)]
    found.sort()
    cps = np.array([c * step for c, _ in found], dtype=np.intp)
    return cps, np.array([z for _, z in found], dtype=np.float64)
