"""Tests for segpromp.context: GP and linear contextual ProMPs."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor

import segpromp as sp
from segpromp import ContextualProMP, ProMP
from segpromp.exceptions import ValidationError


def _task(n: int, seed: int, n_steps: int = 60) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trajectories that depend non-linearly on a 1-D context (frequency and amplitude)."""
    rng = np.random.RandomState(seed)
    c = rng.uniform(0.0, 1.0, (n, 1))
    z = np.linspace(0.0, 1.0, n_steps)
    clean = np.stack(
        [np.sin(2 * np.pi * z[None] * (0.5 + c)) * (1 + c), np.cos(np.pi * c * z[None])], axis=-1
    )
    noisy = clean * (1 + 0.03 * rng.normal(size=(n, 1, 1))) + 0.02 * rng.normal(size=clean.shape)
    return c, clean, noisy


@pytest.fixture(scope="module")
def task() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return _task(16, 0)


@pytest.fixture(scope="module")
def gp_model(task) -> ContextualProMP:
    c, _, Y = task
    return ContextualProMP(n_basis=8, method="gp", random_state=0).fit(Y, c)


def test_gp_mean_equals_sklearn_on_the_same_weights(task) -> None:
    c, _, Y = task
    cp = ContextualProMP(n_basis=8, n_components=1.0, random_state=0).fit(Y, c)
    weights = cp.promp_.weights_
    cstd = (c - cp.context_mean_) / cp.context_scale_
    query = np.array([0.37])
    expected_scores = []
    for j, gp in enumerate(cp.gps_):
        scores = (weights - weights.mean(axis=0)) @ cp.components_[j] / cp.component_scale_[j]
        ref = GaussianProcessRegressor(kernel=gp.kernel_, optimizer=None).fit(cstd, scores)
        expected_scores.append(ref.predict(((query - cp.context_mean_) / cp.context_scale_)[None])[0])
    expected = weights.mean(axis=0) + (cp.components_.T * cp.component_scale_) @ np.array(expected_scores)
    np.testing.assert_allclose(cp.predict(query).weight_mean_, expected, rtol=1e-8, atol=1e-10)


def test_gp_hyperparameters_maximise_the_marginal_likelihood(gp_model) -> None:
    for gp in gp_model.gps_:
        initial = gp.log_marginal_likelihood(gp.kernel.theta)
        assert gp.log_marginal_likelihood_value_ >= initial - 1e-9


def test_gp_band_widens_far_from_training_contexts(gp_model) -> None:
    inside = gp_model.predict([0.5]).var(sp.phase_grid(50)).mean()
    outside = gp_model.predict([4.0]).var(sp.phase_grid(50)).mean()
    assert outside > 2 * inside


def test_gp_beats_linear_on_a_nonlinear_task(task, gp_model) -> None:
    c, _, Y = task
    linear = ContextualProMP(n_basis=8, method="linear").fit(Y, c)
    c_test, clean_test, _ = _task(10, 1)
    err = {"gp": [], "linear": []}
    for ci, truth in zip(c_test, clean_test):
        err["gp"].append(np.sqrt(np.mean((gp_model.predict(ci).mean(sp.phase_grid(60)) - truth) ** 2)))
        err["linear"].append(np.sqrt(np.mean((linear.predict(ci).mean(sp.phase_grid(60)) - truth) ** 2)))
    assert np.mean(err["gp"]) < 0.5 * np.mean(err["linear"])


def test_prediction_is_a_promp_with_a_valid_covariance(gp_model) -> None:
    p = gp_model.predict(0.2)
    assert isinstance(p, ProMP)
    assert np.all(np.linalg.eigvalsh(p.weight_cov_) > 0)
    np.testing.assert_array_equal(p.noise_var_, gp_model.promp_.noise_var_)
    assert p.sample(3, sp.phase_grid(20), random_state=0, noise=True).shape == (3, 20, 2)


