"""Real-time adaptation of a ProMP: streaming observations, phase estimation, obstacle avoidance.

:class:`OnlineAdapter` folds observed steps of an ongoing movement into the weight
distribution one at a time (a recursive Bayesian update in Kalman form, no refit) and
predicts the rest of the movement; it can also estimate how fast the movement runs.
:func:`avoid_obstacles` moves the mean of a ProMP out of spherical obstacles with the
smallest Mahalanobis change of its weights.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validation import check_dims, check_fitted, check_finite_array, check_int, check_phase, check_real
from .exceptions import InfeasibleError, ValidationError
from .promp import ProMP

__all__ = ["OnlineAdapter", "avoid_obstacles"]


def _check_fitted_promp(promp: Any, name: str = "promp") -> None:
    if not isinstance(promp, ProMP):
        raise ValidationError(f"{name} must be a fitted ProMP, got {type(promp).__name__}")
    check_fitted(promp, "weight_mean_")


class OnlineAdapter:
    """Recursive Bayesian adaptation of a ProMP to the observed steps of an ongoing movement.

    Each :meth:`update` conditions the weight distribution ``N(μ, Σ)`` on one observed step
    ``y = Ψ w + v``, ``v ~ N(0, R)``, where ``Ψ`` picks the observed dimensions of ``Φ(z)``
    (paper eq. 4). In Kalman form, with ``P = Σ Ψᵀ`` and ``S = Ψ P + R``::

        μ ← μ + P S⁻¹ (y - Ψ μ),    Σ ← Σ - P S⁻¹ Pᵀ

    a rank-``d`` update (``d`` observed dimensions) costing ``O((D·K)² d)``, with no refit.
    After ``k`` updates the distribution equals one batch :meth:`ProMP.condition` on the
    same ``k`` points with variance ``obs_var``. The ProMP given is never modified.

    **Phase estimation** (``phase_estimation=True``). When the movement runs faster or
    slower than the demonstrations, :meth:`update` takes the *time* since the start of the
    movement instead of a phase. The phase is modelled as ``z = min(α t / duration, 1)``
    with an unknown constant speed ``α`` from the grid ``speeds``, and the speed is inferred
    by Bayesian model selection, as intprim's phase estimation infers the phase velocity
    from the observations: one Kalman filter per candidate speed (batched over the grid)
    folds each observation in at that speed's phase and accumulates its predictive
    log-likelihood ``log N(y; Ψμ, S)``; these sum to the exact marginal likelihood
    ``log p(y_1..k | α)``. ``speed_`` is the most likely speed (uniform prior over the grid),
    and :attr:`promp`, :meth:`mean` and :meth:`var` describe that speed's posterior. An
    update then costs ``len(speeds)`` plain updates.

    Parameters
    ----------
    promp : ProMP
        A fitted ProMP (the prior).
    obs_var : float or array-like of shape (D,), optional
        Variance ``R`` of an observation, per dimension. Default: ``promp.noise_var_``.
    phase_estimation : bool
        If True, :meth:`update` takes times and estimates the speed (see above).
    duration : float
        Duration of the movement at speed 1, in the units of the times given.
    speeds : array-like, optional
        Candidate speeds ``α`` (positive). Default ``geomspace(0.5, 2, 31)``.

    Attributes
    ----------
    prior : ProMP
        The ProMP given (never modified).
    n_updates_ : int
        Observations folded in since the last :meth:`reset`.
    speed_ : float
        Current speed estimate (1.0 without phase estimation).
    """

    def __init__(
        self,
        promp: ProMP,
        obs_var: Any = None,
        phase_estimation: bool = False,
        duration: float = 1.0,
        speeds: Any = None,
    ) -> None:
        self.prior = promp
        self.obs_var = obs_var
        self.phase_estimation = phase_estimation
        self.duration = duration
        self.speeds = speeds
        self.reset()

    def reset(self) -> OnlineAdapter:
        """Forget every observation: the distribution returns to the prior's."""
        promp = self.prior
        _check_fitted_promp(promp)
        n_dims, n_basis = promp.n_dims_, promp.n_basis
        self._D, self._K = n_dims, n_basis
        if self.obs_var is None:
            noise = np.array(promp.noise_var_, dtype=np.float64)
        else:
            noise = check_finite_array(self.obs_var, "obs_var", ndim=(0, 1))
            noise = np.broadcast_to(noise, (n_dims,)).copy() if noise.ndim == 0 or noise.shape == (n_dims,) else None
            if noise is None:
                raise ValidationError(
                    f"obs_var must be a scalar or have {n_dims} entries, got shape {np.shape(self.obs_var)}"
                )
            if np.any(noise < 0):
                raise ValidationError(f"obs_var must be non-negative, got a minimum of {noise.min()!r}")
        self._R = noise
        self._mean = np.array(promp.weight_mean_, dtype=np.float64, order="C")
        self._cov = np.array(promp.weight_cov_, dtype=np.float64, order="C")
        self._cov_rows = self._cov.reshape(n_dims * n_basis * n_dims, n_basis)  # a view, for Σ Ψᵀ
        basis = promp.basis_
        self._centers = np.asarray(basis.centers, dtype=np.float64)
        self._inv_width = 1.0 / float(basis.width)
        self._normalized = bool(basis.normalized)
        self._posterior: ProMP | None = None
        self.n_updates_ = 0
        self.speed_ = 1.0
        if self.phase_estimation:
            self._duration = check_real(self.duration, "duration", minimum=0.0, strict=True)
            grid = np.geomspace(0.5, 2.0, 31) if self.speeds is None else check_finite_array(self.speeds, "speeds", ndim=1)
            if grid.size == 0 or np.any(grid <= 0):
                raise ValidationError(f"speeds must be a non-empty list of positive speeds, got {self.speeds!r}")
            self._speeds = grid
            self._loglik = np.zeros(grid.size)
            self._bank_mean = np.repeat(self._mean[None], grid.size, axis=0)
            self._bank_cov = np.repeat(self._cov[None], grid.size, axis=0)
            self._select(int(np.argmin(np.abs(np.log(grid)))))
        return self

    # ------------------------------------------------------------------ hot path
    def _basis_row(self, z: float) -> np.ndarray:
        u = (z - self._centers) * self._inv_width
        row = -0.5 * u * u
        if self._normalized:
            row -= row.max()
            np.exp(row, out=row)
            row /= row.sum()
            return row
        return np.exp(row, out=row)

    def _fold(self, z: float, y: np.ndarray, sel: np.ndarray | None) -> None:
        phi = self._basis_row(z)
        gain_in = (self._cov_rows @ phi).reshape(-1, self._D)  # P = Σ Ψᵀ for every dimension, (D·K, D)
        mean2 = self._mean.reshape(self._D, self._K)
        if sel is None:
            cross = gain_in
            innovation = y - mean2 @ phi
            noise = self._R
        else:
            cross = gain_in[:, sel]
            innovation = y - mean2[sel] @ phi
            noise = self._R[sel]
        d = cross.shape[1]
        blocks = cross.reshape(self._D, self._K, d)
        S = phi @ blocks if sel is None else phi @ blocks[sel]  # Ψ Σ Ψᵀ, (d, d)
        S.flat[:: d + 1] += noise
        rhs = np.empty((d, cross.shape[0] + 1))
        rhs[:, :-1] = cross.T
        rhs[:, -1] = innovation
        solved = np.linalg.solve(S, rhs)  # S⁻¹ [Pᵀ | y - Ψμ]
        self._mean += cross @ solved[:, -1]
        self._cov -= cross @ solved[:, :-1]
        self.n_updates_ += 1
        self._posterior = None

    def update(self, z: Any, y: Any, dims: Any = None) -> OnlineAdapter:
        """Fold one observed step into the weight distribution.

        Parameters
        ----------
        z : float
            Phase of the observation in ``[0, 1]``; with ``phase_estimation`` the time since
            the start of the movement (``>= 0``).
        y : array-like of shape (D,) or (len(dims),)
            The observed values.
        dims : sequence of int, optional
            The observed dimensions (default: all).

        Returns
        -------
        self
        """
        z = check_real(z, "z")
        y = check_finite_array(y, "y", ndim=(0, 1)).reshape(-1)
        sel = None if dims is None else check_dims(dims, self._D)
        width = self._D if sel is None else sel.size
        if y.size != width:
            raise ValidationError(f"y must have {width} value(s) (the observed dimensions), got {y.size}")
        if self.phase_estimation:
            if z < 0.0:
                raise ValidationError(f"z (a time, with phase_estimation) must be >= 0, got {z!r}")
            self._update_timed(z, y, sel)
            return self
        if not 0.0 <= z <= 1.0:
            raise ValidationError(f"z must be a phase in [0, 1], got {z!r}")
        self._fold(z, y, sel)
        return self

    def _select(self, best: int) -> None:
        self.speed_ = float(self._speeds[best])
        self._mean = self._bank_mean[best]
        self._cov = self._bank_cov[best]
        self._posterior = None

    def _update_timed(self, t: float, y: np.ndarray, sel: np.ndarray | None) -> None:
        """One Kalman update per candidate speed (batched), scoring each by its predictive likelihood."""
        n_dims, n_basis = self._D, self._K
        n_speeds, n_weights = self._bank_mean.shape
        phases = np.minimum(self._speeds * (t / self._duration), 1.0)
        u = (phases[:, None] - self._centers[None]) * self._inv_width
        exponent = -0.5 * u * u
        if self._normalized:
            exponent -= exponent.max(axis=1, keepdims=True)
        phi = np.exp(exponent)
        if self._normalized:
            phi /= phi.sum(axis=1, keepdims=True)
        cross = np.matmul(self._bank_cov.reshape(n_speeds, n_weights * n_dims, n_basis), phi[:, :, None])
        cross = cross.reshape(n_speeds, n_weights, n_dims)
        dims = slice(None) if sel is None else sel
        cross = cross[:, :, dims]
        d = cross.shape[2]
        blocks = cross.reshape(n_speeds, n_dims, n_basis, d)[:, dims]
        S = np.einsum("ak,ajkl->ajl", phi, blocks)
        S[:, np.arange(d), np.arange(d)] += self._R[dims]
        predicted = np.einsum("ajk,ak->aj", self._bank_mean.reshape(n_speeds, n_dims, n_basis)[:, dims], phi)
        rhs = np.concatenate([np.swapaxes(cross, 1, 2), (y - predicted)[:, :, None]], axis=2)
        solved = np.linalg.solve(S, rhs)  # S⁻¹ [Pᵀ | y - Ψμ] per speed
        _, logdet = np.linalg.slogdet(S)
        innovation = y - predicted
        # log N(y; Ψμ, S): the sequential predictive likelihoods multiply to p(y_1..k | α)
        self._loglik -= 0.5 * (np.einsum("aj,aj->a", innovation, solved[:, :, -1]) + logdet)
        self._bank_mean += np.einsum("aij,aj->ai", cross, solved[:, :, -1])
        self._bank_cov -= np.matmul(cross, solved[:, :, :-1])
        self.n_updates_ += 1
        self._select(int(np.argmax(self._loglik)))

    # --------------------------------------------------------------- prediction
    def phase_at(self, t: float) -> float:
        """Phase of time ``t`` at the current speed estimate, ``min(speed_ t / duration, 1)``."""
        if not self.phase_estimation:
            raise ValidationError("phase_at needs phase_estimation=True; without it update() takes phases")
        return min(self.speed_ * float(t) / self._duration, 1.0)

    @property
    def promp(self) -> ProMP:
        """The current posterior as a new ProMP (same basis and noise as the prior)."""
        if self._posterior is None:
            cov = 0.5 * (self._cov + self._cov.T)
            self._posterior = self.prior.with_distribution(self._mean.copy(), cov)
        return self._posterior

    def mean(self, z: Any) -> np.ndarray:
        """Posterior mean trajectory at phases ``z``, ``(T, D)``."""
        return self.promp.mean(z)

    def var(self, z: Any, noise: bool = False) -> np.ndarray:
        """Posterior per-step variance at phases ``z``, ``(T, D)`` (``noise=True`` adds ``noise_var_``)."""
        return self.promp.var(z, noise=noise)


