"""Jumps in a piecewise-smooth noisy signal: a local likelihood-ratio scan, with a check of its model.

**The model.** Around every step ``c`` the signal is, per channel, a polynomial of degree
``q - 1`` (quadratic by default) plus white Gaussian noise, over the ``2 r`` steps
``[c - r, c + r)``. A *jump* at ``c`` is a change of the polynomial (level, slope or
curvature) or of the noise variance between ``[c - r, c)`` and ``[c, c + r)``.

**The statistic** is the generalised likelihood ratio of "two polynomials, two variances"
against "one polynomial, one variance", summed over the channels (each channel's noise
is independent and has its own variance)::

    G(c) = Σ_d [2r log σ̂²_d(c - r, c + r) - r log σ̂²_d(c - r, c) - r log σ̂²_d(c, c + r)]

with ``σ̂²`` the mean squared residual of the least-squares polynomial on the stretch
(the maximum-likelihood variance). This is the classical generalised likelihood ratio
for a change in a Gaussian regression (Basseville & Nikiforov, "Detection of Abrupt
Changes", 1993), applied in a sliding stretch. Under the model without a jump it is
asymptotically χ² with ``(q + 1) D`` degrees of freedom; with few steps per side its
mean is larger (twice as large at ``r = 6``), so each channel's ``G`` is divided by its
exact null mean per degree of freedom (Bartlett's correction; the residual sums of
squares are ``σ² χ²`` and ``E[log χ²_ν] = log 2 + ψ(ν / 2)``), which keeps the
family-wise level of the search at ``alpha`` down to ``r = 5``.

**The search.** The largest ``G(c)`` above the χ² quantile at level ``alpha / T``
(Bonferroni over the ``T`` steps) is a jump; the statistics within ``r`` steps of it,
whose stretches hold it, are set aside, and the search goes on. A largest ``G`` at the
first or last tested step (``r`` or ``T - r``) is set aside with its neighbours but not
reported: it is where a jump within ``r`` steps of an end shows, not where it is.

**The check of the model.** A signal that is not piecewise smooth at the scale ``r``
(a periodic motion with sharp features, a smooth motion whose curvature changes within
``2 r`` steps, noise that is not white) breaks the model, and the search then finds
"jumps" at every cycle, or none in a texture that looks alike on both sides of every
step. So the scan checks the model on the stretches that hold no detected jump: the
*lack of fit*, the median of the polynomial's residual variance over the white-noise
variance that the stretch's second differences give, and the *null ratio*, the median
of ``G`` over the median of its χ² null. Both are about 1 where the model holds between
the jumps found, and a jump segmentation should be trusted only then, and only when the
jumps are occasional: a texture that the model does not describe is cut into segments
shorter than the ``2 r`` steps the model is checked on, and a regular train of jumps (a
sawtooth) into segments shorter than the phases a segmentation looks for
(:attr:`JumpScan.model_fits`: lack of fit and null ratio at most 2, and at most a
quarter of the steps in segments shorter than ``min_size``, by default ``2 r``).

Time is ``O(T log T · q D)`` (FFT correlations), memory ``O(T D)``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from scipy.signal import fftconvolve
from scipy.special import digamma
from scipy.stats import chi2

from .._validation import check_int, check_real, check_trajectory
from ..exceptions import ValidationError

__all__ = ["JumpScan", "jump_scan", "jump_statistic"]

_ROUNDING = 1e-12  # relative residuals below this are rounding: an exact fit
_MAX_NULL_RATIO = 2.0  # the model fits when G between the jumps is about its null (1), not twice it,
_MAX_LACK_OF_FIT = 2.0  # ... when the polynomial leaves about the noise's variance (1), not twice it,
_MAX_SHORT_FRACTION = 0.25  # ... and jumps are occasional: at most a quarter of the steps in short segments


class JumpScan(NamedTuple):
    """Result of :func:`jump_scan`.

    Attributes
    ----------
    change_points : ndarray of int
        The detected jumps, sorted.
    null_ratio : float
        Median of ``G`` over the steps whose stretches hold no detected jump, over the
        median of its χ² null (``inf`` when there is no such step).
    lack_of_fit : float
        Median over the same stretches of the polynomial's residual variance over the noise
        variance that the stretch's second differences give (about 1 where the polynomial
        describes the signal; averaged over the channels; ``inf`` when there is no such step).
    short_fraction : float
        Fraction of the steps in segments (between consecutive jumps, or a jump and an end)
        shorter than ``min_size`` (default ``2 r``: the model cannot be checked on them).
    threshold : float
        The detection threshold on ``G``.
    radii : tuple of int
        The radii whose jumps were used (the finest first).
    """

    change_points: np.ndarray
    null_ratio: float
    lack_of_fit: float
    short_fraction: float
    threshold: float
    radii: tuple[int, ...]

    @property
    def model_fits(self) -> bool:
        """Whether the signal is piecewise smooth with occasional jumps: the null ratio and the
        lack of fit are at most 2, and at most a quarter of the steps lie in segments shorter
        than ``min_size``."""
        return (
            self.null_ratio <= _MAX_NULL_RATIO
            and self.lack_of_fit <= _MAX_LACK_OF_FIT
            and self.short_fraction <= _MAX_SHORT_FRACTION
        )


def _window_variance(x: np.ndarray, length: int, degree: int) -> np.ndarray:
    """Mean squared residual of the least-squares polynomial on every window of ``length`` steps of ``x``.

    ``x`` is centred; the residual is the window's sum of squares less its projection on an
    orthonormal polynomial basis (FFT correlations). The result is floored at ``1e-12`` of
    the window's mean square (below it the difference is rounding) and at the smallest
    positive float (an all-zero window).
    """
    t = np.linspace(-1.0, 1.0, length)
    basis, _ = np.linalg.qr(np.vander(t, degree + 1, increasing=True))  # orthonormal columns
    squares = np.concatenate([[0.0], np.cumsum(x**2)])
    total = squares[length:] - squares[:-length]
    explained = sum(fftconvolve(x, column[::-1], mode="valid") ** 2 for column in basis.T)
    floor = np.maximum(_ROUNDING * total / length, np.finfo(float).tiny)
    return np.maximum((total - explained) / length, floor)


def _bartlett_factor(r: int, degree: int) -> float:
    """Exact null mean of one channel's ``G`` over its degrees of freedom (Bartlett's correction).

    Without a jump, the residual sums of squares are ``σ² χ²`` with ``r - q`` degrees of
    freedom on each side and ``2r - q`` over the whole stretch (``q = degree + 1``), and
    ``E[log χ²_ν] = log 2 + ψ(ν / 2)``, so ``E[G] = 2r [ψ((2r - q) / 2) - ψ((r - q) / 2) - log 2]``.
    """
    q = degree + 1
    mean = 2 * r * (digamma((2 * r - q) / 2) - digamma((r - q) / 2) - math.log(2.0))
    return float(mean / (q + 1))


def _lack_of_fit(x: np.ndarray, length: int, degree: int) -> np.ndarray:
    """Per window of ``length`` steps: the polynomial's residual variance over the white-noise
    variance that the window's second differences give (``Var Δ²ε = 6 σ²``), averaged over
    the non-constant channels; about 1 where the polynomial describes the signal."""
    q = degree + 1
    ratios = []
    for column in x.T:
        column = column - column.mean()
        if not np.any(column):
            continue
        residual = _window_variance(column, length, degree) * length / (length - q)  # unbiased
        squares = np.concatenate([[0.0], np.cumsum(np.diff(column, 2) ** 2)])
        m = length - 2  # second differences inside a window
        noise = (squares[m:] - squares[:-m]) / (6 * m)
        ratios.append(residual / np.maximum(noise, np.finfo(float).tiny))
    return np.mean(ratios, axis=0) if ratios else np.ones(x.shape[0] - length + 1)


def jump_statistic(signal: Any, radius: int, degree: int = 2) -> tuple[np.ndarray, np.ndarray, int]:
    """The likelihood-ratio statistic ``G(c)`` of a jump at every step ``c`` in ``[r, T - r]``.

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
    radius : int
        ``r``: each side of a tested jump spans ``r`` steps; ``2 r <= T``.
    degree : int
        Degree of the local polynomial (2: quadratic).

    Returns
    -------
    positions : ndarray of int, shape (T - 2r + 1,)
    statistic : ndarray, same shape
    dof : int
        Degrees of freedom of its χ² null, ``(degree + 2) D``.
    """
    x = check_trajectory(signal, "signal")
    n, d = x.shape
    degree = check_int(degree, "degree", minimum=0)
    r = check_int(radius, "radius", minimum=degree + 2)  # a residual left on each side
    if 2 * r > n:
        raise ValidationError(f"radius must be at most half the signal's length ({n // 2}), got {r}")
    statistic = np.zeros(n - 2 * r + 1)
    for column in x.T:
        column = column - column.mean()
        half, full = _window_variance(column, r, degree), _window_variance(column, 2 * r, degree)
        left, right = half[: n - 2 * r + 1], half[r:]
        statistic += 2 * r * np.log(full) - r * np.log(left) - r * np.log(right)
    return np.arange(r, n - r + 1), statistic / _bartlett_factor(r, degree), (degree + 2) * d


def _detect(positions: np.ndarray, statistic: np.ndarray, threshold: float, r: int) -> np.ndarray:
    """The search of the module docstring: largest statistic first, its ``r`` neighbours set aside."""
    blocked = np.zeros(positions.size, dtype=bool)
    found: list[int] = []
    above = np.flatnonzero(statistic > threshold)
    for best in above[np.argsort(-statistic[above], kind="stable")]:  # the largest first
        if not blocked[best]:
            if 0 < best < positions.size - 1:  # at an end, the jump may lie beyond the tested steps
                found.append(int(positions[best]))
            blocked[max(0, best - r) : best + r + 1] = True
    return np.sort(np.asarray(found, dtype=np.intp))


def _fit_between_jumps(
    x: np.ndarray, positions: np.ndarray, statistic: np.ndarray, dof: int, jumps: np.ndarray, r: int, degree: int
) -> tuple[float, float]:
    """Null ratio and lack of fit: medians over the stretches that hold none of ``jumps``."""
    # a stretch [p - r, p + r) holds the jump at c when |p - c| < r
    fences = np.concatenate([[-np.inf], jumps, [np.inf]])
    after = np.searchsorted(fences, positions)
    clear = np.minimum(positions - fences[after - 1], fences[after] - positions) >= r
    if not clear.any():
        return np.inf, np.inf
    lack_of_fit = _lack_of_fit(x, 2 * r, degree)
    return float(np.median(statistic[clear]) / chi2.median(dof)), float(np.median(lack_of_fit[clear]))


def jump_scan(
    signal: Any,
    radius: int,
    alpha: float = 0.01,
    degree: int = 2,
    min_size: int | None = None,
    n_scales: int = 1,
) -> JumpScan:
    """Jumps of a piecewise-smooth noisy signal, and how well the model fits between them.

    See the module docstring for the model, the statistic, the search and the check of
    the model. With ``n_scales > 1`` the scan is run again at the radii ``2 r, 4 r, ...``
    with polynomials of one degree more at each doubling (a smooth motion may turn over
    the longer stretch: a cubic follows an inflection that would look like a jump to a
    quadratic), each scale at level ``alpha / n_scales``; the longer stretches see weaker
    jumps that are far apart. A coarser scale is used while its model fits (lack of fit
    and null ratio at most 2), and its jumps are added where no jump found so far lies
    within its radius. The reported null ratio and lack of fit are the finest scale's
    (the model must hold there), the threshold too.

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
    radius : int
        ``r``, the steps on each side of a tested jump (also the shortest segment found).
    alpha : float
        Family-wise level; each scale's threshold is its χ² quantile at ``1 - alpha / (T n_scales)``.
    degree : int
        Degree of the local polynomial.
    min_size : int, optional
        The shortest segment that the model accepts as a piece between jumps (default
        ``2 r``, the stretch the model is checked on); jumps closer than that are the
        texture of the signal, and :attr:`JumpScan.short_fraction` counts the steps in
        segments shorter than it. Give the shortest phase a segmentation expects, so a
        regular train of jumps (a sawtooth) is not taken for phases.
    n_scales : int
        Number of radii ``r, 2 r, 4 r, ...`` scanned (with degrees ``degree, degree + 1, ...``).

    Returns
    -------
    JumpScan
    """
    x = check_trajectory(signal, "signal")
    alpha = check_real(alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
    n_scales = check_int(n_scales, "n_scales", minimum=1)
    positions, statistic, dof = jump_statistic(x, radius, degree)
    r, n = int(radius), x.shape[0]
    min_size = 2 * r if min_size is None else check_int(min_size, "min_size", minimum=1)
    threshold = float(chi2.isf(alpha / (n * n_scales), dof))
    jumps = _detect(positions, statistic, threshold, r)
    radii = [r]
    for scale in range(1, n_scales):
        coarse, coarse_degree = r * 2**scale, degree + scale  # a longer stretch may hold an inflection
        if 2 * coarse > n:
            break
        at, g, coarse_dof = jump_statistic(x, coarse, coarse_degree)
        found = _detect(at, g, float(chi2.isf(alpha / (n * n_scales), coarse_dof)), coarse)
        null, misfit = _fit_between_jumps(x, at, g, coarse_dof, np.union1d(jumps, found), coarse, coarse_degree)
        if null > _MAX_NULL_RATIO or misfit > _MAX_LACK_OF_FIT:
            break
        near = np.array([jumps.size > 0 and np.min(np.abs(jumps - c)) < coarse for c in found], dtype=bool)
        jumps = np.union1d(jumps, found[~near]).astype(np.intp)
        radii.append(coarse)
    lengths = np.diff(np.concatenate([[0], jumps, [n]]))
    null_ratio, lack_of_fit = _fit_between_jumps(x, positions, statistic, dof, jumps, r, degree)
    return JumpScan(
        change_points=jumps,
        null_ratio=null_ratio,
        lack_of_fit=lack_of_fit,
        short_fraction=float(lengths[lengths < min_size].sum() / n),
        threshold=threshold,
        radii=tuple(radii),
    )
