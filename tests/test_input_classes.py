"""Classes of bad input refused the same way by every public entry point."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import segpromp as sp
from segpromp.exceptions import ValidationError


@pytest.fixture(scope="module")
def fitted() -> sp.ProMP:
    t = np.linspace(0.0, 1.0, 40)
    demos = np.stack([np.column_stack([np.sin(2 * np.pi * t) + 0.1 * i, t * i]) for i in range(5)])
    return sp.ProMP(n_basis=6).fit(demos)


@pytest.fixture(scope="module")
def contextual() -> sp.ContextualProMP:
    t = np.linspace(0.0, 1.0, 30)
    contexts = np.linspace(-1.0, 1.0, 6)
    demos = np.stack([np.sin(2 * np.pi * t + c)[:, None] for c in contexts])
    return sp.ContextualProMP(n_basis=5, random_state=0).fit(demos, contexts)


def _entry_points(fitted: sp.ProMP, contextual: sp.ContextualProMP) -> dict[str, Callable[[np.ndarray], Any]]:
    """Each feeds a complex ``(T, 2)`` array, a row or one entry of it where real numbers are expected."""
    return {
        "ProMP.fit": lambda a: sp.ProMP(n_basis=4).fit(a),
        "ProMP.fit t": lambda a: sp.ProMP(n_basis=4).fit(a.real, t=np.arange(a.shape[0]) + a[:, 0] * 1e-9),
        "ProMP.condition z": lambda a: fitted.condition(a[0, 0], [0.0, 0.0]),
        "ProMP.condition y": lambda a: fitted.condition(0.5, a[0]),
        "ProMP.condition var": lambda a: fitted.condition(0.5, [0.0, 0.0], var=a[0, 0]),
        "ProMP.mean": lambda a: fitted.mean(a[:, 0]),
        "ProMP.log_likelihood": lambda a: fitted.log_likelihood(a),
        "ProMP.with_distribution": lambda a: fitted.with_distribution(fitted.weight_mean_ + a[0, 0], fitted.weight_cov_),
        "ContextualProMP.fit": lambda a: sp.ContextualProMP(n_basis=4).fit(a[None].repeat(3, 0), a[:3, 0]),
        "ContextualProMP.predict": lambda a: contextual.predict(a[0, :1]),
        "OnlineAdapter.update z": lambda a: sp.OnlineAdapter(fitted).update(a[0, 0], [0.0, 0.0]),
        "OnlineAdapter.update y": lambda a: sp.OnlineAdapter(fitted).update(0.5, a[0]),
        "avoid_obstacles": lambda a: sp.avoid_obstacles(fitted, a[0], 0.1),
        "PeakKMeansSegmenter.fit": lambda a: sp.PeakKMeansSegmenter(random_state=0).fit(a),
        "SpectralSegmenter.fit": lambda a: sp.SpectralSegmenter(random_state=0).fit(a),
        "DeepSegmenter.fit": lambda a: sp.DeepSegmenter(epochs=1, random_state=0).fit(a),
        "PrimitiveLibrary.fit": lambda a: sp.PrimitiveLibrary(random_state=0).fit(a),
        "GaussianBasis": lambda a: sp.GaussianBasis(4)(a[:, 0]),
        "paper_basis": lambda a: sp.paper_basis(a[:, 0]),
    }


_ENTRIES = list(_entry_points(None, None))  # type: ignore[arg-type]


@pytest.mark.parametrize("entry", _ENTRIES)
@given(
    real=arrays(np.float64, st.tuples(st.integers(40, 60), st.just(2)), elements=st.floats(0.0, 1.0)),
    imaginary=st.floats(1e-6, 1.0) | st.floats(-1.0, -1e-6),
)
@settings(max_examples=5, deadline=None)
def test_complex_input_is_refused_never_cast(
    fitted: sp.ProMP, contextual: sp.ContextualProMP, entry: str, real: np.ndarray, imaginary: float
) -> None:
    call = _entry_points(fitted, contextual)[entry]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a cast with numpy's ComplexWarning fails the test
        with pytest.raises(ValidationError, match="complex"):
            call(real + 1j * imaginary)