# ---------------------------------------------------------------- obstacle avoidance
def _nnls(A: np.ndarray, b: np.ndarray, max_iter: int) -> np.ndarray:
    """Non-negative least squares ``min ‖Ax - b‖, x ≥ 0`` by Lawson & Hanson's active-set method.

    Written out here because SciPy's ``nnls`` (reimplemented in 1.12 and again in 1.15) has
    returned wrong solutions and aborted the interpreter on some inputs.
    """
    n = A.shape[1]
    x = np.zeros(n)
    if n == 0:
        return x
    passive = np.zeros(n, dtype=bool)
    tol = 10.0 * np.finfo(float).eps * max(A.shape) * max(np.abs(A).sum(axis=0).max(), 1.0)
    gradient = A.T @ b
    for _ in range(max_iter):
        if passive.all() or gradient[~passive].max() <= tol:
            break
        passive[np.argmax(np.where(passive, -np.inf, gradient))] = True
        while True:
            trial = np.zeros(n)
            trial[passive] = np.linalg.lstsq(A[:, passive], b, rcond=None)[0]
            blocking = passive & (trial <= tol)
            if not blocking.any():
                break
            step = np.min(x[blocking] / (x[blocking] - trial[blocking]))
            x = x + step * (trial - x)
            passive &= x > tol
            x[~passive] = 0.0
        x = trial
        gradient = A.T @ (b - A @ x)
    return x


