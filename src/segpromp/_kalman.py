"""The hot path of :class:`~segpromp.OnlineAdapter`: one Kalman update of a bank of filters.

A control loop calls the update once per observed step, so its cost is the adapter's
latency. Written as numpy calls on ``d x d`` matrices, most of it was call overhead; here
the small algebra is compiled with numba (on first use, then cached on disk) and the one
large product, the covariance downdate, is a single in-place BLAS call per member.

Every member of the bank keeps a weight mean ``μ`` and a matrix ``C``; its weight
covariance is ``Σ = C + a Σ_w`` (``a`` its accumulated drift, ``Σ_w`` the prior's, see
:class:`~segpromp.OnlineAdapter`). An observation ``y = Ψ w + v``, ``v ~ N(0, R)``, picks
``d`` of the ``D`` dimensions at one phase: ``Ψ`` is ``φᵀ`` on each picked block of ``K``
weights. With ``P = Σ Ψᵀ``, ``S = Ψ P + R`` and ``W = (S⁺)^(1/2)``, the update is::

    μ ← μ + P S⁺ (y − Ψ μ),    C ← C − G Gᵀ,  G = P W

``Σ − P S⁺ Pᵀ`` is Joseph's form ``(I − LΨ) Σ (I − LΨ)ᵀ + L R Lᵀ`` at the optimal gain
``L = P S⁺`` (its last two terms sum to ``L S Lᵀ``), written as one symmetric rank-``d``
product. Eigenvalues of ``S`` below ``1e-6 scale`` (``scale`` a bound on the prior
predictive variance: a standard deviation under 1e-3 of the prior's) are directions the
distribution already pins (``obs_var = 0`` observed twice); they carry no information
beyond round-off and are dropped from ``S⁺``, so repeated exact observations never divide
by them and the covariance stays positive semi-definite.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from scipy.linalg.blas import dgemm

__all__ = ["fold_bank"]

_compiled: Callable[..., Any] | None = None


def fold_bank(
    cov: np.ndarray,
    mean: np.ndarray,
    prior_cov: np.ndarray,
    drift: np.ndarray,
    phi: np.ndarray,
    y: np.ndarray,
    dims: np.ndarray,
    noise: np.ndarray,
    scale: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fold one observation into every member of the bank, in place.

    Parameters
    ----------
    cov : ndarray (M, D·K, D·K), C-ordered
        ``C`` of every member (updated in place).
    mean : ndarray (M, D·K)
        ``μ`` of every member (updated in place).
    prior_cov : ndarray (D·K, D·K)
        ``Σ_w``.
    drift : ndarray (M,)
        ``a`` of every member; members with ``a > 0`` must share one phase.
    phi : ndarray (M, K)
        The basis row of every member's phase.
    y : ndarray (d,)
        The observed values.
    dims : ndarray of int64 (d,)
        The observed dimensions.
    noise : ndarray (d,)
        Observation variances of the observed dimensions.
    scale : ndarray (M,)
        Per member, the bound on the prior predictive variance (see the module docstring).

    Returns
    -------
    loglik : ndarray (M,)
        Predictive log-likelihood ``log N(y; Ψμ, S)`` of every member (on the kept directions).
    nis : ndarray (M,)
        Normalised innovation squared ``νᵀ S⁺ ν``.
    rank : ndarray of int64 (M,)
        Rank of ``S`` (the directions kept).
    whitened : ndarray (M, d)
        ``W ν``.
    """
    global _compiled
    if _compiled is None:
        _compiled = _compile()
    loglik, nis, rank, whitened, factors = _compiled(cov, mean, prior_cov, drift, phi, y, dims, noise, scale)
    for member, factor in zip(cov, factors):
        # C -= G Gᵀ in place: the transpose of a C-ordered matrix is the Fortran-ordered array
        # BLAS updates without a copy, and it is C itself, which is symmetric; factor.T is G,
        # Fortran-ordered too
        dgemm(-1.0, factor.T, factor.T, beta=1.0, c=member.T, trans_b=1, overwrite_c=1)
    return loglik, nis, rank, whitened


def _compile() -> Callable[..., Any]:
    import numba

    @numba.njit(cache=True, nogil=True)
    def kernel(cov, mean, prior_cov, drift, phi, y, dims, noise, scale):  # type: ignore[no-untyped-def]
        n_members, n_weights = mean.shape
        n_basis = phi.shape[1]
        d = dims.size
        loglik = np.empty(n_members)
        nis = np.empty(n_members)
        rank = np.empty(n_members, dtype=np.int64)
        whitened = np.empty((n_members, d))
        factors = np.empty((n_members, d, n_weights))  # Gᵀ of every member
        drift_cross = np.zeros((d, n_weights))  # (Σ_w Ψᵀ)ᵀ, shared by the drifting members
        if np.any(drift > 0.0):
            for j in range(d):
                row0 = dims[j] * n_basis
                drift_cross[j] = phi[0] @ prior_cov[row0 : row0 + n_basis]
        cross = np.empty((d, n_weights))  # Pᵀ = Ψ Σ: rows of Σ (symmetric), contiguous
        S = np.empty((d, d))
        W = np.empty((d, d))
        innovation = np.empty(d)
        white = np.empty(d)
        for m in range(n_members):
            f = phi[m]
            c = cov[m]
            for j in range(d):
                row0 = dims[j] * n_basis
                out = cross[j]
                a = drift[m]
                for i in range(n_weights):
                    out[i] = a * drift_cross[j, i]
                predicted = 0.0
                for k in range(n_basis):
                    src = c[row0 + k]
                    for i in range(n_weights):
                        out[i] += f[k] * src[i]
                    predicted += f[k] * mean[m, row0 + k]
                innovation[j] = y[j] - predicted
            for j in range(d):
                row0 = dims[j] * n_basis
                for l in range(d):
                    total = 0.0
                    for k in range(n_basis):
                        total += f[k] * cross[l, row0 + k]
                    S[j, l] = total
                S[j, j] += noise[j]
            eigval, eigvec = np.linalg.eigh(S)
            W[:] = 0.0  # (S⁺)^(1/2) over the directions kept
            logdet = 0.0
            kept = 0
            for q in range(d):
                if eigval[q] > 1e-6 * scale[m]:
                    r = 1.0 / np.sqrt(eigval[q])
                    logdet += np.log(eigval[q])
                    kept += 1
                    for j in range(d):
                        for l in range(d):
                            W[j, l] += r * eigvec[j, q] * eigvec[l, q]
            value = 0.0
            for j in range(d):
                total = 0.0
                for l in range(d):
                    total += W[j, l] * innovation[l]
                white[j] = total
                whitened[m, j] = total
                value += total * total
            nis[m] = value
            rank[m] = kept
            loglik[m] = -0.5 * (value + logdet + kept * np.log(2.0 * np.pi))
            mu = mean[m]
            for j in range(d):
                weighted = 0.0  # (S⁺ ν)_j = (W W ν)_j
                g = factors[m, j]
                g[:] = 0.0
                for l in range(d):
                    weighted += W[j, l] * white[l]
                    w = W[j, l]
                    src = cross[l]
                    for i in range(n_weights):
                        g[i] += w * src[i]  # Gᵀ = W Pᵀ
                src = cross[j]
                for i in range(n_weights):
                    mu[i] += weighted * src[i]  # μ += P S⁺ ν
        return loglik, nis, rank, whitened, factors

    return kernel
