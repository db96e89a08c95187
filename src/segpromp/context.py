"""Contextual ProMPs: the weights depend on task parameters, ``w ~ GP(m(c), K(c, c'; θ))`` (paper eq. 3).

A :class:`ContextualProMP` learns, from demonstrations ``Y`` and their contexts ``c``
(a goal position, an amplitude, an obstacle location, ...), how the ProMP weight
distribution changes with the context, and :meth:`~segpromp.ContextualProMP.predict` returns an
ordinary :class:`~segpromp.promp.ProMP` for a new context. Every prediction therefore
carries its full distribution over trajectories, ``τ = Φw + ε`` (paper eq. 4): mean,
variance, covariance and samples, with or without the observation noise ``ε``.
"""

from __future__ import annotations

import warnings
from numbers import Integral, Real
from pathlib import Path
from typing import Any

import numpy as np
from scipy import linalg
from sklearn.base import BaseEstimator

from . import io
from ._validation import check_finite_array, check_fitted, check_int, check_random_state, check_real
from .exceptions import ModelFileError, ValidationError
from .promp import ProMP, restore_fitted

__all__ = ["ContextualProMP"]

_METHODS = ("gp", "linear")


class ContextualProMP(BaseEstimator):
    """A ProMP whose weight distribution is a function of a context vector.

    Two models of ``p(w | c)`` are available:

    ``method="gp"`` (paper eq. 3, ``w ~ GP(m(c), K(c, c'; θ))``)
        The demonstration weights ``W`` (``N x D·K``, from :meth:`ProMP.fit`) are centred and
        projected on their principal components; the ``r`` leading components (enough to
        explain the fraction ``n_components`` of the variance) are whitened to unit variance.
        PCA decorrelates the ``D·K`` outputs, so each whitened component ``j`` gets its own
        scikit-learn :class:`~sklearn.gaussian_process.GaussianProcessRegressor` with its own
        hyperparameters θ_j; all components share the kernel *family*. The default kernel,
        on contexts standardised to zero mean and unit variance, is
        ``ConstantKernel(1) * RBF(length_scale=ones(C)) + WhiteKernel(0.1)``: an anisotropic
        (ARD) squared exponential for the context dependence plus white noise for the
        variability of the demonstrations that the context does not explain. θ_j (amplitude,
        length scales, noise) maximises component ``j``'s log marginal likelihood (L-BFGS-B,
        ``n_restarts_optimizer`` extra random starts). One kernel shared by all components
        was tried and rejected: whitening gives the noise-dominated components the same weight
        as the informative ones, and the shared noise level then swamps the mean.

        For a context ``c`` the GP's predictive variance of component ``j`` is
        ``v_j(c) = k_j(c, c) + σ_j² - k_j(c, C)(K_j + σ_j² I)⁻¹ k_j(C, c)``: the residual
        variability of the demonstrations ``σ_j²`` plus the GP's own uncertainty, which grows
        far from the training contexts. The predicted ProMP has weight mean
        ``μ(c) = w̄ + V_r S m(c)`` and covariance ``Σ(c) = V_r S diag(v(c)) S V_rᵀ + P⊥ Σ_w P⊥``,
        where ``V_r`` holds the components, ``S`` their standard deviations, ``Σ_w`` is the
        (regularised) weight covariance of the underlying ProMP and ``P⊥ = I - V_r V_rᵀ`` the
        projector on the discarded, context-independent directions. The covariance is
        positive definite.

    ``method="linear"`` (the classic contextual ProMP)
        A joint Gaussian over ``[w; c]`` with mean ``(w̄, c̄)`` and covariance
        ``(scatter([W, c]) + κ diag(Σ₀, ψ var(c))) / (N + κ)``: the scatter shrunk towards a
        diagonal prior of strength ``κ = prior_strength`` (the weight block is exactly the
        ProMP's own estimate, with its prior ``Σ₀``; ``ψ = prior_scale``), conditioned on ``c`` by the Schur complement:
        ``μ(c) = w̄ + Σ_wc Σ_cc⁻¹ (c - c̄)``, ``Σ(c) = Σ_ww - Σ_wc Σ_cc⁻¹ Σ_cw``.

    Parameters
    ----------
    n_basis : int
        Basis functions per dimension, ``K``.
    method : {"gp", "linear"}
        Model of the context dependence (see above).
    kernel : sklearn kernel, optional
        Kernel for ``method="gp"`` on standardised contexts; default as above. Include a
        ``WhiteKernel`` so that the residual variability of the demonstrations is learned.
    n_components : int or float
        Principal components of the weights modelled by the GP: an int (at most the rank of
        the centred weights) or a fraction of the variance in ``(0, 1]`` to explain.
    width, normalized, reg, prior_strength, prior_scale
        Passed to the underlying :class:`~segpromp.promp.ProMP`; ``prior_strength`` and
        ``prior_scale`` also shrink the joint covariance of ``method="linear"``.
    n_restarts_optimizer : int
        Extra random restarts of the marginal-likelihood optimiser (``method="gp"``), at most 100.
        Optimiser warnings that a hyperparameter sits at a bound (typically the noise level
        of a noise-free component) are silenced.
    random_state : None, int or RandomState
        Seed of those restarts.

    Attributes
    ----------
    promp_ : ProMP
        The ProMP fitted to all demonstrations, ignoring the context.
    n_dims_, n_contexts_ : int
        Trajectory dimensions ``D`` and context dimensions ``C``.
    context_mean_, context_scale_ : ndarray of shape (C,)
        Standardisation of the contexts.
    gps_ : list of GaussianProcessRegressor
        ``method="gp"``: one fitted GP per component (``gps_[j].kernel_`` holds θ_j).
    components_ : ndarray of shape (r, D*K)
        ``method="gp"``: principal directions of the weights modelled by the GP.
    component_scale_ : ndarray of shape (r,)
        ``method="gp"``: their standard deviations (the whitening).
    weight_center_ : ndarray of shape (D*K,)
        Mean of the demonstration weights.
    contexts_ : ndarray of shape (N, C)
        The training contexts.
    residual_cov_ : ndarray of shape (D*K, D*K)
        ``method="gp"``: ``P⊥ Σ_w P⊥``, the covariance of the discarded directions.
    joint_mean_, joint_cov_ : ndarray
        ``method="linear"``: the joint Gaussian over ``[w; c]``.
    """

    def __init__(
        self,
        n_basis: int = 20,
        method: str = "gp",
        kernel: Any = None,
        n_components: float = 0.99,
        width: float | None = None,
        normalized: bool = True,
        reg: float = 1e-6,
        prior_strength: float = 1.0,
        prior_scale: float = 0.01,
        n_restarts_optimizer: int = 0,
        random_state: Any = None,
    ) -> None:
        self.n_basis = n_basis
        self.method = method
        self.kernel = kernel
        self.n_components = n_components
        self.width = width
        self.normalized = normalized
        self.reg = reg
        self.prior_strength = prior_strength
        self.prior_scale = prior_scale
        self.n_restarts_optimizer = n_restarts_optimizer
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def _promp_estimator(self) -> ProMP:
        """An unfitted ProMP with this model's basis and prior settings."""
        return ProMP(
            n_basis=self.n_basis,
            width=self.width,
            normalized=self.normalized,
            reg=self.reg,
            prior_strength=self.prior_strength,
            prior_scale=self.prior_scale,
        )

    def fit(self, Y: Any, contexts: Any, t: Any = None) -> ContextualProMP:
        """Learn the weight distribution as a function of the context.

        Parameters
        ----------
        Y : array-like
            Demonstrations as for :meth:`ProMP.fit`: ``(N, T, D)``, a list of ``(T_i, D)``.
        contexts : array-like of shape (N, C) or (N,)
            The context of each demonstration.
        t : array-like, optional
            Times of the demonstrations, as for :meth:`ProMP.fit`.

        Returns
        -------
        self
        """
        if self.method not in _METHODS:
            raise ValidationError(f"method must be one of {_METHODS}, got {self.method!r}")
        n_restarts = check_int(self.n_restarts_optimizer, "n_restarts_optimizer", minimum=0, maximum=100)
        rng = check_random_state(self.random_state)
        promp = self._promp_estimator().fit(Y, t)
        weights = promp.weights_
        n_demos = weights.shape[0]
        ctx = check_finite_array(contexts, "contexts", ndim=(1, 2))
        if ctx.ndim == 1:
            ctx = ctx[:, None]
        if ctx.shape[0] != n_demos:
            raise ValidationError(
                f"contexts must have one row per demonstration ({n_demos}), got shape {ctx.shape}"
            )
        if ctx.shape[1] < 1:
            raise ValidationError(f"contexts must have at least one column, got shape {ctx.shape}")
        if n_demos < 2:
            raise ValidationError(f"Y must hold at least 2 demonstrations to learn a context dependence, got {n_demos}")

        return self._fit_from(promp, ctx, n_restarts, rng)

    def _fit_from(
        self,
        promp: ProMP,
        ctx: np.ndarray,
        n_restarts: int,
        rng: np.random.RandomState | None,
        stored: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> ContextualProMP:
        weights = promp.weights_
        self.promp_ = promp
        self.contexts_ = ctx
        self.n_dims_ = promp.n_dims_
        self.n_contexts_ = ctx.shape[1]
        self.context_mean_ = ctx.mean(axis=0)
        scale = ctx.std(axis=0)
        self.context_scale_ = np.where(scale > 0, scale, 1.0)
        self.weight_center_ = weights.mean(axis=0)
        if self.method == "gp":
            self._fit_gp(weights - self.weight_center_, self._standardize(ctx), n_restarts, rng, stored)
        else:
            self._fit_linear(weights, ctx)
        return self

    def _standardize(self, ctx: np.ndarray) -> np.ndarray:
        return (ctx - self.context_mean_) / self.context_scale_

    def _n_kept(self, singular: np.ndarray) -> int:
        rank = int(np.count_nonzero(singular > singular[0] * 1e-10)) if singular.size and singular[0] > 0 else 0
        value = self.n_components
        if isinstance(value, Integral) and not isinstance(value, (bool, np.bool_)):
            return min(check_int(value, "n_components", minimum=1), rank)
        if isinstance(value, Real) and not isinstance(value, (bool, np.bool_)):
            fraction = check_real(value, "n_components", minimum=0.0, maximum=1.0, strict=True)
            ratio = np.cumsum(singular[:rank] ** 2) / max(np.sum(singular[:rank] ** 2), np.finfo(float).tiny)
            return min(int(np.searchsorted(ratio, fraction * (1.0 - 1e-12))) + 1, rank)
        raise ValidationError(f"n_components must be an int >= 1 or a float in (0, 1], got {value!r}")

    def _default_kernel(self, n_contexts: int) -> Any:
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        return ConstantKernel(1.0, (1e-3, 1e3)) * RBF(
            length_scale=np.ones(n_contexts), length_scale_bounds=(1e-2, 1e3)
        ) + WhiteKernel(0.1, (1e-6, 1e1))

    def _fit_gp(
        self,
        centred: np.ndarray,
        ctx: np.ndarray,
        n_restarts: int,
        rng: np.random.RandomState | None,
        stored: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    ) -> None:
        """Fit one GP per whitened component; ``stored`` = (components, scales, θ per component) skips the search."""
        from sklearn.base import clone
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.gaussian_process import GaussianProcessRegressor

        kernel = self._default_kernel(ctx.shape[1]) if self.kernel is None else self.kernel
        if stored is None:
            _, singular, vt = np.linalg.svd(centred, full_matrices=False)
            n_kept = self._n_kept(singular)
            if n_kept == 0:
                raise ValidationError("Y must hold demonstrations that differ from each other; all weights are identical")
            self.components_ = vt[:n_kept]
            self.component_scale_ = singular[:n_kept] / np.sqrt(centred.shape[0])
            kernels, optimizer = [clone(kernel) for _ in range(n_kept)], "fmin_l_bfgs_b"
        else:
            self.components_, self.component_scale_, thetas = stored
            kernels, optimizer = [kernel.clone_with_theta(theta) for theta in thetas], None
        scores = centred @ self.components_.T / self.component_scale_  # whitened, unit variance
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.gps_ = [
                GaussianProcessRegressor(
                    kernel=k, optimizer=optimizer, normalize_y=False, n_restarts_optimizer=n_restarts, random_state=rng
                ).fit(ctx, scores[:, j])
                for j, k in enumerate(kernels)
            ]
        projector = np.eye(centred.shape[1]) - self.components_.T @ self.components_
        residual = projector @ self.promp_.weight_cov_ @ projector
        self.residual_cov_ = 0.5 * (residual + residual.T)

    def _fit_linear(self, weights: np.ndarray, ctx: np.ndarray) -> None:
        strength = float(self.prior_strength)  # validated by ProMP.fit
        n_demos, n_weights = weights.shape
        joint = np.hstack([weights, ctx])
        self.joint_mean_ = joint.mean(axis=0)
        centred = joint - self.joint_mean_
        cov = centred.T @ centred
        cov[n_weights:, n_weights:] += strength * float(self.prior_scale) * np.diag(self.context_scale_**2)
        cov /= n_demos + strength
        # The weight block is the ProMP's own shrinkage estimate, (scatter + ν₀ Σ₀) / (N + ν₀).
        cov[:n_weights, :n_weights] = self.promp_.weight_cov_
        self.joint_cov_ = 0.5 * (cov + cov.T)
        s_wc = self.joint_cov_[:n_weights, n_weights:]
        try:
            factor = linalg.cho_factor(self.joint_cov_[n_weights:, n_weights:])
        except linalg.LinAlgError as exc:
            raise ValidationError(
                "contexts must not be collinear for method='linear' (their covariance is singular); "
                "use prior_strength > 0"
            ) from exc
        self._gain = linalg.cho_solve(factor, s_wc.T).T  # Σ_wc Σ_cc⁻¹, (D*K, C)
        cond = self.joint_cov_[:n_weights, :n_weights] - self._gain @ s_wc.T  # Schur complement
        self._cond_cov = 0.5 * (cond + cond.T)

    # --------------------------------------------------------------- prediction
    def _check_fitted(self) -> None:
        check_fitted(self, "promp_")

    def _check_context(self, context: Any) -> np.ndarray:
        c = check_finite_array(context, "context", ndim=(0, 1, 2)).reshape(-1)
        if c.size != self.n_contexts_ or np.ndim(context) == 2 and np.shape(context)[0] != 1:
            raise ValidationError(
                f"context must have {self.n_contexts_} value(s) (the width of the training contexts), "
                f"got shape {np.shape(context)}"
            )
        return c

    def predict_distribution(self, context: Any) -> tuple[np.ndarray, np.ndarray]:
        """The weight mean ``(D*K,)`` and covariance ``(D*K, D*K)`` for one context."""
        self._check_fitted()
        c = self._check_context(context)
        if self.method == "linear":
            mean = self.joint_mean_[: self._gain.shape[0]] + self._gain @ (c - self.joint_mean_[self._gain.shape[0] :])
            return mean, self._cond_cov.copy()
        query = self._standardize(c)[None, :]
        predictions = [gp.predict(query, return_std=True) for gp in self.gps_]
        score_mean = np.array([float(m[0]) for m, _ in predictions])
        variance = np.array([float(s[0]) ** 2 for _, s in predictions])  # v_j(c), per component
        scaled = self.components_.T * self.component_scale_  # V_r S
        mean = self.weight_center_ + scaled @ score_mean
        cov = (scaled * variance) @ scaled.T + self.residual_cov_
        return mean, 0.5 * (cov + cov.T)

    def predict(self, context: Any) -> ProMP:
        """The ProMP for one context.

        Parameters
        ----------
        context : array-like of shape (C,)
            A scalar is accepted when ``C = 1``.

        Returns
        -------
        ProMP
            Same basis and observation noise as ``promp_``, with the weight distribution
            ``p(w | c)``; its ``mean``, ``var``, ``cov`` and ``sample`` (with ``noise=True`` for
            eq. 4's ``ε``) describe the predicted trajectories.
        """
        mean, cov = self.predict_distribution(context)
        return self.promp_.with_distribution(mean, cov)

    # ------------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        """Write the model to an ``.npz`` model file (no pickle; JSON header with the format version).

        The file holds the demonstration weights and contexts, the ProMP's distribution and,
        for ``method="gp"``, the components and each GP's hyperparameters θ_j, so that
        :meth:`load` rebuilds the same predictions without optimising again. Only the default
        kernel can be stored (a custom kernel object cannot be written without pickle).
        """
        self._check_fitted()
        if self.kernel is not None:
            raise ValidationError(
                "kernel must be None (the default kernel) to save a ContextualProMP; "
                f"a custom kernel cannot be stored without pickle, got {self.kernel!r}"
            )
        params = {name: value for name, value in self.get_params().items() if name != "kernel"}
        seed = params["random_state"]
        params["random_state"] = int(seed) if isinstance(seed, Integral) and not isinstance(seed, bool) else None
        promp = self.promp_
        arrays = {
            "weights": promp.weights_,
            "contexts": self.contexts_,
            "weight_mean": promp.weight_mean_,
            "weight_cov": promp.weight_cov_,
            "noise_var": promp.noise_var_,
            "n_demos": np.array(promp.n_demos_),
        }
        if self.method == "gp":
            arrays["components"] = self.components_
            arrays["component_scale"] = self.component_scale_
            arrays["thetas"] = np.array([gp.kernel_.theta for gp in self.gps_])
        return io.save_model(path, "ContextualProMP", params, arrays)

    @classmethod
    def load(cls, path: str | Path) -> ContextualProMP:
        """Read a model written by :meth:`save`; predictions are those of the saved model."""
        params, arrays = io.load_model(path, "ContextualProMP")
        try:
            if "kernel" in params:
                raise ValueError("a saved model has the default kernel, so its params name none")
            model = cls(**params)
            if model.method not in _METHODS:
                raise ValueError(f"unknown method {model.method!r}")
            promp = model._promp_estimator()
            if "weights" not in arrays:
                raise KeyError("weights")
            restore_fitted(promp, arrays)
            ctx = check_finite_array(arrays["contexts"], "contexts", ndim=2)
            if ctx.shape[0] != promp.n_demos_:
                raise ValueError(f"contexts must have one row per demonstration ({promp.n_demos_}), got {ctx.shape[0]}")
            stored = None
            if model.method == "gp":
                stored = (
                    check_finite_array(arrays["components"], "components", ndim=2),
                    check_finite_array(arrays["component_scale"], "component_scale", ndim=1),
                    check_finite_array(arrays["thetas"], "thetas", ndim=2),
                )
                n_theta = model._default_kernel(ctx.shape[1]).n_dims
                n_kept = stored[0].shape[0]
                expected = ((n_kept, promp.weights_.shape[1]), (n_kept,), (n_kept, n_theta))
                if n_kept == 0 or tuple(a.shape for a in stored) != expected or np.any(stored[1] <= 0):
                    raise ValueError(
                        f"the GP arrays (components, component_scale, thetas) must have shapes {expected} "
                        f"and positive scales, got {tuple(a.shape for a in stored)}"
                    )
            return model._fit_from(promp, ctx, 0, None, stored)
        except (TypeError, KeyError, ValueError) as exc:
            raise ModelFileError(f"{str(path)!r} is a corrupted ContextualProMP file: {exc}") from exc
