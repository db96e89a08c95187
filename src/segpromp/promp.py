"""Probabilistic Movement Primitives (Paraschos et al. 2013) with the paper's model ``τ = Φw + ε`` (eq. 4).

Each dimension ``d`` of a trajectory is ``y_d(z) = φ(z)ᵀ w_d + ε_d`` on the phase
``z ∈ [0, 1]`` with ``K`` Gaussian basis functions ``φ``, and the stacked weights
``w = [w_0; w_1; ...; w_{D-1}]`` (dimension-major, ``D·K`` values) follow a full Gaussian
``N(μ_w, Σ_w)``, so that couplings between time steps and between dimensions are kept and
every prediction carries its uncertainty.

All computations work per dimension block on the ``(T, K)`` basis matrix shared by the
dimensions; no ``(T·D) x (T·D)`` matrix and no block-diagonal basis is ever built, and the
cost is linear in the number of demonstrations and of time steps.
"""

from __future__ import annotations

from pathlib import Path
from collections.abc import Iterator
from typing import Any

import numpy as np
from scipy import linalg
from sklearn.base import BaseEstimator, clone

from . import io
from ._validation import (
    Demonstrations,
    check_demonstrations,
    check_dims,
    check_finite_array,
    check_fitted,
    check_int,
    check_phase,
    check_random_state,
    check_real,
    check_variance,
    phase_grid,
)
from .basis import GaussianBasis
from .exceptions import ModelFileError, ValidationError

__all__ = ["ProMP", "restore_fitted"]

# Demonstrations are processed in chunks of about this many values to bound temporary memory.
_CHUNK_VALUES = 2_000_000


def _psd_sqrt(cov: np.ndarray) -> np.ndarray:
    """A square root ``S`` with ``S Sᵀ = cov`` that also works for singular covariances."""
    eigval, eigvec = np.linalg.eigh(cov)
    return eigvec * np.sqrt(np.clip(eigval, 0.0, None))


def _solve_innovation(
    gram: np.ndarray, rhs: np.ndarray, innovation: np.ndarray, scale: float, magnitude: float
) -> tuple[np.ndarray, np.ndarray]:
    """``gram⁻¹ rhs`` and ``gram⁻¹ innovation`` for a symmetric PSD ``gram``, by its pseudo-inverse when singular.

    A direction in which ``gram`` vanishes (relative to ``scale``, the size of the prior
    predictive variance) is a constraint that already holds exactly: it is dropped, after
    checking that the innovation there is zero relative to ``magnitude`` (the size of the
    values), since conditioning cannot move a value the distribution already pins.
    """
    threshold = 1e-10 * scale
    try:
        factor = linalg.cho_factor(gram, lower=True)
        if np.min(np.diag(factor[0])) ** 2 > threshold:
            return linalg.cho_solve(factor, rhs), linalg.cho_solve(factor, innovation)
    except linalg.LinAlgError:
        pass
    eigval, eigvec = np.linalg.eigh(gram)
    kept = eigval > threshold
    pinned = eigvec[:, ~kept].T @ innovation
    if pinned.size and np.abs(pinned).max() > 1e-6 * magnitude:
        raise ValidationError(
            "the via-points contradict a constraint the distribution already holds exactly "
            f"(an exact via-point repeated with another value, off by {float(np.abs(pinned).max()):.3g}); "
            "give them a positive var or one value"
        )
    inverse = (eigvec[:, kept] / eigval[kept]) @ eigvec[:, kept].T
    return inverse @ rhs, inverse @ innovation


# The weight covariance holds (D·K)² values: this bound keeps it under 800 MB.
MAX_WEIGHTS = 10_000


