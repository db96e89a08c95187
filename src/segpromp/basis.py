"""Gaussian basis functions on phase, the paper's exact Algorithm 1 basis, and the periodic von Mises basis."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validation import check_finite_array, check_int, check_phase, check_real, phase_grid
from .exceptions import ValidationError

__all__ = ["GaussianBasis", "VonMisesBasis", "paper_basis", "phase_grid"]


def paper_basis(t: Any, n_basis: int = 10) -> np.ndarray:
    """The paper's Algorithm 1 basis matrix, exactly.

    Column ``k`` is ``scipy.stats.multivariate_normal.pdf(t, mean=c_k, cov=width)`` with
    centres ``c = linspace(min t, max t, n_basis)`` and ``width = (max t - min t) / n_basis``
    (the width is used as the variance, as in the paper). The columns are not normalised.

    Parameters
    ----------
    t : array-like of shape (T,)
        Time stamps (need not be sorted).
    n_basis : int
        Number of basis functions.

    Returns
    -------
    ndarray of shape (T, n_basis)
    """
    n_basis = check_int(n_basis, "n_basis", minimum=1)
    times = check_finite_array(t, "t", ndim=1)
    if times.size < 2 or times.max() == times.min():
        raise ValidationError(f"t must span a non-empty interval, got {times.size} value(s) from {times.min() if times.size else None}")
    span = times.max() - times.min()
    centers = np.linspace(times.min(), times.max(), n_basis)
    width = span / n_basis
    diff = times[:, None] - centers[None, :]
    return np.exp(-0.5 * diff**2 / width) / np.sqrt(2.0 * np.pi * width)


# Phases lie in [0, 1], so (z - c) / width stays below 1e150 and its square finite.
_NARROWEST = 1e-150


class GaussianBasis:
    """Gaussian basis functions on phase ``z ∈ [0, 1]``.

    ``b_k(z) = exp(-(z - c_k)² / (2 h²))`` with centres ``c_k`` evenly spaced over
    ``[0, 1]`` and standard deviation ``h``. When ``normalized`` (the default, as in
    Paraschos et al. 2013) each row is divided by its sum, ``φ_k(z) = b_k(z) / Σ_j b_j(z)``,
    so the basis is a partition of unity and edges are not under-weighted.

    Parameters
    ----------
    n_basis : int
        Number of basis functions ``K``.
    width : float, optional
        Standard deviation ``h`` in phase units. Default ``1 / n_basis``: the span of
        the phase divided by the number of bases, as in the paper.
    normalized : bool
        Normalise each row to sum to one.
    """

    def __init__(self, n_basis: int = 20, width: float | None = None, normalized: bool = True) -> None:
        self.n_basis = check_int(n_basis, "n_basis", minimum=1)
        self.width = 1.0 / self.n_basis if width is None else check_real(width, "width", minimum=0.0, strict=True)
        if self.width < _NARROWEST:
            raise ValidationError(
                f"width must be at least {_NARROWEST:g} (narrower, (z - c)² / width² overflows float64), got {self.width:g}"
            )
        self.normalized = bool(normalized)
        self.centers = np.linspace(0.0, 1.0, self.n_basis) if self.n_basis > 1 else np.array([0.5])

    def __repr__(self) -> str:
        return f"GaussianBasis(n_basis={self.n_basis}, width={self.width!r}, normalized={self.normalized})"

    def _unnormalized(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        diff = z[:, None] - self.centers[None, :]
        # Shifting the exponent by its row maximum leaves the normalised basis unchanged
        # and keeps it finite for very narrow widths.
        exponent = -0.5 * (diff / self.width) ** 2
        if self.normalized:
            exponent = exponent - exponent.max(axis=1, keepdims=True)
        return np.exp(exponent), diff

    def __call__(self, z: Any) -> np.ndarray:
        """Evaluate the basis at phases ``z`` (a phase or an array; ``phase_grid(n)`` for n steps); returns ``(T, K)``."""
        phases = check_phase(z)
        values, _ = self._unnormalized(phases)
        if self.normalized:
            values /= values.sum(axis=1, keepdims=True)
        return values

    def derivative(self, z: Any) -> np.ndarray:
        """Derivative of the basis with respect to the phase, ``dφ/dz``; returns ``(T, K)``."""
        phases = check_phase(z)
        values, diff = self._unnormalized(phases)
        d_values = -diff / self.width**2 * values
        if not self.normalized:
            return d_values
        total = values.sum(axis=1, keepdims=True)
        d_total = d_values.sum(axis=1, keepdims=True)
        return d_values / total - values * d_total / total**2


class VonMisesBasis:
    """Periodic von Mises basis functions on an oscillation phase ``θ`` (radians), for rhythmic ProMPs.

    ``b_k(θ) = exp((cos(θ - c_k) - 1) / h)`` with centres ``c_k = 2πk / K``, normalised so the
    rows sum to one (Paraschos et al. 2013, rhythmic movements). The basis is periodic:
    ``φ(θ + 2π) = φ(θ)``, and ``θ`` may be any real number (it is the unwrapped phase of the
    oscillation).

    Parameters
    ----------
    n_basis : int
        Number of basis functions ``K`` over one cycle.
    width : float, optional
        ``h``, the inverse concentration. Default ``(2π / K)²``: a spread of one centre spacing,
        as for :class:`GaussianBasis`.
    """

    def __init__(self, n_basis: int = 10, width: float | None = None) -> None:
        self.n_basis = check_int(n_basis, "n_basis", minimum=1)
        spacing = 2.0 * np.pi / self.n_basis
        self.width = spacing**2 if width is None else check_real(width, "width", minimum=_NARROWEST)
        self.centers = spacing * np.arange(self.n_basis)

    def __repr__(self) -> str:
        return f"VonMisesBasis(n_basis={self.n_basis}, width={self.width!r})"

    def _values(self, theta: Any) -> tuple[np.ndarray, np.ndarray]:
        angles = check_finite_array(theta, "theta", ndim=(0, 1)).reshape(-1)
        diff = angles[:, None] - self.centers[None, :]
        exponent = (np.cos(diff) - 1.0) / self.width
        return np.exp(exponent - exponent.max(axis=1, keepdims=True)), diff

    def __call__(self, theta: Any) -> np.ndarray:
        """Evaluate the basis at phases ``theta`` (radians); returns ``(T, K)``."""
        values, _ = self._values(theta)
        return values / values.sum(axis=1, keepdims=True)

    def derivative(self, theta: Any) -> np.ndarray:
        """Derivative of the normalised basis with respect to ``θ``; returns ``(T, K)``."""
        values, diff = self._values(theta)
        d_values = -np.sin(diff) / self.width * values
        total = values.sum(axis=1, keepdims=True)
        return d_values / total - values * d_values.sum(axis=1, keepdims=True) / total**2
