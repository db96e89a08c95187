"""Unit quaternions in the tangent space at their mean: log map, exp map, sign flips.

Quaternions are not a vector space: averaging them as 4-vectors leaves the unit sphere, and
``q`` and ``-q`` are the same rotation. A primitive therefore models the rotation vector
``v = log(q̄⁻¹ q)`` (axis times angle, in radians) relative to the mean rotation ``q̄``
(Markley's average, :meth:`scipy.spatial.transform.Rotation.mean`), and maps back with
``q = q̄ exp(v)``. The log map identifies ``q`` with ``-q``, so sign flips in a recording are
resolved before anything is fitted; rotations within ``π`` of the mean are represented
without a seam.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ._validation import check_dims
from .exceptions import ValidationError

__all__ = ["ORDERS", "QuaternionChart"]

ORDERS = ("xyzw", "wxyz")


def _xyzw(quaternions: np.ndarray, order: str) -> np.ndarray:
    return quaternions if order == "xyzw" else quaternions[..., [1, 2, 3, 0]]


def _from_xyzw(quaternions: np.ndarray, order: str) -> np.ndarray:
    return quaternions if order == "xyzw" else quaternions[..., [3, 0, 1, 2]]


class QuaternionChart:
    """Tangent-space coordinates of the rotations in four columns of a trajectory.

    Parameters
    ----------
    dims : sequence of 4 int
        The columns holding the quaternion, in ``order``.
    order : {"xyzw", "wxyz"}
        Component order of the quaternion columns.
    mean : ndarray of shape (4,)
        The tangent point ``q̄`` in ``xyzw`` order.

    A trajectory ``(T, D)`` maps to ``(T, D - 1)``: the other columns in their order, then
    the rotation vector (3 columns).
    """

    def __init__(self, dims: Any, order: str, mean: np.ndarray) -> None:
        self.dims = [int(d) for d in dims]
        self.order = order
        self.mean = Rotation.from_quat(mean)
        self.mean_quat = np.asarray(mean, dtype=float) / np.linalg.norm(mean)

    @classmethod
    def fit(cls, trajectories: list[np.ndarray], dims: Any, order: str = "xyzw") -> "QuaternionChart":
        """The chart at the mean rotation of every quaternion in ``trajectories``."""
        n_dims = trajectories[0].shape[1]
        columns = check_quaternion_dims(dims, n_dims, order)
        quats = np.concatenate([_xyzw(y[:, columns], order) for y in trajectories])
        norms = np.linalg.norm(quats, axis=1)
        if np.any(norms < 1e-6):
            raise ValidationError(f"the quaternion columns {columns} must hold non-zero quaternions; a row has norm {norms.min():.3g}")
        mean = Rotation.from_quat(quats).mean().as_quat()
        # the sign the demonstrations use most, so generated quaternions look like theirs
        return cls(columns, order, mean if np.sum(np.sign(quats @ mean)) >= 0 else -mean)

    def others(self, n_dims: int) -> list[int]:
        """The columns that are not quaternion components."""
        return [d for d in range(n_dims) if d not in self.dims]

    def to_tangent(self, y: np.ndarray) -> np.ndarray:
        """``(T, D)`` with quaternion columns → ``(T, D - 1)`` with the rotation vector last."""
        rotations = Rotation.from_quat(_xyzw(y[:, self.dims], self.order))
        rotvec = (self.mean.inv() * rotations).as_rotvec()
        return np.hstack([y[:, self.others(y.shape[1])], rotvec])

    def from_tangent(self, v: np.ndarray) -> np.ndarray:
        """``(T, D - 1)`` → ``(T, D)`` with unit quaternions, sign-continuous and in the mean's hemisphere."""
        n_dims = v.shape[1] + 1
        quats = (self.mean * Rotation.from_rotvec(v[:, -3:])).as_quat()
        quats *= np.where(quats @ self.mean_quat < 0.0, -1.0, 1.0)[:, None]
        out = np.empty((v.shape[0], n_dims))
        out[:, self.others(n_dims)] = v[:, :-3]
        out[:, self.dims] = _from_xyzw(quats, self.order)
        return out

    def std_from_tangent(self, v: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """Standard deviations ``(T, D)`` of the mapped trajectory, to first order.

        ``cov`` is the per-step covariance ``(T, D-1, D-1)`` of ``v``; the quaternion columns
        get ``sqrt(diag(J Σ_v Jᵀ))`` with ``J`` the Jacobian of the exp map (central differences).
        """
        n_dims = v.shape[1] + 1
        step = 1e-6
        jacobian = np.empty((v.shape[0], 4, 3))
        for axis in range(3):
            offset = np.zeros(v.shape[1])
            offset[v.shape[1] - 3 + axis] = step
            plus, minus = self.from_tangent(v + offset)[:, self.dims], self.from_tangent(v - offset)[:, self.dims]
            jacobian[:, :, axis] = (plus - minus) / (2.0 * step)
        rot_cov = cov[:, -3:, -3:]
        quat_var = np.einsum("tia,tab,tib->ti", jacobian, rot_cov, jacobian)
        out = np.empty((v.shape[0], n_dims))
        out[:, self.others(n_dims)] = np.sqrt(np.maximum(np.einsum("tii->ti", cov)[:, :-3], 0.0))
        out[:, self.dims] = np.sqrt(np.maximum(quat_var, 0.0))
        return out


def check_quaternion_dims(dims: Any, n_dims: int, order: str) -> list[int]:
    """Four distinct column indices within ``n_dims`` columns, and a known component order."""
    if order not in ORDERS:
        raise ValidationError(f"quaternion_order must be one of {ORDERS}, got {order!r}")
    try:
        columns = check_dims(dims, n_dims, "quaternion_dims")
    except TypeError:
        raise ValidationError(f"quaternion_dims must be 4 column indices, got {dims!r}") from None
    if columns.size != 4:
        raise ValidationError(f"quaternion_dims must be 4 distinct column indices, got {dims!r}")
    return columns.tolist()
