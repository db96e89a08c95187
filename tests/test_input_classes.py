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


_JUNK = st.sampled_from(
    ["yes", "", -1, 0, -1.5, 1e-200, 1e300, 10**7, float("nan"), float("inf"), 1 + 2j, [1, 2], {"a": 1}, True, np.int64(-3)]
)


def _estimators() -> dict[str, tuple[Callable[..., Any], Callable[[Any], Any]]]:
    """Each: (the class, how to fit an instance on small data)."""
    t = np.linspace(0.0, 1.0, 40)
    demos = np.stack([np.column_stack([np.sin(2 * np.pi * t + p), t * p]) for p in np.linspace(0, 1, 5)])
    contexts = np.linspace(0.0, 1.0, 5)
    x = np.concatenate([np.sin(np.arange(150) / 5.0), 2.0 + np.sin(np.arange(150) / 2.0)])
    return {
        "ProMP": (sp.ProMP, lambda m: m.fit(demos)),
        "ContextualProMP": (sp.ContextualProMP, lambda m: m.fit(demos, contexts)),
        "PrimitiveLibrary": (sp.PrimitiveLibrary, lambda m: m.fit(x)),
        "PeakKMeansSegmenter": (sp.PeakKMeansSegmenter, lambda m: m.fit(x)),
        "SpectralSegmenter": (sp.SpectralSegmenter, lambda m: m.fit(x)),
    }


@pytest.mark.parametrize("estimator", list(_estimators()))
@given(data=st.data())
@settings(max_examples=40, deadline=None)
def test_a_bad_hyperparameter_gives_a_validation_error_and_nothing_else(estimator: str, data: st.DataObject) -> None:
    """Whatever value a hyperparameter is given, fit either works or refuses it with a ValidationError."""
    cls, fit = _estimators()[estimator]
    names = sorted(name for name in cls().get_params() if name not in ("segmenter", "kernel", "random_state"))
    name = data.draw(st.sampled_from(names), label="parameter")
    value = data.draw(_JUNK, label="value")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fit(cls(**{name: value}))
        except ValidationError:
            pass


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: sp.ProMP(n_basis=41), "at most the number of steps"),
        (lambda: sp.ProMP(n_basis=40, width=1e-200), "width must be at least"),
        (lambda: sp.ProMP(n_basis=5, reg=-1), "reg must be >= 0"),
        (lambda: sp.ContextualProMP(n_basis=100_000), "at most the number of steps"),
    ],
)
def test_sizes_and_values_out_of_bounds_are_named(make: Callable[[], Any], match: str) -> None:
    t = np.linspace(0.0, 1.0, 40)
    demos = np.stack([np.sin(2 * np.pi * t + p)[:, None] for p in np.linspace(0, 1, 5)])
    model = make()
    with pytest.raises(ValidationError, match=match):
        model.fit(demos, np.linspace(0, 1, 5)) if isinstance(model, sp.ContextualProMP) else model.fit(demos)


def test_more_weights_than_a_covariance_can_hold_are_refused() -> None:
    demos = np.zeros((2, 6000, 2)) + np.linspace(0, 1, 6000)[None, :, None]
    with pytest.raises(ValidationError, match="at most 10000"):
        sp.ProMP(n_basis=5001).fit(demos)


@pytest.mark.parametrize(
    ("params", "match"),
    [({"reg": -1}, "reg must be >= 0"), ({"refine": "yes"}, "refine must be True or False"), ({"n_basis": 10_000}, "n_basis must be <= 300")],
)
def test_primitive_library_refuses_bad_values(params: dict[str, Any], match: str) -> None:
    x = np.concatenate([np.sin(np.arange(150) / 5.0), 2.0 + np.sin(np.arange(150) / 2.0)])
    with pytest.raises(ValidationError, match=match):
        sp.PrimitiveLibrary(**params).fit(x)


@pytest.mark.parametrize(
    "call",
    [
        lambda: sp.ProMP().mean(),
        lambda: sp.ProMP().condition(0.5, [0.0]),
        lambda: sp.ProMP().save("never.npz"),
        lambda: sp.ContextualProMP().predict([0.0]),
        lambda: sp.ContextualProMP().save("never.npz"),
        lambda: sp.PrimitiveLibrary().reconstruct(),
        lambda: sp.OnlineAdapter(sp.ProMP()),
        lambda: sp.avoid_obstacles(sp.ProMP(), [0.0], 0.1),
    ],
)
def test_every_unfitted_estimator_raises_the_same_error(call: Callable[[], Any], tmp_path, monkeypatch) -> None:
    from sklearn.exceptions import NotFittedError as SklearnNotFittedError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(sp.NotFittedError, match="not fitted yet") as caught:
        call()
    assert isinstance(caught.value, SklearnNotFittedError) and isinstance(caught.value, sp.SegprompError)
    assert not list(tmp_path.iterdir())