def _check_obstacles(centers: Any, radii: Any, n_dims: int) -> tuple[np.ndarray, np.ndarray]:
    c = check_finite_array(centers, "centers", ndim=(0, 1, 2))
    if c.ndim < 2:
        c = c.reshape(1, -1)
    if c.shape[0] == 0 or c.shape[1] == 0:
        raise ValidationError(f"centers must hold at least one obstacle centre, got shape {c.shape}")
    if c.shape[1] > n_dims:
        raise ValidationError(
            f"centers must have at most {n_dims} coordinate(s) (the model's dimensions), got {c.shape[1]}"
        )
    r = check_finite_array(radii, "radii", ndim=(0, 1))
    if r.ndim == 1 and r.shape[0] != c.shape[0]:
        raise ValidationError(f"radii must have one entry per obstacle ({c.shape[0]}), got {r.shape[0]}")
    r = np.broadcast_to(r, (c.shape[0],)).copy()
    if np.any(r < 0):
        raise ValidationError(f"radii must be non-negative, got a minimum of {r.min()!r}")
    return c, r


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of the contiguous True stretches of ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def _run_direction(diff: np.ndarray, dist: np.ndarray, positions: np.ndarray, start: int, stop: int) -> np.ndarray:
    """One push-out direction for a stretch of phases that enters an obstacle."""
    deepest = start + int(np.argmin(dist[start:stop]))
    if dist[deepest] > 1e-9 * max(1.0, float(np.abs(diff[deepest]).max())):
        return diff[deepest] / dist[deepest]
    n_coords = diff.shape[1]
    if n_coords == 1:
        side = np.sign(diff[start:stop, 0].sum())
        return np.array([side if side != 0 else 1.0])
    # Through the centre: push sideways, perpendicular to the motion in the first two coordinates.
    lo, hi = max(deepest - 1, 0), min(deepest + 1, len(positions) - 1)
    velocity = positions[hi] - positions[lo]
    normal = np.zeros(n_coords)
    normal[0], normal[1] = -velocity[1], velocity[0]
    norm = np.linalg.norm(normal)
    if norm == 0:
        normal[0], norm = 1.0, 1.0
    return normal / norm


