"""Real-time adaptation of a ProMP: streaming observations, phase estimation, obstacle avoidance.

:class:`OnlineAdapter` folds observed steps of an ongoing movement into the weight
distribution one at a time (a recursive Bayesian update in Kalman form, no refit) and
predicts the rest of the movement. Its weights may drift (a random walk shaped by the
prior), so that it follows disturbances no demonstration showed; it reports when the
execution leaves the demonstrated distribution, re-plans the remainder around obstacles
that appear during the movement, and can estimate how fast the movement runs.
:func:`~segpromp.avoid_obstacles` moves the mean of a ProMP out of spherical obstacles with the
smallest Mahalanobis change of its weights.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from scipy.stats import chi2

from ._kalman import fold_bank
from ._validation import check_dims, check_fitted, check_finite_array, check_int, check_phase, check_real, phase_grid
from .exceptions import InfeasibleError, ValidationError
from .promp import ProMP

__all__ = ["OnlineAdapter", "avoid_obstacles"]


def _check_fitted_promp(promp: Any, name: str = "promp") -> None:
    if not isinstance(promp, ProMP):
        raise ValidationError(f"{name} must be a fitted ProMP, got {type(promp).__name__}")
    check_fitted(promp, "weight_mean_")


# The detector tests the innovations of this much of the movement at a time.
_WINDOW = 0.02
# The drift rates between which drift="auto" chooses: none, and a wander of one prior standard
# deviation over the detector's window.
_AUTO_RATES = (0.0, 1.0 / _WINDOW)


class OnlineAdapter:
    """Recursive Bayesian adaptation of a ProMP to the observed steps of an ongoing movement.

    Each :meth:`update` conditions the weight distribution ``N(μ, Σ)`` on one observed step
    ``y = Ψ w + v``, ``v ~ N(0, R)``, where ``Ψ`` picks the observed dimensions of ``Φ(z)``
    (paper eq. 4). In Kalman form, with ``P = Σ Ψᵀ``, ``S = Ψ P + R`` and ``L = P S⁺``::

        μ ← μ + L (y - Ψ μ),    Σ ← Σ - G Gᵀ,  G = P (S⁺)^(1/2)

    ``Σ - G Gᵀ = Σ - P S⁺ Pᵀ`` is Joseph's form ``(I - LΨ) Σ (I - LΨ)ᵀ + L R Lᵀ`` at this
    gain, written as one symmetric rank-``d`` product (``d`` observed dimensions, cost
    ``O((D·K)² d)``, no refit); with a pseudo-inverse of ``S`` that drops the directions an
    exact observation (``obs_var = 0``) already pinned, the covariance stays symmetric
    positive semi-definite over any number of updates. Without drift, ``k`` updates equal
    one batch :meth:`ProMP.condition` on the same points with variance ``obs_var``. The
    ProMP given is never modified. The arithmetic is compiled (numba, on the first update of
    a process; the compiled code is cached on disk).

    **Drift** (``drift``). Exact conditioning can only move the movement inside the span of
    the demonstrations. With drift the weights follow a random walk between updates,
    ``w ← w + η``, ``η ~ N(0, q Δz Σ_w)`` (``Δz`` the phase since the last update, ``Σ_w``
    the prior's weight covariance, so the walk stays in directions the demonstrations
    vary in): over a whole movement the weights may wander by ``√q`` prior standard
    deviations, and old observations are gradually forgotten. ``drift="auto"`` chooses
    ``q`` by predictive likelihood between two filters run side by side: one without
    drift (the demonstrated distribution, which the detector below also reads) and one
    drifting at ``q = 1 / 0.02 = 50``, a wander of one prior standard deviation over the
    detector's window (the last 2 % of the movement), so that the filter forgets on the
    time scale on which the detector decides. Each filter's predictive log-likelihoods
    ``log N(y; Ψμ, S)`` sum to the log-probability it gave the observations so far
    (Dawid's prequential score); :attr:`promp` and ``drift_`` are those of the filter with
    the higher sum. An execution that follows the demonstrations keeps the exact filter,
    and the adapter is then exact conditioning; one that departs from them switches to
    the drifting filter once it has predicted the observations better. Two filters are
    what a control loop can afford (the latency target is 100 µs at ``D = 7, K = 20``).

    **Disturbance detector.** Under the demonstrated distribution (the filter without
    drift) the whitened innovations ``S^(-1/2) ν`` of successive updates are independent
    standard normal. Over the updates of the last ``2 %`` of the movement, two statistics
    are tested against their ``χ²`` distributions: the normalised innovations squared
    ``Σ νᵀ S⁻¹ ν`` (any departure; degrees of freedom: the values observed) and the squared
    norm of the summed whitened innovations over their count (a persistent shift, which it
    detects far sooner; one degree of freedom per dimension observed). Each update where
    one fires appends ``(z, statistic)`` to ``events_``. An update ``Δz`` after the
    last one is tested at level ``alpha Δz / 2`` per statistic, so that by the union bound
    an execution that follows the demonstrations raises a false alarm with probability at
    most ``alpha`` over a whole movement, however often it is observed.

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
    update then costs ``len(speeds)`` plain updates. Phase estimation uses exact
    conditioning (``drift`` must be 0).

    Parameters
    ----------
    promp : ProMP
        A fitted ProMP (the prior).
    obs_var : float or array-like of shape (D,), optional
        Variance ``R`` of an observation, per dimension (``>= 0``). Default: ``promp.noise_var_``.
    drift : float or "auto"
        Drift rate ``q >= 0`` of the weights (0: exact conditioning), or ``"auto"``.
    alpha : float
        False-alarm probability of the disturbance detector over a whole movement, in ``(0, 1)``.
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
    drift_ : float
        The drift rate in use (the current estimate with ``drift="auto"``).
    events_ : list of (float, float)
        ``(z, statistic)`` for every update where the disturbance detector fired (the
        statistic of the test that fired).
    speed_ : float
        Current speed estimate (1.0 without phase estimation).
    """

    def __init__(
        self,
        promp: ProMP,
        obs_var: Any = None,
        drift: float | str = 0.0,
        alpha: float = 0.05,
        phase_estimation: bool = False,
        duration: float = 1.0,
        speeds: Any = None,
    ) -> None:
        self.prior = promp
        self.obs_var = obs_var
        self.drift = drift
        self.alpha = alpha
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
        self._auto = isinstance(self.drift, str)
        if self._auto and self.drift != "auto":
            raise ValidationError(f"drift must be a non-negative number or 'auto', got {self.drift!r}")
        self.drift_ = 0.0 if self._auto else check_real(self.drift, "drift", minimum=0.0)
        self._alpha = check_real(self.alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
        if self._alpha >= 1.0:
            raise ValidationError(f"alpha must be < 1, got {self._alpha}")
        self._prior_cov = np.array(promp.weight_cov_, dtype=np.float64, order="C")
        blocks = np.einsum("dkdl->dkl", self._prior_cov.reshape(n_dims, n_basis, n_dims, n_basis))
        self._prior_spread = float(np.linalg.eigvalsh(blocks)[:, -1].max())  # φᵀ Σ_dd φ <= this ‖φ‖², every d
        self._mean = np.array(promp.weight_mean_, dtype=np.float64, order="C")
        basis = promp.basis_
        self._centers = np.asarray(basis.centers, dtype=np.float64)
        self._inv_width = 1.0 / float(basis.width)
        self._normalized = bool(basis.normalized)
        self._posterior: ProMP | None = None
        self._last_z = 0.0
        self._window: deque[tuple[float, float, int, np.ndarray, np.ndarray]] = deque()  # the detector's window
        # sums over the detector's window: NIS and its dof, whitened innovations and their counts
        self._energy, self._energy_dof, self._shift, self._count = 0.0, 0, np.zeros(n_dims), np.zeros(n_dims)
        self._all_observed = np.ones(n_dims)
        self._every_dim = np.arange(n_dims, dtype=np.int64)
        self._tested_z = 0.0
        self._thresholds: dict[tuple[int, float], float] = {}
        self.events_: list[tuple[float, float]] = []
        self.n_updates_ = 0
        self.speed_ = 1.0
        if self.phase_estimation:
            if self._auto or self.drift_ > 0:
                raise ValidationError("phase_estimation uses exact conditioning: drift must be 0")
            self._duration = check_real(self.duration, "duration", minimum=0.0, strict=True)
            grid = np.geomspace(0.5, 2.0, 31) if self.speeds is None else check_finite_array(self.speeds, "speeds", ndim=1)
            if grid.size == 0 or np.any(grid <= 0):
                raise ValidationError(f"speeds must be a non-empty list of positive speeds, got {self.speeds!r}")
            self._speeds = grid
            self._loglik = np.zeros(grid.size)
            self._bank_mean = np.repeat(self._mean[None], grid.size, axis=0)
            self._bank_cov = np.repeat(self._prior_cov[None], grid.size, axis=0)
            self._bank_drift = np.zeros(grid.size)
            self._select(int(np.argmin(np.abs(np.log(grid)))))
        else:
            # one filter per drift rate; "auto" selects between them by predictive likelihood
            self._rates = np.array(_AUTO_RATES if self._auto else [self.drift_])
            self._loglik = np.zeros(self._rates.size)
            self._bank_mean = np.repeat(self._mean[None], self._rates.size, axis=0)
            self._bank_cov = np.repeat(self._prior_cov[None], self._rates.size, axis=0)
            self._bank_drift = np.zeros(self._rates.size)
            self._best = 0
        return self

    # ------------------------------------------------------------------ hot path
    def _basis_rows(self, phases: np.ndarray) -> np.ndarray:
        """``φ(z)`` of the prior's basis at each phase, ``(len(phases), K)`` (the basis itself, without its checks)."""
        u = np.subtract.outer(phases, self._centers)
        u *= u
        u *= -0.5 * self._inv_width**2
        if self._normalized:
            u -= u.max(axis=1, keepdims=True)
        np.exp(u, out=u)
        if self._normalized:
            u /= u.sum(axis=1, keepdims=True)
        return u

    def _fold_bank(self, phi: np.ndarray, y: np.ndarray, sel: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One update of every bank member ``(M,)`` at its basis row ``phi`` (``(M, K)``, or ``(1, K)`` shared).

        Returns the predictive log-likelihoods, the normalised innovations squared and the
        ranks of the innovation covariances, per member (see :func:`segpromp._kalman.fold_bank`).
        """
        n_members = self._bank_mean.shape[0]
        if phi.shape[0] != n_members:
            phi = np.repeat(phi, n_members, axis=0)
        dims = self._every_dim if sel is None else sel.astype(np.int64)
        # a bound on the prior predictive variance at these phases: the scale below which S vanishes
        scale = self._prior_spread * (phi * phi).sum(axis=1) + self._R.max()
        loglik, nis, rank, self._whitened = fold_bank(
            self._bank_cov, self._bank_mean, self._prior_cov, self._bank_drift, phi, y, dims, self._R[dims], scale
        )
        self.n_updates_ += 1
        self._posterior = None
        return loglik, nis, rank

    def _drift(self, z: float) -> None:
        """Add each bank member's random walk since the last update, ``q Δz Σ_w``.

        A member's covariance is kept as ``C + a Σ_w``: the walk only grows the scalar ``a``,
        and the updates act on ``C`` (a Kalman update subtracts the same term from either
        form), so drifting costs no ``(D·K)²`` operation.
        """
        dz = abs(z - self._last_z)
        self._last_z = z
        self._bank_drift += self._rates * dz

    def _detect(self, z: float, nis: float, dof: int, whitened: np.ndarray, dims: np.ndarray | None) -> None:
        """Two χ² tests of the whitened innovations of the last 2 % of the movement, each at ``alpha Δz / 2``."""
        if dims is None:
            shift, count = whitened, self._all_observed
        else:
            shift, count = np.zeros(self._D), np.zeros(self._D)
            shift[dims], count[dims] = whitened, 1.0
        window = self._window
        window.append((z, nis, dof, shift, count))
        self._energy += nis
        self._energy_dof += dof
        self._shift += shift
        self._count += count
        while z - window[0][0] >= _WINDOW:
            _, old_nis, old_dof, old_shift, old_count = window.popleft()
            self._energy -= old_nis
            self._energy_dof -= old_dof
            self._shift -= old_shift
            self._count -= old_count
        # Σ νᵀS⁻¹ν: any departure; ‖Σ S^(-1/2) ν‖² / m: a persistent shift (the counts are whole
        # numbers, and a dimension not seen in the window has a zero sum)
        shift = float(self._shift @ (self._shift / np.maximum(self._count, 1.0)))
        tests = ((self._energy, self._energy_dof), (shift, int(np.count_nonzero(self._count))))
        level = round(math.log10(0.5 * self._alpha * max(z - self._tested_z, 1e-6)), 2)  # union bound: alpha
        self._tested_z = z
        for statistic, dofs in tests:
            if dofs > 0 and statistic > self._threshold(level, dofs):
                self.events_.append((z, float(statistic)))
                break

    def _threshold(self, log_level: float, dofs: int) -> float:
        """The ``χ²_dofs`` quantile at level ``10^log_level`` (cached)."""
        key = (dofs, log_level)
        if key not in self._thresholds:
            self._thresholds[key] = float(chi2.isf(10.0**log_level, dofs))
        return self._thresholds[key]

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
            phases = np.minimum(self._speeds * (z / self._duration), 1.0)
            loglik, nis, rank = self._fold_bank(self._basis_rows(phases), y, sel)
            self._loglik += loglik  # the sequential predictive likelihoods multiply to p(y_1..k | α)
            best = int(np.argmax(self._loglik))
            self._select(best)
            self._detect(float(phases[best]), float(nis[best]), int(rank[best]), self._whitened[best], sel)
            return self
        if not 0.0 <= z <= 1.0:
            raise ValidationError(f"z must be a phase in [0, 1], got {z!r}")
        self._drift(z)
        loglik, nis, rank = self._fold_bank(self._basis_rows(np.array([z])), y, sel)
        self._loglik += loglik
        best = int(np.argmax(self._loglik))
        self.drift_ = float(self._rates[best])
        self._mean, self._best = self._bank_mean[best], best
        self._detect(z, float(nis[0]), int(rank[0]), self._whitened[0], sel)  # member 0: no drift, the demonstrations
        return self

    def _select(self, best: int) -> None:
        self.speed_ = float(self._speeds[best])
        self._mean = self._bank_mean[best]
        self._best = best
        self._posterior = None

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
            cov = self._bank_cov[self._best] + self._bank_drift[self._best] * self._prior_cov
            # PSD up to round-off relative to the prior, which a tiny posterior need not pass as
            # a user-given covariance would: built directly, not through with_distribution
            self._posterior = self.prior._derived(self._mean.copy(), cov)
        return self._posterior

    def avoid(self, centers: Any, radii: Any, margin: float = 0.0, z_now: float | None = None) -> ProMP:
        """Re-plan the rest of the movement around obstacles that appeared while it runs.

        From the current posterior, the position and velocity at ``z_now`` (default: the
        phase of the last update) are held exactly, and :func:`~segpromp.avoid_obstacles` moves the
        mean of the remainder, phases ``z_now..1``, out of the obstacles with the smallest
        Mahalanobis change; the observations folded in so far are kept, and later updates
        go on from the re-planned mean. Returns the re-planned posterior (also
        :attr:`promp`); raises :class:`~segpromp.exceptions.InfeasibleError` when the
        remainder cannot clear the obstacles.
        """
        if self.phase_estimation:
            raise ValidationError("avoid needs phases: it is not available with phase_estimation=True")
        z_now = self._last_z if z_now is None else check_real(z_now, "z_now", minimum=0.0, maximum=1.0)
        posterior = self.promp
        at = np.array([z_now])
        weights = posterior.weight_mean_.reshape(self._D, self._K)
        position = posterior.basis_(at) @ weights.T
        velocity = posterior.basis_.derivative(at) @ weights.T
        held = posterior.condition(at, position, var=0.0).condition(at, velocity, var=0.0, derivative=1)
        remainder = z_now + (1.0 - z_now) * phase_grid(200)
        replanned = avoid_obstacles(held, centers, radii, margin=margin, z=remainder)
        self._bank_mean += replanned.weight_mean_ - posterior.weight_mean_
        self._posterior = None
        return self.promp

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


def _pinned_phases(promp: ProMP, n_coords: int) -> np.ndarray:
    """Phases where the distribution pins the first ``n_coords`` coordinates (zero variance).

    No weight mean within the distribution can move the trajectory there, so these phases
    must be clear whatever phases the caller checks. Found as the local minima of the summed
    variance on a fine grid, refined by a bounded scalar minimisation, that fall below
    ``1e-12`` of its largest value.
    """
    from scipy.optimize import minimize_scalar

    grid = phase_grid(1001)

    def spread(z: float | np.ndarray) -> np.ndarray:
        return promp.var(np.atleast_1d(z))[:, :n_coords].sum(axis=1)

    values = spread(grid)
    floor = 1e-12 * max(float(values.max()), np.finfo(float).tiny)
    minima = np.flatnonzero((values <= np.roll(values, 1)) & (values <= np.roll(values, -1)))
    minima = minima[values[minima] <= 1e-4 * values.max()]  # near a pinned phase the variance is tiny
    pinned = []
    for i in minima:
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        best = minimize_scalar(lambda z: float(spread(z)[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if best.fun <= floor:
            pinned.append(float(best.x))
    return np.array(pinned)


def avoid_obstacles(
    promp: ProMP,
    centers: Any,
    radii: Any,
    margin: float = 0.0,
    z: Any = None,
    max_iter: int = 100,
    tol: float = 1e-4,
    return_info: bool = False,
    windows: Any = None,
) -> ProMP | tuple[ProMP, dict[str, Any]]:
    """Move a ProMP's mean out of spherical obstacles, as little as the distribution allows.

    Finds the weight mean ``w`` closest to the original ``μ`` in Mahalanobis distance,
    ``min (w - μ)ᵀ Σ⁻¹ (w - μ)``, such that the mean trajectory keeps at least
    ``radius + margin`` from every obstacle centre at every phase in ``z``, in the first
    ``len(center)`` dimensions (an interval ``[c - r, c + r]`` in 1-D), and at every phase
    where the distribution pins the trajectory exactly (an exact via-point: no weight mean
    can move it there, so it must be clear). The covariance is kept, so the band moves with
    the mean.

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
    windows : array-like of shape (M, 2), optional
        ``(z_start, z_stop)``: obstacle ``m`` only applies at the phases within its window (an
        obstacle that exists for part of the motion, or one seen from a moving frame, such as
        an obstacle as a link of the arm sees it). Default: every obstacle at every phase.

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
    n_coords = c.shape[1]
    phases = np.union1d(check_phase(z, default_steps=200), _pinned_phases(promp, n_coords))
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

    applies = np.ones((phases.size, c.shape[0]), dtype=bool)
    if windows is not None:
        bounds = check_finite_array(windows, "windows", ndim=2)
        if bounds.shape != (c.shape[0], 2):
            raise ValidationError(f"windows must have one (z_start, z_stop) row per obstacle ({c.shape[0]}, 2), got {bounds.shape}")
        applies = (phases[:, None] >= bounds[None, :, 0]) & (phases[:, None] <= bounds[None, :, 1])

    def clearance(p: np.ndarray) -> np.ndarray:
        return np.where(applies, np.linalg.norm(p[:, None, :] - c[None], axis=2) - need, np.inf)  # (T, M)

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
        if iterations == 1 and np.all((dist >= need) | ~applies):
            break  # the original mean is already clear
        normals = diff / np.maximum(dist, np.finfo(float).tiny)[:, :, None]
        active = (dist < 1.5 * need + 1e-12) & applies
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