def test_linear_equals_schur_complement(task) -> None:
    c, _, Y = task
    cp = ContextualProMP(n_basis=8, method="linear").fit(Y, c)
    n_w = cp.promp_.weights_.shape[1]
    mu, S = cp.joint_mean_, cp.joint_cov_
    query = np.array([0.8])
    gain = S[:n_w, n_w:] @ np.linalg.inv(S[n_w:, n_w:])
    expected_mean = mu[:n_w] + gain @ (query - mu[n_w:])
    expected_cov = S[:n_w, :n_w] - gain @ S[n_w:, :n_w]
    p = cp.predict(query)
    np.testing.assert_allclose(p.weight_mean_, expected_mean, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(p.weight_cov_, expected_cov, rtol=1e-9, atol=1e-12)
    # the joint covariance: sample scatter shrunk as documented, weight block from the ProMP
    np.testing.assert_allclose(S[:n_w, :n_w], cp.promp_.weight_cov_)
    centred = np.hstack([cp.promp_.weights_, c]) - mu
    np.testing.assert_allclose(S[:n_w, n_w:], centred[:, :n_w].T @ centred[:, n_w:] / (len(c) + 1.0))


def test_fit_is_deterministic_and_does_not_modify_inputs(task) -> None:
    c, _, Y = task
    c0, Y0 = c.copy(), Y.copy()
    a = ContextualProMP(n_basis=6, random_state=3, n_restarts_optimizer=1).fit(Y, c).predict(0.4)
    b = ContextualProMP(n_basis=6, random_state=3, n_restarts_optimizer=1).fit(Y, c).predict(0.4)
    np.testing.assert_array_equal(a.weight_mean_, b.weight_mean_)
    np.testing.assert_array_equal(c, c0)
    np.testing.assert_array_equal(Y, Y0)


def test_two_dimensional_contexts_and_lists_of_demonstrations() -> None:
    rng = np.random.RandomState(0)
    c = rng.uniform(size=(8, 2))
    Y = [np.outer(np.linspace(0, 1, 30 + i), [ci[0], ci[1] ** 2]) for i, ci in enumerate(c)]
    for method in ("gp", "linear"):
        cp = ContextualProMP(n_basis=5, method=method).fit(Y, c)
        assert cp.n_contexts_ == 2 and cp.n_dims_ == 2
        assert cp.predict([0.5, 0.5]).mean(sp.phase_grid(10)).shape == (10, 2)


@pytest.mark.parametrize(
    "kwargs, contexts, match",
    [
        ({"method": "spline"}, None, "method"),
        ({}, np.zeros((3, 1)), "one row per demonstration"),
        ({}, np.full((16, 1), np.nan), "contexts must be finite"),
        ({"n_components": 0.0}, None, "n_components"),
        ({"n_components": "all"}, None, "n_components"),
        ({"n_restarts_optimizer": -1}, None, "n_restarts_optimizer"),
    ],
)
def test_bad_fit_arguments(task, kwargs, contexts, match) -> None:
    c, _, Y = task
    with pytest.raises(ValidationError, match=match):
        ContextualProMP(n_basis=5, **kwargs).fit(Y, c if contexts is None else contexts)


def test_one_demonstration_is_refused() -> None:
    with pytest.raises(ValidationError, match="at least 2 demonstrations"):
        ContextualProMP(n_basis=5).fit(np.zeros((1, 20, 1)), [[0.0]])


def test_identical_demonstrations_are_refused() -> None:
    Y = np.tile(np.linspace(0, 1, 20)[None, :, None], (4, 1, 1))
    with pytest.raises(ValidationError, match="differ"):
        ContextualProMP(n_basis=5).fit(Y, np.arange(4.0))


@pytest.mark.parametrize("context, match", [([0.1, 0.2], "1 value"), ([np.nan], "finite"), ("a", "numeric")])
def test_bad_contexts_at_prediction(gp_model, context, match) -> None:
    with pytest.raises(ValidationError, match=match):
        gp_model.predict(context)


def test_predict_before_fit() -> None:
    with pytest.raises(sp.NotFittedError, match="not fitted"):
        ContextualProMP().predict([0.0])


def test_plot_promp_of_a_prediction(gp_model) -> None:
    from segpromp.plotting import plot_promp

    fig = plot_promp(gp_model.predict([0.3]), z=sp.phase_grid(50), n_samples=3, noise=True)
    axis = fig.axes[0]
    assert len(axis.lines) == 2 + 2 * 3  # one mean per dimension, three samples each
    assert axis.get_legend() is not None


@pytest.mark.parametrize("method", ["gp", "linear"])
def test_save_load_round_trip(tmp_path, task, gp_model, method) -> None:
    c, _, Y = task
    model = gp_model if method == "gp" else ContextualProMP(n_basis=8, method="linear").fit(Y, c)
    loaded = ContextualProMP.load(model.save(tmp_path / "ctx.npz"))
    for query in ([0.1], [0.77], [3.0]):
        np.testing.assert_allclose(loaded.predict(query).weight_mean_, model.predict(query).weight_mean_, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(loaded.predict(query).weight_cov_, model.predict(query).weight_cov_, rtol=1e-12, atol=1e-12)
    assert loaded.get_params() == {**model.get_params(), "random_state": model.random_state}


def test_save_refuses_a_custom_kernel(tmp_path, task) -> None:
    from sklearn.gaussian_process.kernels import RBF

    c, _, Y = task
    model = ContextualProMP(n_basis=5, kernel=RBF(), n_components=2).fit(Y, c)
    with pytest.raises(ValidationError, match="kernel"):
        model.save(tmp_path / "ctx.npz")


def test_load_refuses_other_files(tmp_path, task) -> None:
    from segpromp.exceptions import ModelFileError

    c, _, Y = task
    path = ProMP(n_basis=5).fit(Y).save(tmp_path / "promp.npz")
    with pytest.raises(ModelFileError, match="expected 'ContextualProMP'"):
        ContextualProMP.load(path)
    with pytest.raises(ModelFileError, match="does not exist"):
        ContextualProMP.load(tmp_path / "missing.npz")


def test_load_refuses_a_corrupted_file(tmp_path, gp_model) -> None:
    from segpromp import io
    from segpromp.exceptions import ModelFileError

    params, arrays = io.load_model(gp_model.save(tmp_path / "ctx.npz"), "ContextualProMP")
    arrays["contexts"] = arrays["contexts"][:3]
    io.save_model(tmp_path / "bad.npz", "ContextualProMP", params, arrays)
    with pytest.raises(ModelFileError, match="corrupted"):
        ContextualProMP.load(tmp_path / "bad.npz")
