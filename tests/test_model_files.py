"""Model files: whatever is tampered with, loading refuses it with a ModelFileError and nothing else."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import segpromp as sp
from segpromp import io


def _demos() -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, 30)
    contexts = np.linspace(-1.0, 1.0, 6)
    demos = np.stack([np.column_stack([np.sin(2 * np.pi * t + c), c * t]) for c in contexts])
    return demos, contexts


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("models")
    demos, contexts = _demos()
    return {
        "ProMP": sp.ProMP(n_basis=5).fit(demos).save(folder / "promp.npz"),
        "gp": sp.ContextualProMP(n_basis=5, random_state=0).fit(demos, contexts).save(folder / "gp.npz"),
        "linear": sp.ContextualProMP(n_basis=5, method="linear").fit(demos, contexts).save(folder / "linear.npz"),
    }


def _read(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    return json.loads(str(arrays.pop(io._HEADER_KEY))), arrays


def _write(path: Path, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as handle:
        np.savez(handle, **arrays, **{io._HEADER_KEY: np.array(json.dumps(header))})


def _tamper_array(value: np.ndarray, how: str) -> np.ndarray:
    if how == "drop":
        return value.reshape(-1)[:-1] if value.size > 1 else np.zeros(0)
    if how == "widen":
        return np.concatenate([np.atleast_2d(value), np.atleast_2d(value)[:, :1]], axis=1)
    if how == "negate":
        return -value
    if how == "nan":
        broken = value.astype(float).copy()
        broken.reshape(-1)[0] = np.nan
        return broken
    if how == "zero":
        return np.zeros_like(value, dtype=float)
    return np.asarray(0.5)  # a scalar where an array was


# arrays whose values may be any finite numbers of the right shape
_ANY_FINITE_VALUES = {"weight_mean", "weights", "contexts", "components", "thetas"}

_PARAM_TAMPERING = [
    ("params", [1, 2]),
    ("params", "n_basis=5"),
    ("kernel", "rbf"),
    ("n_basis", "five"),
    ("n_basis", -3),
    ("n_basis", 10**7),
    ("width", -1.0),
    ("reg", -1.0),
    ("normalized", "yes"),
    ("no_such_parameter", 1),
    ("method", "spline"),
]


@given(
    kind=st.sampled_from(["ProMP", "gp", "linear"]),
    array=st.sampled_from(
        ["weight_mean", "weight_cov", "noise_var", "weights", "n_demos", "contexts", "components", "component_scale", "thetas"]
    ),
    how=st.sampled_from(["drop", "widen", "negate", "nan", "zero", "scalar"]),
)
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_tampered_arrays_are_refused(saved: dict[str, Path], tmp_path_factory, kind: str, array: str, how: str) -> None:
    header, arrays = _read(saved[kind])
    if array not in arrays:
        return
    if how in ("negate", "zero") and (array in _ANY_FINITE_VALUES or (array == "weight_cov" and how == "zero")):
        return  # still a model fit could have produced (a zero covariance is a degenerate but valid one)
    if (kind, array, how) == ("linear", "contexts", "widen"):
        return  # a linear model of two (equal) context variables: nothing else in the file contradicts it
    arrays[array] = _tamper_array(arrays[array], how)
    path = tmp_path_factory.mktemp("tampered") / "model.npz"
    _write(path, header, arrays)
    loader = sp.ProMP if kind == "ProMP" else sp.ContextualProMP
    with pytest.raises(sp.ModelFileError, match="corrupted"):
        loader.load(path)


@pytest.mark.parametrize("kind", ["ProMP", "gp"])
@pytest.mark.parametrize(("key", "value"), _PARAM_TAMPERING)
def test_tampered_params_are_refused(saved: dict[str, Path], tmp_path, kind: str, key: str, value: Any) -> None:
    header, arrays = _read(saved[kind])
    if key == "params":
        header["params"] = value
    else:
        header["params"][key] = value
    if kind == "ProMP" and key == "method":
        return  # not a ProMP parameter: covered by no_such_parameter
    path = tmp_path / "model.npz"
    _write(path, header, arrays)
    loader = sp.ProMP if kind == "ProMP" else sp.ContextualProMP
    with pytest.raises(sp.ModelFileError):
        loader.load(path)


def test_a_negative_definite_covariance_is_named(saved: dict[str, Path], tmp_path) -> None:
    header, arrays = _read(saved["ProMP"])
    arrays["weight_cov"] = -arrays["weight_cov"]
    _write(tmp_path / "m.npz", header, arrays)
    with pytest.raises(sp.ModelFileError, match="weight_cov must be positive semi-definite"):
        sp.ProMP.load(tmp_path / "m.npz")


@given(
    n_basis=st.sampled_from([int, np.int64, np.int32, np.uint16]).map(lambda kind: kind(6)),
    width=st.sampled_from([None, 0.1, np.float32(0.1), np.float64(0.2)]),
    reg=st.sampled_from([1e-6, np.float32(1e-6)]),
    normalized=st.sampled_from([True, np.bool_(False)]),
)
@settings(max_examples=20, deadline=None)
def test_numpy_scalar_hyperparameters_save_and_load(n_basis: Any, width: Any, reg: Any, normalized: Any) -> None:
    import tempfile

    demos, contexts = _demos()
    with tempfile.TemporaryDirectory() as folder:
        for model in (
            sp.ProMP(n_basis, width=width, reg=reg, normalized=normalized).fit(demos),
            sp.ContextualProMP(n_basis, width=width, reg=reg, normalized=normalized, method="linear").fit(demos, contexts),
        ):
            path = model.save(f"{folder}/model.npz")
            loaded = type(model).load(path)
            assert loaded.get_params()["n_basis"] == int(n_basis)
            z = sp.phase_grid(7)
            given_model = model if isinstance(model, sp.ProMP) else model.predict([0.2])
            reloaded = loaded if isinstance(loaded, sp.ProMP) else loaded.predict([0.2])
            np.testing.assert_allclose(reloaded.mean(z), given_model.mean(z), rtol=1e-6)
