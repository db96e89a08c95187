"""Basis functions: the paper's Algorithm 1 exactly, and the normalised Gaussian basis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

import segpromp as sp


@pytest.mark.parametrize("n_basis", [1, 3, 10, 25])
def test_paper_basis_equals_scipy_multivariate_normal(n_basis: int) -> None:
    t = np.linspace(0.0, 4.0 * np.pi, 1000)
    width = (t.max() - t.min()) / n_basis
    centers = np.linspace(t.min(), t.max(), n_basis)
    expected = np.column_stack([multivariate_normal.pdf(t, mean=c, cov=width) for c in centers])
    np.testing.assert_allclose(sp.paper_basis(t, n_basis=n_basis), expected, rtol=1e-10, atol=1e-12)


def test_paper_basis_rejects_bad_input() -> None:
    with pytest.raises(sp.ValidationError, match="n_basis"):
        sp.paper_basis(np.arange(5.0), n_basis=0)
    with pytest.raises(sp.ValidationError, match="finite"):
        sp.paper_basis([0.0, np.nan, 1.0])
    with pytest.raises(sp.ValidationError, match="interval"):
        sp.paper_basis([1.0, 1.0])


@given(st.integers(1, 30), st.integers(2, 200))
def test_normalized_basis_is_partition_of_unity(n_basis: int, n_steps: int) -> None:
    values = sp.GaussianBasis(n_basis)(sp.phase_grid(n_steps))
    assert values.shape == (n_steps, n_basis)
    np.testing.assert_allclose(values.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(values >= 0)


@pytest.mark.parametrize("normalized", [True, False])
def test_derivative_matches_finite_differences(normalized: bool) -> None:
    basis = sp.GaussianBasis(7, normalized=normalized)
    z = np.linspace(0.01, 0.99, 50)
    step = 1e-6
    numeric = (basis(z + step) - basis(z - step)) / (2 * step)
    np.testing.assert_allclose(basis.derivative(z), numeric, rtol=1e-5, atol=1e-6)


def test_unnormalized_basis_formula_and_default_width() -> None:
    basis = sp.GaussianBasis(4, normalized=False)
    assert basis.width == pytest.approx(0.25)
    z = np.array([0.2, 0.7])
    expected = np.exp(-0.5 * ((z[:, None] - np.linspace(0, 1, 4)[None]) / 0.25) ** 2)
    np.testing.assert_allclose(basis(z), expected)


def test_narrow_basis_stays_finite() -> None:
    values = sp.GaussianBasis(5, width=1e-4)(np.linspace(0, 1, 101))
    assert np.all(np.isfinite(values))


def test_basis_rejects_bad_arguments() -> None:
    with pytest.raises(sp.ValidationError, match="n_basis"):
        sp.GaussianBasis(0)
    with pytest.raises(sp.ValidationError, match="width"):
        sp.GaussianBasis(5, width=-1.0)
    with pytest.raises(sp.ValidationError, match=r"\[0, 1\]"):
        sp.GaussianBasis(5)(np.array([0.5, 1.2]))
