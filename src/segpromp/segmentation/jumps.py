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
(the maximum-likelihood variance). Under the model without a jump, ``G(c)`` is
asymptotically χ² with ``(q + 1) D`` degrees of freedom. This is the classical
generalised likelihood ratio for a change in a Gaussian regression (Basseville &
Nikiforov, "Detection of Abrupt Changes", 1993), applied in a sliding stretch.

**The search.** The largest ``G(c)`` above the χ² quantile at level ``alpha / T``
(Bonferroni over the ``T`` steps) is a jump; the statistics within ``r`` steps of it,
whose stretches hold it, are set aside, and the search goes on. A largest ``G`` at the
first or last tested step (``r`` or ``T - r``) is set aside with its neighbours but not
reported: it is where a jump within ``r`` steps of an end shows, not where it is.

**The check of the model.** A signal that is not piecewise smooth at the scale ``r``
(a periodic motion with sharp features, a smooth motion whose curvature changes within
``2 r`` steps, noise that is not white) makes ``G`` large everywhere, and the search then
finds "jumps" at every cycle. So the scan also reports the *null ratio*: the median of
``G`` over the steps whose stretches hold no detected jump, divided by the median of its
χ² null. It is about 1 where the model holds between the jumps found, and a jump
segmentation should be trusted only then, and only when the jumps are occasional: a
texture that the model does not describe is cut into segments shorter than the ``2 r``
steps the model is checked on, which leave only a few quiet places to check it, and a
regular train of jumps (a sawtooth) into segments shorter than the phases a
segmentation looks for (:attr:`JumpScan.model_fits`: a null ratio of at most 2, and at
most a quarter of the steps in segments shorter than ``min_size``, by default ``2 r``).

Time is ``O(T log T · q D)`` (FFT correlations), memory ``O(T D)``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from scipy.signal import fftconvolve
from scipy.stats import chi2

from .._validation import check_int, check_real, check_trajectory
from ..exceptions import ValidationError

__all__ = ["JumpScan", "jump_scan", "jump_statistic"]

_ROUNDING = 1e-12  # relative residuals below this are rounding: an exact fit
_MAX_NULL_RATIO = 2.0  # the model fits when G between the jumps is about its null (1), not twice it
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
    short_fraction : float
        Fraction of the steps in segments (between consecutive jumps, or a jump and an end)
        shorter than ``min_size`` (default ``2 r``: the model cannot be checked on them).
    threshold : float
        The detection threshold on ``G``.
    """

    change_points: np.ndarray
    null_ratio: float
    short_fraction: float
    threshold: float

    @property
    def model_fits(self) -> bool:
        """Whether the signal is piecewise smooth with occasional jumps: the null ratio is at
        most 2, and at most a quarter of the steps lie in segments shorter than ``min_size``."""
        return self.null_ratio <= _MAX_NULL_RATIO and self.short_fraction <= _MAX_SHORT_FRACTION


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
    return np.arange(r, n - r + 1), statistic, (degree + 2) * d


def jump_scan(
    signal: Any, radius: int, alpha: float = 0.01, degree: int = 2, min_size: int | None = None
) -> JumpScan:
    """Jumps of a piecewise-smooth noisy signal, and how well the model fits between them.

    See the module docstring for the model, the statistic, the search and the null ratio.

    Parameters
    ----------
    signal : array-like of shape (T,) or (T, D)
    radius : int
        ``r``, the steps on each side of a tested jump (also the shortest segment found).
    alpha : float
        Family-wise level; the threshold is the χ² quantile at ``1 - alpha / T``.
    degree : int
        Degree of the local polynomial.
    min_size : int, optional
        The shortest segment that the model accepts as a piece between jumps (default
        ``2 r``, the stretch the model is checked on); jumps closer than that are the
        texture of the signal, and :attr:`JumpScan.short_fraction` counts the steps in
        segments shorter than it. Give the shortest phase a segmentation expects, so a
        regular train of jumps (a sawtooth) is not taken for phases.

    Returns
    -------
    JumpScan
    """
    alpha = check_real(alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
    positions, statistic, dof = jump_statistic(signal, radius, degree)
    r = int(radius)
    n = int(positions[-1]) + r
    min_size = 2 * r if min_size is None else check_int(min_size, "min_size", minimum=1)
    threshold = float(chi2.isf(alpha / n, dof))
    blocked = np.zeros(positions.size, dtype=bool)
    found: list[int] = []
    above = np.flatnonzero(statistic > threshold)
    for best in above[np.argsort(-statistic[above], kind="stable")]:  # the largest first
        if not blocked[best]:
            if 0 < best < positions.size - 1:  # at an end, the jump may lie beyond the tested steps
                found.append(int(positions[best]))
            blocked[max(0, best - r) : best + r + 1] = True
    change_points = np.sort(np.asarray(found, dtype=np.intp))
    # a stretch [p - r, p + r) holds the jump at c when |p - c| < r
    fences = np.concatenate([[-np.inf], change_points, [np.inf]])
    after = np.searchsorted(fences, positions)
    clear = np.minimum(positions - fences[after - 1], fences[after] - positions) >= r
    null_ratio = float(np.median(statistic[clear]) / chi2.median(dof)) if clear.any() else np.inf
    lengths = np.diff(np.concatenate([[0], change_points, [n]]))
    short_fraction = float(lengths[lengths < min_size].sum() / n)
    return JumpScan(change_points, null_ratio, short_fraction, threshold)
