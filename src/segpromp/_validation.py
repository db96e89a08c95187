"""The one place where inputs are checked and normalised.

Every public function calls these helpers before doing any work, so that bad input
is refused with a :class:`~segpromp.exceptions.ValidationError` whose message names
the argument, the expectation and the value received.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from sklearn.utils import check_random_state as _sk_check_random_state

from .exceptions import NotFittedError, ValidationError

__all__ = [
    "Demonstrations",
    "check_demonstrations",
    "check_trajectory",
    "check_recordings",
    "check_phase",
    "phase_grid",
    "check_times",
    "check_int",
    "check_real",
    "check_finite_array",
    "check_random_state",
    "check_fitted",
    "check_variance",
    "check_dims",
    "check_labels",
    "check_change_points",
]


def _describe(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_int(value: Any, name: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as an int, refusing bools, non-integers and values out of range."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Integral):
        raise ValidationError(f"{name} must be an integer, got {_describe(value)}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValidationError(f"{name} must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValidationError(f"{name} must be <= {maximum}, got {value}")
    return value


def check_real(
    value: Any,
    name: str,
    minimum: float | None = None,
    maximum: float | None = None,
    strict: bool = False,
) -> float:
    """Return ``value`` as a finite float within ``[minimum, maximum]`` (open at ``minimum`` if ``strict``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real):
        raise ValidationError(f"{name} must be a real number, got {_describe(value)}")
    value = float(value)
    if not np.isfinite(value):
        raise ValidationError(f"{name} must be finite, got {value}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        op = ">" if strict else ">="
        raise ValidationError(f"{name} must be {op} {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValidationError(f"{name} must be <= {maximum}, got {value}")
    return value


def check_finite_array(value: Any, name: str, ndim: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Convert to a float64 array and refuse NaN/inf, complex or non-numeric content and wrong ranks."""
    try:
        array = np.asarray(value)
        if array.dtype.kind == "c":
            raise ValidationError(f"{name} must be real, got complex values ({_describe(value)})")
        array = array.astype(np.float64, copy=False)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ValidationError):
            raise
        raise ValidationError(f"{name} must be numeric, got {_describe(value)}") from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if array.ndim not in allowed:
            expected = " or ".join(f"{d}-D" for d in allowed)
            raise ValidationError(f"{name} must be {expected}, got an array of shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = int(np.size(array) - np.count_nonzero(np.isfinite(array)))
        raise ValidationError(f"{name} must be finite, got {bad} NaN or infinite value(s)")
    return array


def check_trajectory(y: Any, name: str = "y", min_length: int = 2) -> np.ndarray:
    """Return one trajectory as a ``(T, D)`` float64 array (a 1-D input becomes ``D = 1``)."""
    array = check_finite_array(y, name, ndim=(1, 2))
    if array.ndim == 1:
        array = array[:, None]
    if array.shape[0] < min_length:
        raise ValidationError(
            f"{name} must have at least {min_length} time steps, got {array.shape[0]} (shape {array.shape})"
        )
    if array.shape[1] < 1:
        raise ValidationError(f"{name} must have at least one dimension, got shape {array.shape}")
    return array


def check_times(t: Any, n_steps: int, name: str = "t") -> np.ndarray:
    """Check a strictly increasing time vector of length ``n_steps``."""
    times = check_finite_array(t, name, ndim=1)
    if times.shape[0] != n_steps:
        raise ValidationError(f"{name} must have {n_steps} entries (one per time step), got {times.shape[0]}")
    if n_steps > 1 and np.any(np.diff(times) <= 0):
        first = int(np.argmax(np.diff(times) <= 0))
        raise ValidationError(
            f"{name} must be strictly increasing, but {name}[{first + 1}]={float(times[first + 1])} "
            f"<= {name}[{first}]={float(times[first])}"
        )
    return times


def times_to_phase(t: np.ndarray) -> np.ndarray:
    """Map increasing times to phase ``z = (t - t[0]) / (t[-1] - t[0])`` in ``[0, 1]``."""
    z = (t - t[0]) / (t[-1] - t[0])
    z[-1] = 1.0
    return z


def check_phase(z: Any, name: str = "z", default_steps: int | None = None) -> np.ndarray:
    """Return phases as a 1-D float64 array in ``[0, 1]``.

    ``z`` is a phase or an array of phases; a scalar, integer or not, is one phase, so
    ``1`` is the end of the movement. Evenly spaced steps are spelled
    ``segpromp.phase_grid(n)``. ``None`` gives ``phase_grid(default_steps)`` where a
    default is documented.
    """
    if z is None and default_steps is not None:
        return phase_grid(default_steps)
    phases = check_finite_array(z, name, ndim=(0, 1)).reshape(-1)
    if phases.size == 0:
        raise ValidationError(f"{name} must contain at least one phase, got an empty array")
    if np.any(phases < 0.0) or np.any(phases > 1.0):
        hint = ""
        if np.ndim(z) == 0 and isinstance(z, Integral):
            hint = f"; for {int(z)} evenly spaced steps pass segpromp.phase_grid({int(z)})"
        raise ValidationError(
            f"{name} must lie in [0, 1], got values from {float(phases.min())} to {float(phases.max())}{hint}"
        )
    return phases


def phase_grid(n_steps: int) -> np.ndarray:
    """``n_steps`` evenly spaced phases from 0 to 1 (one step gives phase 0).

    This is how a number of steps is asked for wherever a phase ``z`` is accepted:
    ``promp.mean(phase_grid(100))``. A bare integer is a phase, never a step count.
    """
    n = check_int(n_steps, "n_steps", minimum=1)
    return np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)


@dataclass(frozen=True)
class Demonstrations:
    """Validated demonstrations.

    Attributes
    ----------
    trajectories : list of ndarray
        One ``(T_i, D)`` float64 array per demonstration.
    phases : list of ndarray
        The phase ``z_i`` in ``[0, 1]`` of every time step of each demonstration.
    stacked : ndarray or None
        The ``(N, T, D)`` array when every demonstration has the same length and evenly
        spaced phases (the fast path), else None.
    input_shape : tuple
        Shape of the input as given, or ``None`` for a list of arrays.
    """

    trajectories: list[np.ndarray]
    phases: list[np.ndarray]
    stacked: np.ndarray | None
    input_shape: tuple[int, ...] | None

    @property
    def n_demos(self) -> int:
        return len(self.trajectories)

    @property
    def n_dims(self) -> int:
        return self.trajectories[0].shape[1]


def _as_list_of_items(X: Any, name: str, kind: str) -> tuple[list[Any], bool]:
    """Split ``X`` into items: a 3-D array or a list of arrays is several, anything else is one.

    A list whose elements are all scalars is one 1-D item. Returns ``(items, single)``.
    """
    if isinstance(X, np.ndarray):
        if X.ndim == 3:
            if X.shape[0] == 0:
                raise ValidationError(f"{name} must contain at least one {kind}, got shape {X.shape}")
            return list(X), False
        return [X], True
    if isinstance(X, Sequence) and not isinstance(X, (str, bytes)):
        if len(X) == 0:
            raise ValidationError(f"{name} must contain at least one {kind}, got an empty list")
        if all(np.ndim(x) == 0 for x in X):
            return [X], True
        return list(X), False
    return [X], True


def split_times(t: Any, n_items: int) -> list[Any]:
    """``t`` as one time vector per demonstration: a single vector is shared by all ``n_items``."""
    if isinstance(t, np.ndarray) and t.ndim == 1:
        return [t] * n_items
    if isinstance(t, Sequence) and len(t) > 0 and all(np.ndim(ti) == 0 for ti in t):
        return [t] * n_items
    t_list = list(t) if isinstance(t, (Sequence, np.ndarray)) else [t]
    if len(t_list) != n_items:
        raise ValidationError(f"t must give one time vector per demonstration ({n_items}), got {len(t_list)}")
    return t_list


def check_demonstrations(Y: Any, t: Any = None, name: str = "Y", n_dims: int | None = None) -> Demonstrations:
    """Validate demonstrations given as ``(N, T, D)``, a list of ``(T_i, D)`` arrays or one ``(T, D)``/``(T,)``.

    Parameters
    ----------
    Y : array-like or list of array-like
        The demonstrations. A Python list is read as a list of demonstrations unless all
        its elements are scalars (one 1-D demonstration); pass one ``(T, D)`` demonstration
        as an ndarray.
    t : array-like or list of array-like, optional
        Strictly increasing times: one vector per demonstration, or one vector shared by
        all demonstrations. Converted to phase ``z = (t - t[0]) / (t[-1] - t[0])``.
    name : str
        Argument name used in error messages.
    n_dims : int, optional
        Required number of dimensions (e.g. that of a fitted model).
    """
    items, single = _as_list_of_items(Y, name, "demonstration")
    trajectories = [check_trajectory(y, name if single else f"{name}[{i}]") for i, y in enumerate(items)]
    dims = sorted({traj.shape[1] for traj in trajectories})
    if len(dims) > 1:
        raise ValidationError(f"every demonstration in {name} must have the same number of dimensions, got {dims}")
    if n_dims is not None and dims[0] != n_dims:
        raise ValidationError(f"{name} must have {n_dims} dimension(s) to match the model, got {dims[0]}")

    if t is None:
        phases = [np.linspace(0.0, 1.0, traj.shape[0]) for traj in trajectories]
    else:
        phases = [
            times_to_phase(check_times(ti, traj.shape[0], name="t" if single else f"t[{i}]"))
            for i, (ti, traj) in enumerate(zip(split_times(t, len(trajectories)), trajectories))
        ]

    stacked = None
    if t is None and len({traj.shape[0] for traj in trajectories}) == 1:
        if isinstance(Y, np.ndarray) and Y.ndim == 3 and Y.dtype == np.float64:
            stacked = Y  # no copy for the large-array fast path; never written to
        else:
            stacked = np.stack(trajectories)
    input_shape = np.shape(Y) if isinstance(Y, np.ndarray) or single else None
    return Demonstrations(trajectories, phases, stacked, input_shape)


def check_recordings(X: Any, name: str = "X", min_length: int = 2) -> tuple[list[np.ndarray], bool]:
    """Validate one recording (``(T,)`` or ``(T, D)``) or a list of them (or an ``(N, T, D)`` array).

    Returns the list of ``(T_i, D)`` float64 recordings and whether a single recording was given.
    """
    items, single = _as_list_of_items(X, name, "recording")
    recordings = [check_trajectory(x, name if single else f"{name}[{i}]", min_length) for i, x in enumerate(items)]
    dims = sorted({r.shape[1] for r in recordings})
    if len(dims) > 1:
        raise ValidationError(f"every recording in {name} must have the same number of dimensions, got {dims}")
    return recordings, single


def check_labels(labels: Any, name: str = "labels", n_steps: int | None = None) -> np.ndarray:
    """Per-step integer state labels as a 1-D intp array (of length ``n_steps`` when given)."""
    array = np.asarray(labels)
    if array.ndim != 1 or array.size == 0:
        raise ValidationError(f"{name} must be a non-empty 1-D array of state labels, got shape {array.shape}")
    if not np.issubdtype(array.dtype, np.integer):
        values = check_finite_array(array, name, ndim=1)
        if np.any(values != np.round(values)):
            raise ValidationError(f"{name} must contain integer state labels, got dtype {array.dtype}")
        array = values.astype(np.intp)
    if n_steps is not None and array.size != n_steps:
        raise ValidationError(f"{name} must have one label per time step ({n_steps}), got {array.size}")
    return array.astype(np.intp, copy=False)


def check_change_points(change_points: Any, n: int, name: str = "change_points") -> np.ndarray:
    """Change points as sorted, distinct integer indices strictly inside ``(0, n)``."""
    cps = np.asarray(change_points)
    if cps.size == 0:
        return np.zeros(0, dtype=np.intp)
    cps = check_finite_array(cps, name, ndim=1)
    if np.any(cps != np.round(cps)):
        raise ValidationError(f"{name} must contain integer indices, got {cps.tolist()[:10]}")
    cps = cps.astype(np.intp)
    if np.any(cps <= 0) or np.any(cps >= n):
        raise ValidationError(f"{name} must lie strictly inside (0, {n}), got values from {cps.min()} to {cps.max()}")
    if np.any(np.diff(cps) <= 0):
        raise ValidationError(f"{name} must be strictly increasing, got {cps.tolist()[:10]}")
    return cps


def check_fitted(estimator: Any, attribute: str) -> None:
    """Raise :class:`~segpromp.exceptions.NotFittedError` unless ``fit`` has set ``attribute``."""
    if not hasattr(estimator, attribute):
        raise NotFittedError(f"this {type(estimator).__name__} is not fitted yet; call fit first")


def check_random_state(seed: Any) -> np.random.RandomState:
    """Turn None, an int or a RandomState into a RandomState (scikit-learn's rule)."""
    try:
        return _sk_check_random_state(seed)
    except ValueError as exc:
        raise ValidationError(f"random_state must be None, an int or a RandomState, got {_describe(seed)}") from exc


def check_dims(dims: Any, n_dims: int, name: str = "dims") -> np.ndarray:
    """Return the selected dimension indices (all when ``dims`` is None), unique and in range."""
    if dims is None:
        return np.arange(n_dims)
    selected = np.atleast_1d(np.asarray(dims))
    if selected.ndim != 1 or selected.size == 0 or not np.issubdtype(selected.dtype, np.integer):
        raise ValidationError(f"{name} must be a non-empty list of integer dimension indices, got {_describe(dims)}")
    if np.any(selected < 0) or np.any(selected >= n_dims):
        raise ValidationError(f"{name} must index dimensions 0..{n_dims - 1}, got {selected.tolist()}")
    if np.unique(selected).size != selected.size:
        raise ValidationError(f"{name} must not repeat a dimension, got {selected.tolist()}")
    return selected.astype(np.intp)


def check_variance(var: Any, n_points: int, n_dims: int, name: str = "var") -> np.ndarray:
    """Return the ``(M*d, M*d)`` covariance of ``M = n_points`` observations of ``d = n_dims`` values.

    ``var`` may be a scalar (same variance everywhere), one value per observation point
    ``(M,)``, one value per observed value ``(M, d)``, a ``(d, d)`` covariance shared by
    all points, an ``(M, d, d)`` covariance per point, or a full ``(M*d, M*d)`` matrix.
    Observations are ordered point-major. Variances must be non-negative and a
    covariance symmetric positive semi-definite.
    """
    size = n_points * n_dims
    v = check_finite_array(var, name, ndim=(0, 1, 2, 3))
    if v.ndim == 0:
        if v < 0:
            raise ValidationError(f"{name} must be non-negative, got {float(v)}")
        return np.eye(size) * float(v)
    if v.ndim == 1 and v.shape == (n_points,):
        diag = np.repeat(v, n_dims)
    elif v.ndim == 1 and v.shape == (size,):
        diag = v
    elif v.ndim == 2 and v.shape == (n_points, n_dims) and not (n_points == n_dims and n_points > 1):
        diag = v.reshape(-1)
    elif v.ndim == 2 and v.shape == (n_dims, n_dims):
        cov = np.kron(np.eye(n_points), v)
        return _check_psd(cov, name)
    elif v.ndim == 2 and v.shape == (size, size):
        return _check_psd(v, name)
    elif v.ndim == 3 and v.shape == (n_points, n_dims, n_dims):
        cov = np.zeros((size, size))
        for m in range(n_points):
            cov[m * n_dims : (m + 1) * n_dims, m * n_dims : (m + 1) * n_dims] = v[m]
        return _check_psd(cov, name)
    else:
        raise ValidationError(
            f"{name} must be a scalar, ({n_points},), ({n_points}, {n_dims}), ({n_dims}, {n_dims}), "
            f"({n_points}, {n_dims}, {n_dims}) or ({size}, {size}), got shape {v.shape}"
        )
    if np.any(diag < 0):
        raise ValidationError(f"{name} must be non-negative, got a minimum of {float(diag.min())}")
    return np.diag(diag)


def _check_psd(cov: np.ndarray, name: str) -> np.ndarray:
    magnitude = float(np.abs(cov).max()) if cov.size else 0.0  # tolerances relative to it: units must not matter
    if magnitude == 0.0:
        return cov
    if not np.allclose(cov, cov.T, rtol=1e-8, atol=1e-12 * magnitude):
        raise ValidationError(f"{name} must be a symmetric covariance matrix")
    cov = 0.5 * (cov + cov.T)
    tolerance = 1e-10 * magnitude
    try:  # a Cholesky factorisation is the cheap proof; the eigenvalues only explain a failure
        np.linalg.cholesky(cov + tolerance * np.eye(cov.shape[0]))
    except np.linalg.LinAlgError:
        smallest = float(np.linalg.eigvalsh(cov)[0])
        raise ValidationError(f"{name} must be positive semi-definite, got an eigenvalue of {smallest}") from None
    return cov