def shrinkage_distribution(weights: np.ndarray, prior_var: np.ndarray, prior_strength: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean and conjugate shrinkage covariance of demonstration weights ``(N, M)``.

    ``Σ_w = (Σ_i (w_i - μ_w)(w_i - μ_w)ᵀ + ν₀ diag(prior_var)) / (N + ν₀)`` (see :class:`ProMP`).
    """
    mean = weights.mean(axis=0)
    centered = weights - mean
    cov = (centered.T @ centered + prior_strength * np.diag(prior_var)) / (weights.shape[0] + prior_strength)
    return mean, 0.5 * (cov + cov.T)


def weight_prior(mean_sq: np.ndarray, signal_var: np.ndarray, n_features: int, prior_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The floor of each dimension's variances and the shrinkage prior's per-weight variances.

    The floor, ``1e-12`` times the dimension's mean square, is relative to the data so that a
    change of units changes nothing; the prior is ``prior_scale`` times the dimension's value
    variance for each of its ``n_features`` weights (see :class:`ProMP`).
    """
    floor = np.maximum(1e-12 * mean_sq, np.finfo(float).tiny)
    return floor, np.repeat(prior_scale * np.maximum(signal_var, floor), n_features)


def check_prior(reg: Any, prior_strength: Any, prior_scale: Any) -> tuple[float, float, float]:
    """``reg``, ``prior_strength`` and ``prior_scale`` checked (the scale must be positive when the prior counts)."""
    reg = check_real(reg, "reg", minimum=0.0)
    strength = check_real(prior_strength, "prior_strength", minimum=0.0)
    return reg, strength, check_real(prior_scale, "prior_scale", minimum=0.0, strict=strength > 0)


def _check_size(n_basis: int, n_dims: int, n_steps: int) -> None:
    """Refuse more bases than the longest demonstration has steps, or a weight covariance too large to hold."""
    if n_basis > n_steps:
        raise ValidationError(
            f"n_basis must be at most the number of steps of the longest demonstration ({n_steps}), got {n_basis}: "
            "no demonstration could determine the extra weights"
        )
    if n_basis * n_dims > MAX_WEIGHTS:
        raise ValidationError(
            f"n_basis * dimensions must be at most {MAX_WEIGHTS} (the weight covariance holds its square), "
            f"got {n_basis} * {n_dims} = {n_basis * n_dims}"
        )


class ProMP(BaseEstimator):
    """Probabilistic Movement Primitive with a full Gaussian weight distribution.

    Parameters
    ----------
    n_basis : int
        Number of Gaussian basis functions ``K`` per dimension; at most the number of steps
        of the longest demonstration, and ``K·D ≤ 10 000``.
    width : float, optional
        Standard deviation of each basis function in phase units (default ``1 / n_basis``).
    normalized : bool
        Use normalised basis functions (a partition of unity), as in Paraschos et al. 2013.
    reg : float
        Ridge regularisation of the per-demonstration least-squares fit (the regularised
        Moore-Penrose pseudoinverse), relative to the mean diagonal of ``ΦᵀΦ`` so it does
        not depend on the number of time steps: ``w = (ΦᵀΦ + λI)⁻¹ Φᵀ y`` with
        ``λ = reg · tr(ΦᵀΦ) / K``.
    prior_strength : float
        Weight ``ν₀`` (in pseudo-demonstrations) of the prior covariance in the shrinkage
        estimate of the weight covariance (see Notes). 0 gives the plain maximum-likelihood
        covariance, which is singular for fewer demonstrations than weights.
    prior_scale : float
        Prior variance of each weight as a fraction of the variance of the demonstrations'
        values in that dimension.

    Attributes
    ----------
    basis_ : GaussianBasis
        The basis functions.
    n_dims_ : int
        Number of dimensions ``D``.
    n_demos_ : int
        Number of demonstrations the model was learned from.
    weights_ : ndarray of shape (N, D*K)
        Least-squares weights of each demonstration, dimension-major (only after ``fit``).
    weight_mean_ : ndarray of shape (D*K,)
        Mean ``μ_w`` of the weight distribution.
    weight_cov_ : ndarray of shape (D*K, D*K)
        Covariance ``Σ_w`` of the weight distribution (symmetric positive definite after ``fit``).
    noise_var_ : ndarray of shape (D,)
        Variance of the observation noise ``ε`` per dimension (residual variance of the fits).

    Notes
    -----
    The weight covariance is the posterior-mean form of a conjugate shrinkage estimate,

        ``Σ_w = (Σ_i (w_i - μ_w)(w_i - μ_w)ᵀ + ν₀ Σ₀) / (N + ν₀)``,

    with the prior ``Σ₀ = prior_scale · diag(s²_0 I_K, ..., s²_{D-1} I_K)``, where ``s²_d`` is the
    variance of all demonstrated values of dimension ``d``. It is positive definite for any
    ``N ≥ 1`` (a single demonstration gives ``ν₀ Σ₀ / (1 + ν₀)``) and tends to the sample
    covariance as ``N`` grows.

    The observation noise is ``σ²_d = RSS_d / max(Σ_i T_i - N K, 1)``, floored at ``1e-12``
    times the mean square of dimension ``d`` so that likelihoods stay finite for noise-free
    data. Every floor is relative to the data, so scaling the demonstrations by ``a`` scales
    means by ``a``, variances by ``a²`` and shifts log-likelihoods by ``-T D log|a|``.
    """

    def __init__(
        self,
        n_basis: int = 20,
        width: float | None = None,
        normalized: bool = True,
        reg: float = 1e-6,
        prior_strength: float = 1.0,
        prior_scale: float = 0.01,
    ) -> None:
        self.n_basis = n_basis
        self.width = width
        self.normalized = normalized
        self.reg = reg
        self.prior_strength = prior_strength
        self.prior_scale = prior_scale

    # ------------------------------------------------------------------ fitting
    def _make_basis(self) -> GaussianBasis:
        if not isinstance(self.normalized, (bool, np.bool_)):
            raise ValidationError(f"normalized must be True or False, got {self.normalized!r}")
        return GaussianBasis(check_int(self.n_basis, "n_basis", minimum=1), self.width, self.normalized)

    def _check_hyperparameters(self) -> tuple[float, float]:
        """Check ``reg``, ``prior_strength`` and ``prior_scale``; returns the prior's strength and scale."""
        _, prior_strength, prior_scale = check_prior(self.reg, self.prior_strength, self.prior_scale)
        return prior_strength, prior_scale

    def _ridge(self, gram: np.ndarray) -> np.ndarray:
        reg = check_real(self.reg, "reg", minimum=0.0)
        if not np.trace(gram) > 0.0:
            raise ValidationError(
                f"the basis functions are zero at every phase of a demonstration (width={self.width!r} "
                "is too narrow for unnormalised bases); use a wider width or normalized=True"
            )
        lam = reg * np.trace(gram) / gram.shape[0]
        return gram + lam * np.eye(gram.shape[0])

    def _factor(self, gram: np.ndarray) -> tuple[np.ndarray, bool]:
        """Cholesky factor of the regularised normal equations ``ΦᵀΦ + λI``."""
        try:
            return linalg.cho_factor(self._ridge(gram), lower=True)
        except linalg.LinAlgError:
            raise ValidationError(
                f"the least-squares fit of the weights is singular (reg={self.reg!r}): "
                "the demonstrations' phases do not determine all bases; use reg > 0 or fewer bases"
            ) from None

    def _demo_weights(self, demos: Demonstrations, basis: GaussianBasis) -> tuple[np.ndarray, np.ndarray]:
        """Least-squares weights ``(N, D, K)`` of each demonstration and their residual sums of squares ``(N, D)``.

        The residuals come from the normal equations, ``‖y - Φw‖² = yᵀy - 2wᵀΦᵀy + wᵀΦᵀΦw``,
        so the data are read once; the rounding error of this form, about ``1e-16 yᵀy``, is far
        below the noise floor used in ``fit``.
        """
        n_dims, n_basis = demos.n_dims, basis.n_basis
        weights = np.empty((demos.n_demos, n_dims, n_basis))
        rss = np.empty((demos.n_demos, n_dims))
        if demos.stacked is not None:
            phi = basis(demos.phases[0])
            gram = phi.T @ phi
            factor = self._factor(gram)
            for start, stop in self._chunks(demos.stacked.shape):
                batch = demos.stacked[start:stop]
                rhs = (phi.T @ batch).transpose(0, 2, 1)  # (n, D, K), batched, no copy of the data
                solved = linalg.cho_solve(factor, rhs.reshape(-1, n_basis).T, check_finite=False).T.reshape(rhs.shape)
                weights[start:stop] = solved
                rss[start:stop] = self._rss(batch, rhs, solved, gram)
            return weights, rss
        for i, (y, z) in enumerate(zip(demos.trajectories, demos.phases)):
            phi = basis(z)
            gram = phi.T @ phi
            rhs = (phi.T @ y).T[None]
            weights[i] = linalg.cho_solve(self._factor(gram), rhs[0].T).T
            rss[i] = self._rss(y[None], rhs, weights[i][None], gram)
        return weights, rss

    @staticmethod
    def _rss(batch: np.ndarray, rhs: np.ndarray, weights: np.ndarray, gram: np.ndarray) -> np.ndarray:
        """Residual sum of squares ``(n, D)`` of ``batch`` ``(n, T, D)`` from its normal-equation terms."""
        fitted_sq = np.einsum("ndk,kl,ndl->nd", weights, gram, weights)
        cross = np.einsum("ndk,ndk->nd", weights, rhs)
        return np.maximum(np.einsum("ntd,ntd->nd", batch, batch) - 2.0 * cross + fitted_sq, 0.0)

    @staticmethod
    def _chunks(shape: tuple[int, ...]) -> Iterator[tuple[int, int]]:
        per_demo = int(np.prod(shape[1:]))
        step = max(1, _CHUNK_VALUES // max(per_demo, 1))
        for start in range(0, shape[0], step):
            yield start, min(shape[0], start + step)

    def _batches(self, demos: Demonstrations, basis: GaussianBasis) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Yield ``(phi, Y)``: a basis matrix and a ``(n, T, D)`` batch of demonstrations sharing it (chunked)."""
        if demos.stacked is not None:
            phi = basis(demos.phases[0])
            for start, stop in self._chunks(demos.stacked.shape):
                yield phi, demos.stacked[start:stop]
        else:
            for y, z in zip(demos.trajectories, demos.phases):
                yield basis(z), y[None]

    def fit(self, Y: Any, t: Any = None) -> "ProMP":
        """Learn the weight distribution from demonstrations.

        Parameters
        ----------
        Y : array-like of shape (N, T, D), list of (T_i, D) arrays, or one (T, D) / (T,) demonstration
            The demonstrations; demonstrations of different lengths are time-normalised to phase.
        t : array-like or list of array-like, optional
            Strictly increasing times of each demonstration (default: evenly spaced).

        Returns
        -------
        self
        """
        basis = self._make_basis()
        prior_strength, prior_scale = self._check_hyperparameters()
        demos = check_demonstrations(Y, t)
        n_demos, n_dims, n_basis = demos.n_demos, demos.n_dims, basis.n_basis
        _check_size(n_basis, n_dims, max(traj.shape[0] for traj in demos.trajectories))
        weights, rss = self._demo_weights(demos, basis)
        rss = rss.sum(axis=0)

        n_values = sum(traj.shape[0] for traj in demos.trajectories)
        if demos.stacked is not None:
            total = np.einsum("ntd->d", demos.stacked)
            total_sq = np.einsum("ntd,ntd->d", demos.stacked, demos.stacked)
        else:
            total = sum(traj.sum(axis=0) for traj in demos.trajectories)
            total_sq = sum(np.einsum("td,td->d", traj, traj) for traj in demos.trajectories)
        mean_sq = total_sq / n_values
        signal_var = np.maximum(mean_sq - (total / n_values) ** 2, 0.0)
        floor, prior = weight_prior(mean_sq, signal_var, n_basis, prior_scale)
        noise_var = np.maximum(rss / max(n_values - n_demos * n_basis, 1), floor)

        flat = weights.reshape(n_demos, n_dims * n_basis)
        weight_mean, weight_cov = shrinkage_distribution(flat, prior, prior_strength)

        self.basis_ = basis
        self.n_dims_ = n_dims
        self.n_demos_ = n_demos
        self.weights_ = flat
        self.weight_mean_ = weight_mean
        self.weight_cov_ = weight_cov
        self.noise_var_ = noise_var
        return self

    # ------------------------------------------------------------ construction
    def with_distribution(self, weight_mean: Any, weight_cov: Any) -> "ProMP":
        """A new ProMP with the same basis and noise and the weight distribution ``N(weight_mean, weight_cov)``."""
        check_fitted(self, "weight_mean_")
        size = self.weight_mean_.shape[0]
        mean = check_finite_array(weight_mean, "weight_mean", ndim=1)
        if mean.shape != (size,):
            raise ValidationError(f"weight_mean must have shape ({size},), got {mean.shape}")
        cov = check_finite_array(weight_cov, "weight_cov", ndim=2)
        if cov.shape != (size, size):
            raise ValidationError(f"weight_cov must have shape ({size}, {size}), got {cov.shape}")
        cov = check_variance(cov, 1, size, name="weight_cov")
        return self._derived(mean.copy(), cov)

    def _derived(self, weight_mean: np.ndarray, weight_cov: np.ndarray) -> "ProMP":
        new = clone(self)
        new.basis_ = self.basis_
        new.n_dims_ = self.n_dims_
        new.n_demos_ = self.n_demos_
        new.weight_mean_ = weight_mean
        new.weight_cov_ = 0.5 * (weight_cov + weight_cov.T)
        new.noise_var_ = self.noise_var_.copy()
        return new

    # ------------------------------------------------------------- prediction
    def _blocks(self) -> np.ndarray:
        """The weight covariance as ``(D, K, D, K)`` blocks."""
        k = self.basis_.n_basis
        return self.weight_cov_.reshape(self.n_dims_, k, self.n_dims_, k)

    def mean(self, z: Any = None) -> np.ndarray:
        """Mean trajectory ``Φ μ_w`` at phases ``z`` (default ``phase_grid(100)``); returns ``(T, D)``."""
        check_fitted(self, "weight_mean_")
        phi = self.basis_(phase_grid(100) if z is None else z)
        return phi @ self.weight_mean_.reshape(self.n_dims_, -1).T

    def var(self, z: Any = None, noise: bool = False) -> np.ndarray:
        """Marginal variance per step and dimension, ``diag(Φ Σ_dd Φᵀ)`` (+ ``σ²_d`` if ``noise``); ``(T, D)``.

        ``z`` as in :meth:`mean`.
        """
        check_fitted(self, "weight_mean_")
        phi = self.basis_(phase_grid(100) if z is None else z)
        diag_blocks = np.einsum("dkdl->dkl", self._blocks())  # (D, K, K)
        variance = np.einsum("dtl,tl->td", phi @ diag_blocks, phi)
        if noise:
            variance = variance + self.noise_var_
        return np.maximum(variance, 0.0)

    def cov(self, z: Any = None, noise: bool = False) -> np.ndarray:
        """Covariance between dimensions at each step, ``φ(z)ᵀ Σ_de φ(z)``; returns ``(T, D, D)``."""
        check_fitted(self, "weight_mean_")
        phi = self.basis_(phase_grid(100) if z is None else z)
        blocks = self._blocks()
        out = np.empty((phi.shape[0], self.n_dims_, self.n_dims_))
        for d in range(self.n_dims_):
            for e in range(d, self.n_dims_):
                out[:, d, e] = out[:, e, d] = np.einsum("tl,tl->t", phi @ blocks[d, :, e, :], phi)
        if noise:
            out[:, np.arange(self.n_dims_), np.arange(self.n_dims_)] += self.noise_var_
        return out

    def sample(self, n: int, z: Any = None, random_state: Any = None, noise: bool = False) -> np.ndarray:
        """Draw ``n`` trajectories ``Φ w`` with ``w ~ N(μ_w, Σ_w)`` (+ ``ε`` if ``noise``); ``(n, T, D)``."""
        check_fitted(self, "weight_mean_")
        n = check_int(n, "n", minimum=1)
        rng = check_random_state(random_state)
        phi = self.basis_(phase_grid(100) if z is None else z)
        draws = self.weight_mean_ + rng.standard_normal((n, self.weight_mean_.shape[0])) @ _psd_sqrt(self.weight_cov_).T
        samples = (draws.reshape(n, self.n_dims_, -1) @ phi.T).transpose(0, 2, 1)
        if noise:
            samples = samples + rng.standard_normal(samples.shape) * np.sqrt(self.noise_var_)
        return samples

    # ----------------------------------------------------------- conditioning
    def _observation(self, z: Any, dims: Any, derivative: int) -> tuple[np.ndarray, np.ndarray]:
        """Phases' basis rows ``(M, K)`` (or their derivative) and the observed dimensions."""
        derivative = check_int(derivative, "derivative", minimum=0, maximum=1)
        phases = check_phase(z)
        rows = self.basis_.derivative(phases) if derivative else self.basis_(phases)
        return rows, check_dims(dims, self.n_dims_)

    def condition(self, z: Any, y: Any, var: Any = 0.0, dims: Any = None, derivative: int = 0) -> "ProMP":
        """Condition on via-points; returns a new ProMP.

        Parameters
        ----------
        z : float or array-like of shape (M,)
            Phases of the via-points, in ``[0, 1]``.
        y : array-like of shape (d,), (M, d) or (M,) when d = 1
            Desired values of the observed dimensions at each via-point.
        var : float or array-like
            The via-points' own variance ``Σ*``: a scalar, one value per via-point ``(M,)``,
            per value ``(M, d)``, a ``(d, d)`` covariance shared by the via-points, ``(M, d, d)``,
            or a full ``(M·d, M·d)`` matrix. The model's observation noise is not added.
        dims : sequence of int, optional
            Dimensions the via-points constrain (default: all).
        derivative : {0, 1}
            0 conditions positions; 1 conditions velocities in phase units, ``dy/dz``.

        Returns
        -------
        ProMP
            The posterior ``μ⁺ = μ + L(y* - Ψμ)``, ``Σ⁺ = Σ - LΨΣ``, ``L = ΣΨᵀ(Σ* + ΨΣΨᵀ)⁺``.
            The pseudo-inverse makes an exact via-point that already holds (given twice, or
            again after an earlier conditioning) a no-op.

        Raises
        ------
        ValidationError
            If exact via-points contradict each other or an exact constraint already imposed.
        """
        check_fitted(self, "weight_mean_")
        rows, dims = self._observation(z, dims, derivative)
        n_points, n_obs_dims = rows.shape[0], dims.shape[0]
        target = check_finite_array(y, "y", ndim=(0, 1, 2))
        if target.size != n_points * n_obs_dims or (target.ndim == 2 and target.shape != (n_points, n_obs_dims)):
            raise ValidationError(
                f"y must hold {n_obs_dims} value(s) for each of the {n_points} via-point(s) "
                f"(shape ({n_points}, {n_obs_dims})), got shape {target.shape}"
            )
        target = target.reshape(n_points * n_obs_dims)
        obs_cov = check_variance(var, n_points, n_obs_dims, name="var")
        mean, cov = self._gaussian_update(self.weight_mean_, self.weight_cov_, rows, dims, target, obs_cov)
        return self._derived(mean, cov)

    def _gaussian_update(
        self,
        mean: np.ndarray,
        cov: np.ndarray,
        rows: np.ndarray,
        dims: np.ndarray,
        target: np.ndarray,
        obs_cov: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Gaussian conditioning of ``N(mean, cov)`` on ``Ψw = target`` with noise ``obs_cov``.

        ``Ψ`` is never formed: its row for (point m, dimension d) is ``rows[m]`` in weight block d.
        Observations are ordered point-major.
        """
        n_dims, n_basis = self.n_dims_, self.basis_.n_basis
        size = n_dims * n_basis
        # ΣΨᵀ: (D*K, M, d) -> (D*K, M*d)
        cross = np.einsum("adk,mk->amd", cov.reshape(size, n_dims, n_basis)[:, dims, :], rows).reshape(size, -1)
        # ΨΣΨᵀ: observation (m, j) reads block dims[j] of the cross terms
        innov = np.einsum("mk,jkc->mjc", rows, cross.reshape(n_dims, n_basis, -1)[dims]).reshape(cross.shape[1], -1)
        predicted = (rows @ mean.reshape(n_dims, n_basis)[dims].T).reshape(-1)
        gram = obs_cov + 0.5 * (innov + innov.T)
        # the prior predictive variance at the via-points sets the scale of "vanishing"
        scale = max(float(np.diag(obs_cov).max()), float(np.sum(rows**2, axis=1).max() * np.diag(cov).max()))
        magnitude = max(np.sqrt(scale), float(np.abs(target).max()), float(np.abs(predicted).max()))
        solved, innovation = _solve_innovation(gram, cross.T, target - predicted, scale, magnitude)
        new_mean = mean + cross @ innovation  # μ + L (y* - Ψμ), L = ΣΨᵀ (Σ* + ΨΣΨᵀ)⁺
        new_cov = cov - cross @ solved
        return new_mean, 0.5 * (new_cov + new_cov.T)

    # -------------------------------------------------- weights and likelihood
    def transform(self, Y: Any, t: Any = None) -> np.ndarray:
        """Least-squares weights of demonstrations with this model's basis; returns ``(N, D*K)``."""
        check_fitted(self, "weight_mean_")
        demos = check_demonstrations(Y, t, n_dims=self.n_dims_)
        return self._demo_weights(demos, self.basis_)[0].reshape(demos.n_demos, -1)

    def inverse_transform(self, W: Any, z: Any = None) -> np.ndarray:
        """Trajectories ``Φ w`` of weights ``W`` ``(N, D*K)`` at phases ``z``; ``(N, T, D)`` (``(T, D)`` for 1-D ``W``)."""
        check_fitted(self, "weight_mean_")
        weights = check_finite_array(W, "W", ndim=(1, 2))
        size = self.weight_mean_.shape[0]
        if weights.shape[-1] != size:
            raise ValidationError(f"W must have {size} weights per row (D*K = {self.n_dims_}*{self.basis_.n_basis}), got {weights.shape[-1]}")
        phi = self.basis_(phase_grid(100) if z is None else z)
        out = (np.atleast_2d(weights).reshape(-1, self.n_dims_, self.basis_.n_basis) @ phi.T).transpose(0, 2, 1)
        return out[0] if weights.ndim == 1 else out

    def reconstruct(self, Y: Any, t: Any = None) -> Any:
        """Each demonstration rebuilt from its own least-squares weights, in the shape it was given."""
        check_fitted(self, "weight_mean_")
        demos = check_demonstrations(Y, t, n_dims=self.n_dims_)
        weights, _ = self._demo_weights(demos, self.basis_)
        rebuilt = [self.basis_(z) @ w.T for w, z in zip(weights, demos.phases)]
        if demos.input_shape is None:
            return rebuilt
        return np.stack(rebuilt).reshape(demos.input_shape) if len(demos.input_shape) == 3 else rebuilt[0].reshape(demos.input_shape)

    def log_likelihood(self, Y: Any, t: Any = None) -> np.ndarray:
        """Log density of each demonstration under the model, ``N(Φμ_w, ΦΣ_wΦᵀ + σ²I)``; returns ``(N,)``.

        Uses the Woodbury identity and the matrix determinant lemma in weight space, with
        ``Σ_w = S Sᵀ``: the cost is ``O(T D K + (D K)³)`` per distinct basis matrix.
        """
        check_fitted(self, "weight_mean_")
        demos = check_demonstrations(Y, t, n_dims=self.n_dims_)
        n_dims, n_basis = self.n_dims_, self.basis_.n_basis
        root = _psd_sqrt(self.weight_cov_)
        mean = self.weight_mean_.reshape(n_dims, n_basis)
        precision = 1.0 / self.noise_var_
        result = np.empty(demos.n_demos)
        offset = 0
        for phi, batch in self._batches(demos, self.basis_):
            n, steps = batch.shape[0], batch.shape[1]
            gram = phi.T @ phi
            # Sᵀ AᵀΛ⁻¹A S with A = blockdiag(Φ), never formed
            scaled = root.reshape(n_dims, n_basis, -1)
            inner = np.einsum("dkc,kl,dle->ce", scaled * precision[:, None, None], gram, scaled)
            core = np.eye(inner.shape[0]) + 0.5 * (inner + inner.T)
            factor = linalg.cho_factor(core, lower=True)
            logdet = 2.0 * np.sum(np.log(np.diag(factor[0]))) + steps * np.sum(np.log(self.noise_var_))
            residual = batch - phi @ mean.T  # (n, T, D)
            quad = np.einsum("ntd,ntd,d->n", residual, residual, precision)
            projected = (phi.T @ residual) * precision  # (n, K, D): AᵀΛ⁻¹r
            u = projected.transpose(0, 2, 1).reshape(n, -1) @ root  # Sᵀ AᵀΛ⁻¹ r
            quad -= np.einsum("nc,nc->n", u, linalg.cho_solve(factor, u.T).T)
            result[offset : offset + n] = -0.5 * (quad + logdet + steps * n_dims * np.log(2.0 * np.pi))
            offset += n
        return result

    # ------------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        """Write the model to an ``.npz`` file (no pickle; JSON header with the format version)."""
        check_fitted(self, "weight_mean_")
        arrays = {
            "weight_mean": self.weight_mean_,
            "weight_cov": self.weight_cov_,
            "noise_var": self.noise_var_,
            "n_demos": np.array(self.n_demos_),
        }
        if hasattr(self, "weights_"):
            arrays["weights"] = self.weights_
        return io.save_model(path, "ProMP", self.get_params(), arrays)

    @classmethod
    def load(cls, path: str | Path) -> "ProMP":
        """Read a model written by :meth:`save`; the round trip is exact.

        The hyperparameters and arrays are checked as ``fit`` guarantees them (shapes, a
        symmetric positive semi-definite weight covariance, positive noise variances).
        """
        params, arrays = io.load_model(path, "ProMP")
        try:
            model = cls(**params)
            restore_fitted(model, arrays)
        except (TypeError, KeyError, ValueError) as exc:
            raise ModelFileError(f"{str(path)!r} is a corrupted ProMP file: {exc}") from exc
        return model


def restore_fitted(model: ProMP, arrays: dict[str, np.ndarray]) -> None:
    """Set a ProMP's fitted attributes from saved arrays, refusing what ``fit`` could not have produced.

    Raises ``ValueError`` (a :class:`~segpromp.ValidationError` or ``KeyError`` for a missing array)
    naming what is wrong; the loaders turn it into a :class:`~segpromp.ModelFileError`.
    """
    model._check_hyperparameters()
    basis = model._make_basis()
    mean = check_finite_array(arrays["weight_mean"], "weight_mean", ndim=1)
    noise = check_finite_array(arrays["noise_var"], "noise_var", ndim=1)
    if noise.size == 0 or np.any(noise <= 0.0):
        raise ValidationError("noise_var must hold one positive variance per dimension")
    size = noise.shape[0] * basis.n_basis
    if mean.shape != (size,):
        raise ValidationError(f"weight_mean must have {size} entries (D*K), got {mean.shape[0]}")
    cov = check_finite_array(arrays["weight_cov"], "weight_cov", ndim=2)
    if cov.shape != (size, size):
        raise ValidationError(f"weight_cov must have shape ({size}, {size}), got {cov.shape}")
    cov = check_variance(cov, 1, size, name="weight_cov")
    n_demos = check_finite_array(arrays["n_demos"], "n_demos", ndim=0)
    if n_demos < 1 or n_demos != np.round(n_demos):
        raise ValidationError(f"n_demos must be a positive integer, got {float(n_demos)}")
    if "weights" in arrays:
        weights = check_finite_array(arrays["weights"], "weights", ndim=2)
        if weights.shape != (int(n_demos), size):
            raise ValidationError(f"weights must have shape ({int(n_demos)}, {size}), got {weights.shape}")
        model.weights_ = weights
    model.basis_ = basis
    model.n_dims_ = noise.shape[0]
    model.n_demos_ = int(n_demos)
    model.weight_mean_ = mean
    model.weight_cov_ = cov
    model.noise_var_ = noise
