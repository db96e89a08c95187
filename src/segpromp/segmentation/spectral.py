"""Spectral segmentation: the paper's eq. (2) on per-step feature vectors.

:func:`~segpromp.segmentation.spectral.spectral_state_labels` clusters any ``(T, F)`` per-step features into states
(the deep segmenter reuses it on learned hidden states); :func:`~segpromp.segmentation.spectral.refine_boundaries`
moves change points to where they best split the raw signal; :class:`SpectralSegmenter`
computes sliding-window features from the raw recording and puts the pieces together.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import sparse
from scipy.linalg import eigh
from scipy.sparse.linalg import eigsh
from scipy.stats import f as f_distribution
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits
from sklearn.neighbors import NearestNeighbors

from .._validation import check_change_points, check_finite_array, check_int, check_random_state, check_real, check_trajectory
from .features import local_descriptors
from ..exceptions import ValidationError
from .base import BaseSegmenter, labels_to_change_points, labels_to_segments, merge_short_segments

__all__ = ["SpectralSegmenter", "spectral_state_labels", "refine_boundaries", "prune_boundaries", "two_line_misfit"]


def _int_seed(rng: np.random.RandomState) -> int:
    return int(rng.randint(np.iinfo(np.int32).max))


def _landmarks(n_steps: int, max_landmarks: int) -> np.ndarray:
    """The steps the graph is built on: all of them, or ``max_landmarks`` evenly spaced in time."""
    if n_steps > max_landmarks:
        return np.unique(np.round(np.linspace(0, n_steps - 1, max_landmarks)).astype(np.intp))
    return np.arange(n_steps)


def _default_neighbours(m: int) -> int:
    """``k = max(10, ceil(2 ln m))`` for ``m`` landmarks: ``O(log m)`` keeps a random geometric graph connected."""
    return max(10, int(np.ceil(2.0 * np.log(m))))


def spectral_state_labels(
    features: Any,
    n_states: int | None = None,
    sigma: float | str | None = None,
    n_neighbors: int | None = None,
    random_state: Any = None,
    max_states: int | None = 10,
    max_landmarks: int = 1500,
    temporal: bool = True,
    exclusion: int = 0,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Cluster per-step feature vectors into states with the paper's eq. (2).

    1. Landmarks: all steps when ``T <= max_landmarks``, else ``max_landmarks`` steps
       evenly spaced in time (features of a segmentation vary smoothly in time, so this
       keeps every state that lasts longer than ``T / max_landmarks`` steps).
    2. A symmetric k-nearest-neighbour graph of the landmarks with the Gaussian affinity
       ``W_ij = exp(-‖h_i − h_j‖² / 2σ²)`` (eq. 2) on its edges (``W_ij = 0`` elsewhere);
       memory ``O(m k)``, never ``T x T``.
    3. The Laplacian ``L = D − W`` in its symmetric normalised form
       ``L_sym = D^{-1/2} L D^{-1/2}`` (Ng, Jordan & Weiss 2002): its small eigenvectors
       relax the normalised cut, which — unlike the plain ``D − W`` — does not favour
       cutting off a few weakly connected outlying steps as a "state".
    4. The number of states ``K`` is the position of the largest gap between the
       ``max_states + 1`` smallest eigenvalues of ``L_sym`` (the eigengap heuristic),
       unless ``n_states`` is given.
    5. k-means on the row-normalised embedding of the ``K`` smallest eigenvectors.
    6. Every non-landmark step takes the state of its nearest landmark in feature space.

    Parameters
    ----------
    features : array-like of shape (T, F)
        One feature vector per step.
    n_states : int, optional
        Number of states; by the eigengap when None.
    sigma : float, "local" or None
        Affinity width σ. Default: the median distance of the landmarks to their k
        nearest neighbours — scale-free (it follows the units of the features) and the
        typical distance at which a step still has neighbours. ``"local"``: Zelnik-Manor &
        Perona's (2004) local scaling, ``W_ij = exp(-‖h_i − h_j‖² / 2 σ_i σ_j)`` with ``σ_i``
        the distance of landmark ``i`` to its k-th neighbour (for states of very different
        spread); ``info["sigma"]`` is then the median ``σ_i``.
    n_neighbors : int, optional
        ``k`` of the neighbour graph. Default ``max(10, ceil(2 ln m))`` for ``m`` landmarks
        (``O(log m)`` neighbours keep a random geometric graph connected).
    random_state : None, int or RandomState
        Seed of k-means.
    max_states : int or None
        Largest number of states the eigengap may choose. None: as many as the graph can hold,
        ``m // (k + 1)`` for ``m`` landmarks and ``k`` neighbours (a state of a kNN graph holds
        each of its rows and their ``k`` neighbours; a smaller one is not a cluster of the graph).
    max_landmarks : int
        Most steps the graph is built on.
    temporal : bool
        Also link consecutive landmarks (rows are time steps in order), with the affinity
        ``exp(-1/2)`` of a neighbour pair at distance σ: the graph is then connected, and
        a few transitional steps around a jump do not become a state of their own.
    exclusion : int
        Neighbours closer than this many steps in time are not linked (trivial matches of
        overlapping windows); 0 links any neighbours.

    Returns
    -------
    labels : ndarray of int, shape (T,)
    info : dict
        ``sigma``, ``n_neighbors``, ``n_states``, ``eigenvalues`` (the smallest ones of
        ``L_sym``), ``eigenvectors`` (theirs, landmark rows, in the same order), ``landmarks``
        (indices) and ``embedding`` (landmark rows).
    """
    h = check_finite_array(features, "features", ndim=2)
    n_steps = h.shape[0]
    if n_steps < 2:
        raise ValidationError(f"features must have at least 2 rows (time steps), got shape {h.shape}")
    if max_states is not None:
        max_states = check_int(max_states, "max_states", minimum=1)
    max_landmarks = check_int(max_landmarks, "max_landmarks", minimum=2)
    exclusion = check_int(exclusion, "exclusion", minimum=0)
    rng = check_random_state(random_state)

    landmarks = _landmarks(n_steps, max_landmarks)
    hl = h[landmarks]
    m = hl.shape[0]
    if n_states is not None:
        n_states = check_int(n_states, "n_states", minimum=1, maximum=m)
    if n_neighbors is None:
        k = _default_neighbours(m)
    else:
        k = check_int(n_neighbors, "n_neighbors", minimum=1)
    k = min(k, m - 1)
    if max_states is None:
        max_states = max(1, m // (k + 1))

    if k < 1 or np.ptp(hl, axis=0).max() == 0.0:
        # all landmarks identical: one state
        return np.zeros(n_steps, dtype=np.intp), {
            "sigma": 0.0, "n_neighbors": k, "n_states": 1, "eigenvalues": np.zeros(1),
            "eigenvectors": np.full((m, 1), 1.0 / np.sqrt(m)), "landmarks": landmarks, "embedding": np.zeros((m, 1)),
        }

    # neighbours closer in time than `exclusion` steps are trivial matches (overlapping
    # windows): skip them so that the graph links recurring, not merely adjacent, steps
    gap = int(np.ceil(exclusion / max(1.0, n_steps / m))) if exclusion else 0
    k = min(k, m - 1 - 2 * gap) if m - 1 - 2 * gap >= 1 else min(k, m - 1)
    gap = gap if m - 1 - 2 * gap >= 1 else 0
    n_query = min(m, k + 1 + 2 * gap)
    nn = NearestNeighbors(n_neighbors=n_query).fit(hl)
    dist, ind = nn.kneighbors(hl)
    far = np.abs(ind - np.arange(m)[:, None]) > gap
    far[:, 0] &= ind[:, 0] != np.arange(m)
    order = np.argsort(~far, axis=1, kind="stable")[:, :k]
    dist, ind = np.take_along_axis(dist, order, 1), np.take_along_axis(ind, order, 1)
    if isinstance(sigma, str) and sigma != "local":
        raise ValidationError(f'sigma must be a positive number, "local" or None, got {sigma!r}')
    if sigma == "local":
        # Zelnik-Manor & Perona's local scaling: σ_i σ_j, σ_i the distance to i's k-th neighbour
        local = np.maximum(dist[:, -1], np.finfo(float).tiny)
        weights = np.exp(-0.5 * (dist / np.sqrt(local[:, None] * local[ind])) ** 2)
        sigma = float(np.median(local))
    else:
        if sigma is None:
            sigma = float(np.median(dist))
            if sigma <= 0.0:
                positive = dist[dist > 0]
                sigma = float(np.median(positive)) if positive.size else 1.0
        else:
            sigma = check_real(sigma, "sigma", minimum=0.0, strict=True)
        weights = np.exp(-0.5 * (dist / sigma) ** 2)  # eq. (2); σ divides first, so no σ² overflows
    rows = np.repeat(np.arange(m), k)
    W = sparse.csr_matrix((weights.ravel(), (rows, ind.ravel())), shape=(m, m))
    W = W.maximum(W.T)  # symmetric kNN graph
    if temporal:
        # link consecutive landmarks with the affinity of a typical neighbour pair (eq. 2 at
        # distance σ): the graph is connected, and a normalised cut will not split off the
        # few transitional steps around a jump as a state of their own
        step = np.full(m - 1, np.exp(-0.5))
        chain = sparse.diags([step, step], [-1, 1], shape=(m, m), format="csr")
        W = W.maximum(chain)
    degree = np.asarray(W.sum(axis=1)).ravel()
    d_inv_sqrt = 1.0 / np.sqrt(np.maximum(degree, np.finfo(float).tiny))
    # L_sym = I - D^{-1/2} W D^{-1/2}; its smallest eigenvectors are the largest of A
    A = sparse.diags(d_inv_sqrt) @ W @ sparse.diags(d_inv_sqrt)
    # a given number of states needs its own eigenvectors, however few the eigengap may choose;
    # eigsh needs fewer eigenpairs than landmarks
    n_eig = min(m - 1, max(max_states, n_states or 0) + 1)
    if m <= 200 or (not temporal and m <= 1000):
        # dense and exact: Lanczos (below) can miss repeated eigenvalues of a disconnected
        # graph (the temporal links keep the graph connected)
        values, vectors = eigh(A.toarray(), subset_by_index=[m - n_eig, m - 1])
    else:
        # the largest eigenpairs of the sparse A; a fixed start vector keeps it deterministic
        values, vectors = eigsh(A, k=n_eig, which="LA", v0=np.sqrt(degree) + 1e-3, tol=1e-8)
        order = np.argsort(values)
        values, vectors = values[order], vectors[:, order]
    eigenvalues = np.clip(1.0 - values[::-1], 0.0, 2.0)
    vectors = vectors[:, ::-1]

    if n_states is None:
        gaps = np.diff(eigenvalues)
        n_states = int(np.argmax(gaps[: max_states])) + 1 if gaps.size else 1
    if n_states == 1:
        landmark_labels = np.zeros(m, dtype=np.intp)
        embedding = vectors[:, :1]
    else:
        embedding = vectors[:, :n_states]
        norms = np.linalg.norm(embedding, axis=1, keepdims=True)
        embedding = embedding / np.maximum(norms, np.finfo(float).tiny)
        km = KMeans(n_clusters=n_states, n_init=10, random_state=_int_seed(rng))
        # at most a few thousand small rows: one thread is fastest and never oversubscribes
        with threadpool_limits(limits=1, user_api="openmp"):
            landmark_labels = km.fit_predict(embedding).astype(np.intp)

    if m == n_steps:
        labels = landmark_labels
    else:
        nearest = NearestNeighbors(n_neighbors=1).fit(hl).kneighbors(h, return_distance=False)[:, 0]
        labels = landmark_labels[nearest]
    info = {
        "sigma": sigma, "n_neighbors": k, "n_states": int(n_states), "eigenvalues": eigenvalues,
        "eigenvectors": vectors, "landmarks": landmarks, "embedding": embedding,
    }
    return labels, info


def _prefix_sums(x: np.ndarray) -> list[np.ndarray]:
    """Cumulative sums of ``t, t², x, t x, x²`` (``t`` centred) for O(1) line fits of any stretch."""
    t = (np.arange(x.shape[0], dtype=np.float64) - x.shape[0] / 2.0)[:, None]
    return [np.concatenate([np.zeros((1, v.shape[1])), np.cumsum(v, axis=0)]) for v in (t, t * t, x, t * x, x * x)]


def _line_residuals(prefix: list[np.ndarray], lo: int, hi: int) -> np.ndarray:
    """Residual sum of squares of one least-squares line per channel over ``[lo, hi)``, per channel."""
    s0 = hi - lo
    if s0 < 2:
        return np.zeros(prefix[2].shape[1])
    st, stt, sy, sty, syy = (p[hi] - p[lo] for p in prefix)
    var_t = float(stt[0] - st[0] * st[0] / s0)
    cov = sty - st * sy / s0
    var_y = syy - sy * sy / s0
    explained = cov * cov / var_t if var_t > 0.0 else 0.0
    return np.maximum(var_y - explained, 0.0)


def _piecewise_linear_sse(prefix: list[np.ndarray], lo: int, hi: int) -> float:
    """Residual sum of squares of one least-squares line per channel over ``[lo, hi)``, summed over the channels."""
    return float(np.sum(_line_residuals(prefix, lo, hi)))


def refine_boundaries(
    signal: Any, change_points: Any, radius: int, min_size: int = 2, max_misfit: float | None = None, cost: str = "lines"
) -> np.ndarray:
    """Move each change point, within ``radius`` steps, to where it best splits the raw signal.

    Around every change point ``c`` (between its neighbours ``a`` and ``b``), the
    stretch ``[max(a, c - 2 radius), min(b, c + 2 radius))`` is split at each candidate
    ``s`` with ``|s - c| <= radius`` into two parts; the boundary moves to the ``s`` whose
    parts the model of ``cost`` fits best. Sums are cumulative, so the cost is
    ``O(T D + C radius D)`` for lines and ``O(C radius D²)`` more for Gaussians. Change
    points are processed left to right using the already-refined left neighbour, and stay
    sorted and unique.

    ``cost="lines"``: one least-squares line per channel on either side, the total residual
    (a level, slope or amplitude change all raise the residual of a wrong split). Two
    lines locate a jump; they say little about a change between two smooth motions that
    neither fits. With ``max_misfit``, a change point moves only where the two lines do
    fit: where their :func:`two_line_misfit` at the best split is at most ``max_misfit``.

    ``cost="gaussian"``: one Gaussian per side with its own mean and covariance, scored by
    its negative maximum log-likelihood ``½ n log det Σ`` (up to constants; a ridge of
    ``1e-6`` of the stretch's mean variance keeps short sides regular). It also places a
    change of spread or of the channels' correlation, such as an oscillation that starts,
    where the residual of two lines hardly depends on the split.

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
        The raw signal (scale each channel beforehand if channels differ in units).
    change_points : array-like of int
        Sorted, strictly inside ``(0, T)``.
    radius : int
        Largest move in steps.
    min_size : int
        Smallest segment a move may leave.
    max_misfit : float, optional
        Largest ratio of the two lines' residual variance to the noise variance at which a
        change point still moves; None moves every one. Lines only.
    cost : {"lines", "gaussian"}
        The model of either side of a split.

    Returns
    -------
    ndarray of int
    """
    x = check_trajectory(signal, "signal")
    radius = check_int(radius, "radius", minimum=0)
    min_size = check_int(min_size, "min_size", minimum=1)
    if cost not in ("lines", "gaussian"):
        raise ValidationError(f"cost must be 'lines' or 'gaussian', got {cost!r}")
    if max_misfit is not None:
        if cost != "lines":
            raise ValidationError("max_misfit applies to cost='lines' only")
        max_misfit = check_real(max_misfit, "max_misfit", minimum=0.0)
    cps = check_change_points(change_points, x.shape[0]).copy()
    if cps.size == 0 or radius == 0:
        return cps
    prefix = _prefix_sums(x) if cost == "lines" else None
    for i, c in enumerate(cps):
        a = cps[i - 1] if i > 0 else 0
        b = cps[i + 1] if i + 1 < cps.size else x.shape[0]
        if prefix is None:
            best = _best_gaussian_split(x, int(c), int(a), int(b), radius, min_size)
        else:
            best = _best_line_split(x, prefix, int(c), int(a), int(b), radius, min_size)
        if best is not None and (max_misfit is None or best[1] <= max_misfit):
            cps[i] = best[0]
    return cps


def _split_range(c: int, a: int, b: int, radius: int, min_size: int) -> tuple[int, int, int, int] | None:
    """The stretch ``[lo, hi) = [max(a, c - 2 radius), min(b, c + 2 radius))`` around change point ``c``
    (neighbours ``a``, ``b``) and its candidate splits ``first .. last`` (``|s - c| <= radius``, at least
    ``min_size`` steps either side); None when there is none."""
    lo, hi = max(a, c - 2 * radius), min(b, c + 2 * radius)
    first, last = max(lo + min_size, c - radius), min(hi - min_size, c + radius)
    return None if first > last else (lo, hi, first, last)


def _best_line_split(
    x: np.ndarray, prefix: list[np.ndarray], c: int, a: int, b: int, radius: int, min_size: int
) -> tuple[int, float] | None:
    """The split ``s`` of :func:`_split_range` that two lines per channel fit best, and their misfit there
    (see :func:`two_line_misfit`); None when no split leaves ``min_size`` steps either side."""
    if (bounds := _split_range(c, a, b, radius, min_size)) is None:
        return None
    lo, hi, first, last = bounds
    costs = [_piecewise_linear_sse(prefix, lo, s) + _piecewise_linear_sse(prefix, s, hi) for s in range(first, last + 1)]
    best = int(np.argmin(costs))
    noise = 0.5 * float(np.mean(np.var(np.diff(x[lo:hi], axis=0), axis=0)))
    misfit = costs[best] / ((hi - lo) * x.shape[1]) / max(noise, np.finfo(float).tiny)
    return first + best, misfit


def _best_gaussian_split(x: np.ndarray, c: int, a: int, b: int, radius: int, min_size: int) -> tuple[int, float] | None:
    """The split ``s`` of :func:`_split_range` at which two Gaussians (own mean and covariance each) fit best,
    and its cost ``½ Σ n log det Σ``; None when no split leaves ``min_size`` steps either side."""
    if (bounds := _split_range(c, a, b, radius, min_size)) is None:
        return None
    lo, hi, first, last = bounds
    stretch = x[lo:hi]
    dims = stretch.shape[1]
    ridge = 1e-6 * max(float(np.mean(np.var(stretch, axis=0))), np.finfo(float).tiny) * np.eye(dims)
    sums = np.concatenate([np.zeros((1, dims)), np.cumsum(stretch, axis=0)])
    squares = np.concatenate([np.zeros((1, dims, dims)), np.cumsum(stretch[:, :, None] * stretch[:, None, :], axis=0)])
    splits = np.arange(first, last + 1) - lo
    total = np.zeros(splits.size)
    for part_sums, part_squares, size in (
        (sums[splits], squares[splits], splits),
        (sums[-1] - sums[splits], squares[-1] - squares[splits], hi - lo - splits),
    ):
        mean = part_sums / size[:, None]
        covariance = part_squares / size[:, None, None] - mean[:, :, None] * mean[:, None, :] + ridge
        total += 0.5 * size * np.linalg.slogdet(covariance)[1]
    best = int(np.argmin(total))
    return first + best, float(total[best])


def two_line_misfit(signal: Any, change_point: int, radius: int, lo: int = 0, hi: int | None = None) -> float:
    """How far two lines are from fitting the signal around a change point, in units of its noise.

    The stretch ``[max(lo, c - 2 radius), min(hi, c + 2 radius))`` is split at the ``s``
    within ``radius`` of ``c`` where one least-squares line per channel on either side fits
    best (as :func:`~segpromp.segmentation.spectral.refine_boundaries` does); the misfit is their residual variance per
    value divided by the stretch's noise variance, estimated as half the variance of its
    first differences (exact for white noise on a slowly varying signal; a jump in the
    stretch adds to it, so the misfit of a stretch with a jump is below 1). At most about 1 where a
    jump or kink in a noisy, locally straight signal is all there is; far above 1 where
    the signal is a smooth motion that lines do not describe, so that tests and moves
    based on lines say nothing there.

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
        The raw (scaled) signal.
    change_point : int
        ``c``, strictly inside ``(lo, hi)``.
    radius : int
        Half the stretch is ``2 radius`` steps; the split moves at most ``radius``.
    lo, hi : int
        Bounds of the stretch (e.g. the neighbouring change points); default the whole signal.

    Returns
    -------
    float
        ``inf`` when the stretch is too short to split.
    """
    x = check_trajectory(signal, "signal")
    hi = x.shape[0] if hi is None else check_int(hi, "hi", minimum=2, maximum=x.shape[0])
    lo = check_int(lo, "lo", minimum=0, maximum=hi - 2)
    c = check_int(change_point, "change_point", minimum=lo + 1, maximum=hi - 1)
    radius = check_int(radius, "radius", minimum=1)
    best = _best_line_split(x, _prefix_sums(x), c, lo, hi, radius, 2)
    return np.inf if best is None else best[1]


def prune_boundaries(signal: Any, change_points: Any, radius: int, alpha: float = 0.01) -> np.ndarray:
    """Keep only the change points where a split of the raw signal is statistically significant.

    Each change point ``c`` is tested on the stretch ``[max(a, c - 2 radius),
    min(b, c + 2 radius))`` (``a`` the last kept change point, ``b`` the next one) by an
    F-test of "one least-squares line per channel" against "two lines split at ``c``"
    (``2D + 1`` extra parameters counting the location). Comparing against the split's
    own residual makes the test scale-free and tolerant of a smooth signal that a line
    fits only roughly. The level is Bonferroni-corrected for the ``T`` positions where a
    boundary could have been placed, ``alpha / T``, so ``alpha`` bounds the chance of
    keeping any spurious boundary in a stationary stretch.

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
        The raw (scaled) signal.
    change_points : array-like of int
        Sorted, strictly inside ``(0, T)``.
    radius : int
        Half the tested stretch is ``2 radius`` steps.
    alpha : float
        Family-wise significance level in ``(0, 1)``.

    Returns
    -------
    ndarray of int
        The kept change points (a subset, in order).
    """
    x = check_trajectory(signal, "signal")
    n, d = x.shape
    radius = check_int(radius, "radius", minimum=1)
    alpha = check_real(alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
    cps = check_change_points(change_points, n)
    prefix = _prefix_sums(x)
    extra, full = 2 * d + 1, 4 * d + 1
    kept: list[int] = []
    for i, c in enumerate(cps):
        a = kept[-1] if kept else 0
        b = int(cps[i + 1]) if i + 1 < cps.size else n
        lo, hi = max(a, int(c) - 2 * radius), min(b, int(c) + 2 * radius)
        split = _piecewise_linear_sse(prefix, lo, int(c)) + _piecewise_linear_sse(prefix, int(c), hi)
        gain = _piecewise_linear_sse(prefix, lo, hi) - split
        dof = (hi - lo) * d - full
        if dof < 1:
            kept.append(int(c))  # too short to test: keep
            continue
        statistic = (gain / extra) / max(split / dof, np.finfo(float).tiny)
        if statistic > f_distribution.ppf(1.0 - alpha / n, extra, dof):
            kept.append(int(c))
    return np.asarray(kept, dtype=np.intp)


class SpectralSegmenter(BaseSegmenter):
    """Segmentation by spectral clustering (paper eq. 2) of sliding-window features.

    Pipeline, for one recording or several at once (then the states are shared):

    1. Every channel is centred by its median and divided by its standard deviation
       (pooled over the recordings), so channels in different units weigh the same.
    2. Per-step features at the window lengths ``w0, 2 w0, 4 w0`` (``scales``; default
       ``w0 = max(5, T_min // 100)``, a fixed fraction of the shortest recording):

       * the phase-invariant local amplitude of :func:`~segpromp.segmentation.features.quadrature_amplitude` (local
         level and slope over ``w0``), running-median filtered over ``2 w0 + 1`` and
         ``4 w0 + 1`` steps (robust to the spikes that jumps leave in a local slope);
       * :func:`~segpromp.segmentation.features.window_features` (local level, slope × w, amplitude about the local
         trend) at ``2 w0`` and ``4 w0``.

       Level and slope are in the units of the scaled channel, the two amplitudes
       ``log(a + ν)`` above the channel's :func:`~segpromp.segmentation.features.noise_level` ``ν``
       (no per-feature whitening, which would blow up features that are pure noise).
    3. :func:`~segpromp.segmentation.spectral.spectral_state_labels` (eq. 2 affinity on a kNN graph, normalised
       Laplacian, eigengap, k-means).
    4. Runs shorter than ``min_duration`` (default ``2 w0``, about the width of the
       transition a jump leaves in the windowed features) merged into a neighbour
       (:func:`~segpromp.segmentation.base.merge_short_segments`).
    5. If ``refine``, every boundary moved by at most ``2 w0`` steps to where it best
       splits the scaled raw signal (:func:`~segpromp.segmentation.spectral.refine_boundaries`); slivers shorter than
       ``min_duration`` that two boundaries drawn to one jump leave are merged, and the
       boundaries refined once more.
    6. Unless ``alpha`` is None, boundaries where splitting the raw signal is not
       significant (:func:`~segpromp.segmentation.spectral.prune_boundaries`, level ``alpha / T``) are dropped; the merged
       stretch takes the label of its longest part.

    Memory and time are ``O(T (F + k))`` apart from the landmark graph, which is at most
    ``max_landmarks`` steps; no ``T x T`` matrix is built.

    Parameters
    ----------
    n_states : int, optional
        Number of states to cluster into (an upper bound on ``n_states_``, see
        :class:`~segpromp.segmentation.base.BaseSegmenter`); chosen by the eigengap when None.
    scales : sequence of three int, optional
        Window lengths ``(w0, w1, w2)`` in steps; default ``(w0, 2 w0, 4 w0)``.
    min_duration : int, optional
        Shortest segment kept, in steps; default ``w0``.
    sigma, n_neighbors : optional
        Passed to :func:`~segpromp.segmentation.spectral.spectral_state_labels` (median kNN distance, ``O(log m)``).
    max_states : int
        Largest number of states the eigengap may choose.
    refine : bool
        Refine the boundaries on the raw signal.
    alpha : float or None
        Family-wise level of the boundary test of :func:`~segpromp.segmentation.spectral.prune_boundaries`; None keeps
        every boundary.
    max_landmarks : int
        Most steps the affinity graph is built on (long recordings are subsampled).
    random_state : None, int or RandomState
        Seed of k-means.

    Attributes
    ----------
    features_ : ndarray of shape (T, F), or list of them
        The per-step features that were clustered.
    spectral_info_ : dict
        What :func:`~segpromp.segmentation.spectral.spectral_state_labels` returned besides the labels.
    scales_ : tuple of int
        The window lengths used.
    change_points_, labels_, segments_, n_recordings_, n_states_
        See :class:`~segpromp.segmentation.base.BaseSegmenter`.
    """

    _per_recording_attributes = ("features_",)
    _requested_states = "n_states"
    _min_length = 8

    def __init__(
        self,
        n_states: int | None = None,
        scales: Any = None,
        min_duration: int | None = None,
        sigma: float | None = None,
        n_neighbors: int | None = None,
        max_states: int = 10,
        refine: bool = True,
        alpha: float | None = 0.01,
        max_landmarks: int = 1000,
        random_state: Any = None,
    ):
        self.n_states = n_states
        self.scales = scales
        self.min_duration = min_duration
        self.sigma = sigma
        self.n_neighbors = n_neighbors
        self.max_states = max_states
        self.refine = refine
        self.alpha = alpha
        self.max_landmarks = max_landmarks
        self.random_state = random_state

    def _check_scales(self, t_min: int) -> tuple[int, int, int]:
        if self.scales is None:
            w0 = max(5, t_min // 100)
            return w0, 2 * w0, 4 * w0
        scales = np.asarray(self.scales)
        if scales.shape != (3,) or not np.issubdtype(scales.dtype, np.integer) or np.any(scales < 2):
            raise ValidationError(f"scales must be three integer window lengths >= 2, got {self.scales!r}")
        return tuple(int(v) for v in scales)

    @staticmethod
    def _features(scaled: list[np.ndarray], scales: tuple[int, int, int]) -> list[np.ndarray]:
        w0, w1, w2 = scales
        # amplitudes on DeepSegmenter's log scale: better on five of the six suites of
        # benchmarks/segmentation.py, and on every one left out (method spectral_linear_amplitudes)
        return local_descriptors(scaled, w0, median_sizes=(2 * w0 + 1, 4 * w0 + 1), scales=(w1, w2), log_amplitudes=True)

    @staticmethod
    def _prune(x: np.ndarray, labels: np.ndarray, radius: int, alpha: float) -> np.ndarray:
        """Drop insignificant boundaries.

        A merged stretch takes the label of its longest part among those whose label
        differs from both neighbouring stretches (so that kept boundaries stay), else of
        its longest part.
        """
        segments = labels_to_segments(labels)
        kept = set(prune_boundaries(x, labels_to_change_points(labels), radius, alpha).tolist())
        groups: list[list[tuple[int, int, int]]] = [[segments[0]]]
        for seg in segments[1:]:
            if seg[0] in kept:
                groups.append([seg])
            else:
                groups[-1].append(seg)
        out = labels.copy()
        previous = None
        for j, group in enumerate(groups):
            following = groups[j + 1][0][2] if j + 1 < len(groups) else None
            allowed = [g for g in group if g[2] not in (previous, following)] or group
            label = max(allowed, key=lambda g: g[1] - g[0])[2]
            out[group[0][0] : group[-1][1]] = label
            previous = label
        return out

    @staticmethod
    def _refine(x: np.ndarray, labels: np.ndarray, radius: int) -> np.ndarray:
        cps = refine_boundaries(x, labels_to_change_points(labels), radius=radius)
        bounds = np.concatenate([[0], cps, [x.shape[0]]])
        return np.repeat([seg[2] for seg in labels_to_segments(labels)], np.diff(bounds))

    def _fit_labels(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        t_min = min(r.shape[0] for r in recordings)
        scales = self._check_scales(t_min)
        if self.min_duration is None:
            min_duration = 2 * scales[0]
        else:
            min_duration = check_int(self.min_duration, "min_duration", minimum=1)
        alpha = None if self.alpha is None else check_real(self.alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
        pooled = np.concatenate(recordings)
        spread = np.std(pooled, axis=0)
        spread[spread == 0] = 1.0
        scaled = [(r - np.median(pooled, axis=0)) / spread for r in recordings]
        features = self._features(scaled, scales)
        labels, self.spectral_info_ = spectral_state_labels(
            np.concatenate(features), n_states=self.n_states, sigma=self.sigma,
            n_neighbors=self.n_neighbors, random_state=self.random_state,
            max_states=self.max_states, max_landmarks=self.max_landmarks,
        )
        out = []
        for x, lab in zip(scaled, np.split(labels, np.cumsum([r.shape[0] for r in recordings])[:-1])):
            lab = merge_short_segments(lab, min_duration)
            if self.refine:
                lab = self._refine(x, lab, 2 * scales[0])
                # two boundaries drawn to the same jump leave a sliver: merge it, refine again
                lab = self._refine(x, merge_short_segments(lab, min_duration), 2 * scales[0])
            if self.alpha is not None:
                lab = self._prune(x, lab, 2 * scales[0], alpha)
            out.append(lab)
        self.features_ = features
        self.scales_ = scales
        return out
