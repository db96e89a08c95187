"""Rhythmic ProMPs: a slow stroke trend plus a periodic (von Mises) waveform over the oscillation phase.

A rhythmic movement such as grating is ``y(τ) = Φ_trend(τ / T) w_trend + Ψ(θ(τ)) w_periodic``
(per dimension; Paraschos et al. 2013 define the periodic part). ``θ`` is the unwrapped phase
of the oscillation, read from each demonstration with the Hilbert transform, so the
demonstrations' cycles are aligned before their weights are averaged: averaged in time
instead, out-of-phase oscillations cancel and the mean loses its amplitude. The weight
distribution is Gaussian over ``[w_trend; w_periodic]`` exactly as for
:class:`~segpromp.promp.ProMP` (same shrinkage covariance), so conditioning on positions and
velocities is linear-Gaussian. A new execution runs at frequency ``f`` from oscillation phase
``θ₀``: ``θ(τ) = θ₀ + 2π f τ``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import linalg, signal
from sklearn.base import BaseEstimator

from ._validation import check_demonstrations, check_finite_array, check_fitted, check_int, check_times, phase_grid, split_times
from .basis import GaussianBasis, VonMisesBasis
from .exceptions import ValidationError
from .promp import check_prior, shrinkage_distribution, weight_prior

__all__ = ["RhythmicProMP", "oscillation_share", "TREND_BASES"]

# The trend is what 5 Gaussian bases over the movement represent: anything slower than about
# two cycles per movement. An oscillation is what remains.
TREND_BASES = 5
_ARRAYS = ("weights", "weight_mean", "weight_cov", "noise_var", "direction", "frequencies", "phase_offsets", "end_offsets")


def _trend_residual(y: np.ndarray, n_trend: int) -> np.ndarray:
    phi = GaussianBasis(n_trend)(phase_grid(y.shape[0]))
    weights, *_ = np.linalg.lstsq(phi, y, rcond=None)
    return y - phi @ weights


def oscillation_share(y: Any) -> float:
    """The largest share, over dimensions, of a movement's variance that lies in one oscillation.

    Each dimension of the movement ``(T, D)`` minus its trend (the fit by ``TREND_BASES``
    Gaussian bases) is transformed to a periodogram; its share is the power within ±10 % (at
    least one bin) of its strongest frequency over the dimension's power about its mean. The
    result is the largest share of any dimension, so it does not depend on the units of the
    columns (metres next to radians). A stroke (reach, hold) gives well under a half; a
    sustained oscillation most of the variance of the coordinates it moves.
    """
    values = check_finite_array(y, "y", ndim=(1, 2))
    values = values[:, None] if values.ndim == 1 else values
    if values.shape[0] < 2 * TREND_BASES:
        return 0.0
    power = np.abs(np.fft.rfft(_trend_residual(values, TREND_BASES), axis=0)) ** 2
    power[0] = 0.0
    total = (np.abs(np.fft.rfft(values - values.mean(axis=0), axis=0)) ** 2).sum(axis=0)
    shares = []
    for d in np.flatnonzero(total > 0.0):
        peak = int(np.argmax(power[:, d]))
        half_band = max(1, round(0.1 * peak))
        shares.append(power[max(1, peak - half_band) : peak + half_band + 1, d].sum() / total[d])
    return float(max(shares, default=0.0))


class RhythmicProMP(BaseEstimator):
    """A ProMP over a trend and a periodic waveform, for movements that oscillate.

    Parameters
    ----------
    n_basis : int
        Von Mises bases over one cycle of the oscillation.
    n_trend : int
        Gaussian bases of the trend over the whole movement.
    reg : float
        Ridge regularisation of each demonstration's least-squares fit, relative to the mean
        diagonal of the normal equations (as for :class:`~segpromp.promp.ProMP`).
    prior_strength, prior_scale : float
        The shrinkage prior of the weight covariance, as for :class:`~segpromp.promp.ProMP`.

    Attributes
    ----------
    n_dims_ : int
        Dimensions ``D``.
    n_features_ : int
        Weights per dimension, ``n_trend + n_basis``.
    weights_ : ndarray of shape (N, D·F), F = ``n_features_``
        Each demonstration's weights, dimension-major.
    weight_mean_, weight_cov_ : ndarray
        The Gaussian weight distribution.
    noise_var_ : ndarray of shape (D,)
        Residual variance of the fits.
    direction_ : ndarray of shape (D,)
        The oscillation's principal direction, whose projection defines the phase ``θ``
        (``θ = 0`` at its maxima).
    frequencies_ : ndarray of shape (N,)
        Each demonstration's mean frequency, cycles per unit of ``t`` (per step without ``t``).
    phase_offsets_, end_offsets_ : ndarray of shape (N,)
        Each demonstration's oscillation phase at its first and last sample, in ``[0, 2π)``.
    """

    def __init__(
        self, n_basis: int = 10, n_trend: int = TREND_BASES, reg: float = 1e-6, prior_strength: float = 1.0, prior_scale: float = 0.01
    ) -> None:
        self.n_basis = n_basis
        self.n_trend = n_trend
        self.reg = reg
        self.prior_strength = prior_strength
        self.prior_scale = prior_scale

    def _bases(self) -> tuple[GaussianBasis, VonMisesBasis]:
        return GaussianBasis(check_int(self.n_trend, "n_trend", minimum=1)), VonMisesBasis(check_int(self.n_basis, "n_basis", minimum=2))

    def fit(self, Y: Any, t: Any = None) -> "RhythmicProMP":
        """Learn the weight distribution and the timing from demonstrations ``(T_i, D)`` (or ``(N, T, D)``).

        Parameters
        ----------
        Y : array-like
            Demonstrations, as for :meth:`ProMP.fit`; each needs at least ``2 (n_trend + n_basis)`` steps.
        t : array-like or list of array-like, optional
            Times of each demonstration (default: the step index).

        Returns
        -------
        self
        """
        trend, periodic = self._bases()
        reg, prior_strength, prior_scale = check_prior(self.reg, self.prior_strength, self.prior_scale)
        demos = check_demonstrations(Y, t)
        n_features = trend.n_basis + periodic.n_basis
        shortest = min(y.shape[0] for y in demos.trajectories)
        if shortest < 2 * n_features:
            raise ValidationError(f"Y must hold demonstrations of at least {2 * n_features} steps (2 (n_trend + n_basis)), got {shortest}")
        if t is None:
            times = [np.arange(y.shape[0], dtype=float) for y in demos.trajectories]
        else:
            times = [check_times(tt, y.shape[0], f"t[{i}]") for i, (tt, y) in enumerate(zip(split_times(t, demos.n_demos), demos.trajectories))]
        residuals = [_trend_residual(y, trend.n_basis) for y in demos.trajectories]
        stacked = np.concatenate(residuals)
        _, _, vt = np.linalg.svd(stacked - stacked.mean(axis=0), full_matrices=False)
        direction = vt[0] * np.sign(vt[0][np.argmax(np.abs(vt[0]))])

        n_dims = demos.n_dims
        weights = np.empty((demos.n_demos, n_dims * n_features))
        frequencies, offsets, end_offsets = np.empty(demos.n_demos), np.empty(demos.n_demos), np.empty(demos.n_demos)
        rss, n_values = np.zeros(n_dims), 0
        for i, (y, z, tt, r) in enumerate(zip(demos.trajectories, demos.phases, times, residuals)):
            theta = np.unwrap(np.angle(signal.hilbert(r @ direction)))
            if theta[-1] < theta[0]:  # a clockwise analytic signal: the oscillation runs backwards
                theta = -theta
            frequencies[i] = (theta[-1] - theta[0]) / (2.0 * np.pi * (tt[-1] - tt[0]))
            offsets[i], end_offsets[i] = np.mod(theta[[0, -1]], 2.0 * np.pi)
            phi = self._features(trend, periodic, z, theta)
            gram = phi.T @ phi
            gram[np.diag_indices_from(gram)] += reg * np.trace(gram) / n_features
            w = linalg.solve(gram, phi.T @ y, assume_a="pos")
            weights[i] = w.T.reshape(-1)
            rss += np.sum((y - phi @ w) ** 2, axis=0)
            n_values += y.shape[0]
        values = np.concatenate(demos.trajectories)
        floor, prior = weight_prior(np.mean(values**2, axis=0), values.var(axis=0), n_features, prior_scale)
        self.weight_mean_, self.weight_cov_ = shrinkage_distribution(weights, prior, prior_strength)
        self.weights_ = weights
        self.noise_var_ = np.maximum(rss / max(n_values - demos.n_demos * n_features, 1), floor)
        self.n_dims_ = n_dims
        self.n_demos_ = demos.n_demos
        self.n_features_ = n_features
        self.direction_ = direction
        self.frequencies_ = frequencies
        self.phase_offsets_ = offsets
        self.end_offsets_ = end_offsets
        return self

    @staticmethod
    def _features(trend: GaussianBasis, periodic: VonMisesBasis, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
        # The periodic part is centred (zero mean over a cycle), so the trend alone carries the level.
        return np.hstack([trend(z), periodic(theta) - 1.0 / periodic.n_basis])

    def design(self, z: Any, duration: float, frequency: float, phase_offset: float) -> tuple[np.ndarray, np.ndarray]:
        """Feature rows for positions and for velocities (per unit of time) at phases ``z``.

        Parameters
        ----------
        z : array-like of shape (T,)
            Phases of the movement in ``[0, 1]``.
        duration : float
            Duration of the movement (``τ = z · duration``).
        frequency : float
            Cycles per unit of time.
        phase_offset : float
            Oscillation phase ``θ₀`` at ``z = 0`` (radians).

        Returns
        -------
        features, velocity_features : ndarray of shape (T, F), F = ``n_features_``
            ``y_d(τ) = features @ w_d`` and ``ẏ_d(τ) = velocity_features @ w_d``.
        """
        check_fitted(self, "weight_mean_")
        trend, periodic = self._bases()
        phases = np.asarray(z, dtype=float)
        theta = phase_offset + 2.0 * np.pi * frequency * duration * phases
        features = self._features(trend, periodic, phases, theta)
        velocity = np.hstack([trend.derivative(phases) / duration, periodic.derivative(theta) * 2.0 * np.pi * frequency])
        return features, velocity

    def arrays(self) -> dict[str, np.ndarray]:
        """The fitted state as named arrays (for model files)."""
        check_fitted(self, "weight_mean_")
        return {name: getattr(self, name + "_") for name in _ARRAYS}

    def restore(self, arrays: dict[str, np.ndarray]) -> "RhythmicProMP":
        """Set the fitted state from :meth:`arrays`, refusing inconsistent shapes; returns self."""
        trend, periodic = self._bases()
        n_features = trend.n_basis + periodic.n_basis
        values = {name: check_finite_array(arrays[name], name) for name in _ARRAYS}
        noise = values["noise_var"]
        n_dims = noise.shape[0]
        size = n_dims * n_features
        weights = values["weights"]
        expected = {
            "weights": (weights.shape[0], size),
            "weight_mean": (size,),
            "weight_cov": (size, size),
            "direction": (n_dims,),
            "frequencies": (weights.shape[0],),
            "phase_offsets": (weights.shape[0],),
            "end_offsets": (weights.shape[0],),
        }
        for name, shape in expected.items():
            if values[name].shape != shape:
                raise ValidationError(f"{name} must have shape {shape}, got {values[name].shape}")
        if np.any(noise <= 0.0) or weights.shape[0] < 1:
            raise ValidationError("noise_var must be positive and weights must hold at least one demonstration")
        for name in _ARRAYS:
            setattr(self, name + "_", values[name])
        self.n_dims_, self.n_demos_, self.n_features_ = n_dims, weights.shape[0], n_features
        return self