def avoid_obstacles(
    promp: ProMP,
    centers: Any,
    radii: Any,
    margin: float = 0.0,
    z: Any = None,
    max_iter: int = 100,
    tol: float = 1e-4,
    return_info: bool = False,
) -> ProMP | tuple[ProMP, dict[str, Any]]:
    """Move a ProMP's mean out of spherical obstacles, as little as the distribution allows.

    Finds the weight mean ``w`` closest to the original ``μ`` in Mahalanobis distance,
    ``min (w - μ)ᵀ Σ⁻¹ (w - μ)``, such that the mean trajectory keeps at least
    ``radius + margin`` from every obstacle centre at every phase in ``z``, in the first
    ``len(center)`` dimensions (an interval ``[c - r, c + r]`` in 1-D). The covariance is
    kept, so the band moves with the mean.

    The non-convex constraints ``‖p(z_i) - c‖ ≥ ρ`` are handled by sequential convex
    programming: at the current mean, each is replaced by the tangent half-space
    ``nᵀ (p(z_i) - c) ≥ ρ`` with ``n`` the unit vector from the centre to the point (one common
    direction, that of the deepest point, for a stretch of phases inside an obstacle; sideways
    if the path runs through the centre). Since ``‖p - c‖ ≥ nᵀ (p - c)``, every solution of
    the linearised problem clears the obstacles. Each linearised problem is a QP with linear
    inequality constraints; in whitened coordinates ``x`` of the constrained weights
    (``w_d = μ_d + Σ_d^{1/2} x``, the other dimensions following through their correlation)
    it is the least-distance problem ``min ‖x‖² s.t. G x ≥ h``, solved exactly through
    Lawson & Hanson's reduction to one non-negative least-squares problem (their active-set NNLS),
    which also proves infeasibility. The constraints are re-linearised at the new mean until
    the objective settles. Phases closer than ``1.5 (radius + margin)`` to an obstacle are
    constrained, and any other phase that the new mean would bring into an obstacle is added
    (cutting planes), so every iterate clears every obstacle at every phase checked and the
    objective never increases after the first iterate.

    Parameters
    ----------
    promp : ProMP
        A fitted ProMP; it is not modified.
    centers : array-like of shape (M, d) or (d,)
        Obstacle centres in the first ``d <= D`` dimensions.
    radii : float or array-like of shape (M,)
        Obstacle radii (non-negative).
    margin : float
        Extra clearance (non-negative).
    z : array-like, optional
        Phases at which the clearance is enforced (default ``phase_grid(200)``).
    max_iter : int
        Maximum number of re-linearisations.
    tol : float
        Stop when the squared Mahalanobis distance changes by less than this fraction. Every
        iterate clears the obstacles at the phases checked, so ``tol`` only trades optimality
        for time.
    return_info : bool
        Also return a dict with ``iterations``, ``min_clearance`` (smallest distance minus
        ``radius + margin`` over the phases checked) and ``mahalanobis`` (``√((w-μ)ᵀΣ⁻¹(w-μ))``).

    Returns
    -------
    ProMP or (ProMP, dict)

    Raises
    ------
    InfeasibleError
        When no weight mean reachable under the distribution clears the obstacles (for
        example when conditioning has pinned the trajectory inside one, or two obstacles
        leave a gap narrower than needed), or when the iteration cannot find one: a result
        that collides is never returned. The error is conservative: the linearisation picks
        a side for each obstacle at the start, so a path squeezed between two nearby
        obstacles is reported infeasible even where going round both would have worked
        (about 1 % of random obstacle sets in the tests).
    """
    _check_fitted_promp(promp)
    n_dims, n_basis = promp.n_dims_, promp.n_basis
    c, r = _check_obstacles(centers, radii, n_dims)
    margin = check_real(margin, "margin", minimum=0.0)
    max_iter = check_int(max_iter, "max_iter", minimum=1)
    tol = check_real(tol, "tol", minimum=0.0)
    phases = check_phase(z, default_steps=200)
    n_coords = c.shape[1]
    n_sub = n_coords * n_basis
    need = r + margin
    target = need * (1.0 + 1e-7) + 1e-12  # a hair inside, so round-off never ends in contact
    phi = promp.basis_(phases)  # (T, K)
    mu = np.asarray(promp.weight_mean_, dtype=np.float64)
    sigma = np.asarray(promp.weight_cov_, dtype=np.float64)
    # Whitening of the constrained weights (the first d·K): Σ_sub = root rootᵀ (a symmetric
    # square root that tolerates the singular covariances left by exact conditioning); the
    # other weights follow through their correlation, w - μ = Σ[:, :dK] Σ_sub⁺ root x.
    evals, evecs = np.linalg.eigh(sigma[:n_sub, :n_sub])
    keep = evals > 1e-12 * max(float(evals[-1]), np.finfo(float).tiny)
    root = evecs[:, keep] * np.sqrt(evals[keep])
    gain = sigma[:, :n_sub] @ (evecs[:, keep] / np.sqrt(evals[keep]))

    def positions(w: np.ndarray) -> np.ndarray:
        return phi @ w[:n_sub].reshape(n_coords, n_basis).T  # (T, d)

    def clearance(p: np.ndarray) -> np.ndarray:
        return np.linalg.norm(p[:, None, :] - c[None], axis=2) - need  # (T, M)

    def solve(normals: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, float]:
        idx_t, idx_m = np.nonzero(active)
        n = normals[idx_t, idx_m]  # (n_rows, d)
        A = (n[:, :, None] * phi[idx_t, None, :]).reshape(idx_t.size, n_sub)
        h = target[idx_m] + np.einsum("ij,ij->i", n, c[idx_m]) - A @ mu[:n_sub]
        # Least-distance programming min ‖x‖² s.t. G x ≥ h, G = A root, through one NNLS
        # problem (Lawson & Hanson, Solving Least Squares Problems, ch. 23).
        E = np.vstack([(A @ root).T, h[None, :]])
        f = np.zeros(E.shape[0])
        f[-1] = 1.0
        u = _nnls(E, f, max_iter=50 * E.shape[1])
        residual = E @ u - f
        if residual[-1] > -1e-12:
            raise InfeasibleError(
                "avoid_obstacles found no mean trajectory that clears the obstacles: the linearised "
                "constraints are infeasible under the weight distribution (it may pin the trajectory "
                "inside an obstacle, or two obstacles may leave too narrow a gap)"
            )
        x = -residual[:-1] / residual[-1]
        return mu + gain @ x, float(x @ x)  # the new mean and (w - μ)ᵀ Σ⁻¹ (w - μ)

    w = mu.copy()
    objective = 0.0
    iterations = 0
    for iterations in range(1, max_iter + 1):
        p = positions(w)
        diff = p[:, None, :] - c[None]  # (T, M, d)
        dist = np.linalg.norm(diff, axis=2)
        if iterations == 1 and np.all(dist >= need):
            break  # the original mean is already clear
        normals = diff / np.maximum(dist, np.finfo(float).tiny)[:, :, None]
        active = dist < 1.5 * need + 1e-12
        for m in range(c.shape[0]):
            for start, stop in _runs(active[:, m]):
                if np.any(dist[start:stop, m] < need[m]):
                    normals[start:stop, m] = _run_direction(diff[:, m], dist[:, m], p, start, stop)
        while True:  # cutting planes: add the far phases that the new mean would hit
            w_new, new_objective = solve(normals, active)
            missed = (clearance(positions(w_new)) < 0) & ~active
            if not missed.any():
                break
            active |= missed
        w = w_new
        if iterations > 1 and abs(new_objective - objective) <= tol * max(new_objective, 1e-300):
            objective = new_objective
            break
        objective = new_objective
    min_clearance = float(clearance(positions(w)).min())
    if min_clearance < 0.0:
        raise InfeasibleError(
            f"avoid_obstacles could not clear the obstacles in {max_iter} iterations "
            f"(smallest clearance {min_clearance:.3g}); increase max_iter or check the obstacles"
        )
    result = promp.with_distribution(w, sigma.copy())
    if return_info:
        return result, {"iterations": iterations, "min_clearance": min_clearance, "mahalanobis": float(np.sqrt(objective))}
    return result
