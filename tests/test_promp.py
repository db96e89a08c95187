"""ProMP: the written formulas, distributional properties, shapes, files and bad input."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

import segpromp as sp


def make_demos(n_demos: int = 12, n_steps: int = 60, n_dims: int = 2, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = np.linspace(0, 1, n_steps)
    amp = rng.normal(1.0, 0.3, (n_demos, 1, n_dims))
    off = rng.normal(0.0, 0.2, (n_demos, 1, n_dims))
    clean = amp * np.sin(2 * np.pi * z[None, :, None] * np.arange(1, n_dims + 1)) + off
    return clean + rng.normal(0, 0.02, clean.shape)


def block_basis(model: sp.ProMP, z: np.ndarray, derivative: bool = False) -> np.ndarray:
    """The dense (T*D, D*K) matrix the implementation never builds, dimension-major rows."""
    phi = model.basis_.derivative(z) if derivative else model.basis_(z)
    return np.kron(np.eye(model.n_dims_), phi)


@pytest.fixture(scope="module")
def model() -> sp.ProMP:
    return sp.ProMP(n_basis=8).fit(make_demos())


def test_fitted_attributes_and_shapes(model: sp.ProMP) -> None:
    assert model.n_dims_ == 2 and model.n_demos_ == 12
    assert model.weights_.shape == (12, 16)
    assert model.weight_mean_.shape == (16,)
    assert model.weight_cov_.shape == (16, 16)
    assert model.noise_var_.shape == (2,) and np.all(model.noise_var_ > 0)
    np.testing.assert_array_equal(model.weight_cov_, model.weight_cov_.T)
    assert np.linalg.eigvalsh(model.weight_cov_).min() > 0


def test_weights_are_pseudoinverse_least_squares_dimension_major() -> None:
    Y = make_demos(n_demos=3)
    model = sp.ProMP(n_basis=6, reg=0.0).fit(Y)
    phi = model.basis_(sp.phase_grid(Y.shape[1]))
    for i in range(3):
        expected = np.concatenate([np.linalg.pinv(phi) @ Y[i, :, d] for d in range(2)])
        np.testing.assert_allclose(model.weights_[i], expected, rtol=1e-8, atol=1e-10)


def test_ridge_is_relative_to_gram_trace() -> None:
    Y = make_demos(n_demos=2)
    model = sp.ProMP(n_basis=6, reg=0.1).fit(Y)
    phi = model.basis_(sp.phase_grid(Y.shape[1]))
    gram = phi.T @ phi
    lam = 0.1 * np.trace(gram) / 6
    expected = np.linalg.solve(gram + lam * np.eye(6), phi.T @ Y[0, :, 0])
    np.testing.assert_allclose(model.weights_[0, :6], expected, rtol=1e-10)


def test_covariance_is_the_documented_shrinkage_estimate(model: sp.ProMP) -> None:
    Y = make_demos()
    W = model.weights_
    centered = W - W.mean(axis=0)
    signal_var = Y.reshape(-1, 2).var(axis=0)
    prior = np.diag(np.repeat(0.01 * signal_var, 8))
    expected = (centered.T @ centered + 1.0 * prior) / (12 + 1.0)
    np.testing.assert_allclose(model.weight_cov_, expected, rtol=1e-10, atol=1e-14)


def test_noise_variance_is_residual_variance(model: sp.ProMP) -> None:
    Y = make_demos()
    residual = Y - model.reconstruct(Y)
    expected = (residual**2).sum(axis=(0, 1)) / (12 * 60 - 12 * 8)
    np.testing.assert_allclose(model.noise_var_, expected, rtol=1e-6)


def test_single_demonstration_gives_positive_definite_covariance() -> None:
    model = sp.ProMP(n_basis=10).fit(make_demos(n_demos=1)[0])
    assert np.linalg.eigvalsh(model.weight_cov_).min() > 0
    assert np.all(np.isfinite(model.log_likelihood(make_demos(n_demos=1)[0])))


def test_covariance_converges_to_sample_covariance() -> None:
    Y = make_demos(n_demos=3000, n_steps=30, n_dims=1, seed=2)
    model = sp.ProMP(n_basis=4).fit(Y)
    sample = np.cov(model.weights_, rowvar=False, bias=True)
    np.testing.assert_allclose(model.weight_cov_, sample, rtol=2e-3, atol=1e-6)


def test_mean_var_cov_match_dense_formulas(model: sp.ProMP) -> None:
    z = np.linspace(0, 1, 25)
    A = block_basis(model, z)
    mean = (A @ model.weight_mean_).reshape(2, 25).T
    dense = A @ model.weight_cov_ @ A.T
    np.testing.assert_allclose(model.mean(z), mean, atol=1e-12)
    np.testing.assert_allclose(model.var(z), np.diag(dense).reshape(2, 25).T, rtol=1e-10, atol=1e-14)
    cross = np.array([[dense[d * 25 + t, e * 25 + t] for e in range(2)] for t in range(25) for d in range(2)]).reshape(25, 2, 2)
    np.testing.assert_allclose(model.cov(z), cross, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(model.var(z, noise=True), model.var(z) + model.noise_var_)
    np.testing.assert_allclose(np.einsum("tdd->td", model.cov(z, noise=True)), model.var(z, noise=True))


def test_phase_grid_gives_evenly_spaced_steps(model: sp.ProMP) -> None:
    np.testing.assert_array_equal(model.mean(sp.phase_grid(11)), model.mean(np.linspace(0, 1, 11)))
    np.testing.assert_array_equal(model.mean(), model.mean(sp.phase_grid(100)))


_SCALAR_TYPES = [int, float, np.int64, np.int32, np.float64, np.float32]


@given(st.sampled_from([0.0, 0.25, 0.5, 1.0]), st.sampled_from(_SCALAR_TYPES))
@settings(max_examples=40, deadline=None)
def test_a_scalar_is_a_phase_wherever_a_phase_is_accepted(model: sp.ProMP, value: float, kind: type) -> None:
    if kind in (int, np.int64, np.int32) and value not in (0.0, 1.0):
        value = round(value)
    z = kind(value)
    as_array = np.array([float(value)])
    np.testing.assert_array_equal(model.mean(z), model.mean(as_array))
    np.testing.assert_array_equal(model.var(z), model.var(as_array))
    np.testing.assert_array_equal(model.cov(z), model.cov(as_array))
    np.testing.assert_array_equal(model.basis_(z), model.basis_(as_array))
    np.testing.assert_array_equal(model.basis_.derivative(z), model.basis_.derivative(as_array))
    conditioned = model.condition(z, [1.0, -1.0], var=1e-6)
    np.testing.assert_allclose(conditioned.mean(as_array)[0], [1.0, -1.0], atol=1e-3)
    np.testing.assert_array_equal(conditioned.weight_mean_, model.condition(as_array, [1.0, -1.0], var=1e-6).weight_mean_)


@given(st.integers(2, 10_000), st.sampled_from([int, np.int64]))
@settings(max_examples=20, deadline=None)
def test_a_step_count_where_a_phase_is_expected_is_refused_with_the_spelling(model: sp.ProMP, n: int, kind: type) -> None:
    for query in (model.mean, model.var, model.basis_, lambda z: model.condition(z, [0.0, 0.0])):
        with pytest.raises(sp.ValidationError, match=rf"phase_grid\({n}\)"):
            query(kind(n))


def test_sample_statistics_match_analytic_distribution(model: sp.ProMP) -> None:
    n = 40_000
    z = np.linspace(0, 1, 15)
    samples = model.sample(n, z, random_state=0, noise=True)
    assert samples.shape == (n, 15, 2)
    var = model.var(z, noise=True)
    # mean within 5 standard errors, variance within 5 standard errors of a Gaussian variance
    assert np.all(np.abs(samples.mean(axis=0) - model.mean(z)) < 5 * np.sqrt(var / n))
    assert np.all(np.abs(samples.var(axis=0) - var) < 5 * var * np.sqrt(2.0 / n))
    np.testing.assert_array_equal(model.sample(3, z, random_state=4), model.sample(3, z, random_state=4))


def test_condition_equals_gaussian_conditioning_formula(model: sp.ProMP) -> None:
    z_via = np.array([0.2, 0.75])
    y_via = np.array([[0.5, -0.3], [1.0, 0.2]])
    obs_cov = np.diag([0.01, 0.02, 0.03, 0.04])
    posterior = model.condition(z_via, y_via, var=obs_cov)
    # dense Ψ with point-major rows
    phi = model.basis_(z_via)
    Psi = np.zeros((4, 16))
    for m in range(2):
        for d in range(2):
            Psi[m * 2 + d, d * 8 : (d + 1) * 8] = phi[m]
    S, mu = model.weight_cov_, model.weight_mean_
    gain = S @ Psi.T @ np.linalg.inv(obs_cov + Psi @ S @ Psi.T)
    np.testing.assert_allclose(posterior.weight_mean_, mu + gain @ (y_via.reshape(-1) - Psi @ mu), atol=1e-10)
    np.testing.assert_allclose(posterior.weight_cov_, S - gain @ Psi @ S, atol=1e-12)
    assert posterior is not model and model.weight_mean_ is not posterior.weight_mean_


def test_condition_on_velocity_and_subset_of_dims(model: sp.ProMP) -> None:
    posterior = model.condition(0.4, [2.0], var=0.0, dims=[1], derivative=1)
    step = 1e-6
    slope = (posterior.mean(np.array([0.4 + step])) - posterior.mean(np.array([0.4 - step]))) / (2 * step)
    assert slope[0, 1] == pytest.approx(2.0, abs=1e-4)
    dphi = model.basis_.derivative(np.array([0.4]))
    Psi = np.zeros((1, 16))
    Psi[0, 8:] = dphi[0]
    S, mu = model.weight_cov_, model.weight_mean_
    gain = S @ Psi.T / (Psi @ S @ Psi.T)
    np.testing.assert_allclose(posterior.weight_mean_, mu + gain @ (np.array([2.0]) - Psi @ mu), atol=1e-9)


@given(
    z=st.floats(0.0, 1.0),
    y=st.floats(-3.0, 3.0),
    via_var=st.one_of(st.just(0.0), st.floats(1e-4, 1.0)),
)
def test_conditioning_reaches_via_point_with_stated_variance(z: float, y: float, via_var: float) -> None:
    model = sp.ProMP(n_basis=8).fit(make_demos(n_dims=1))
    prior_mean = model.mean(np.array([z]))[0, 0]
    prior_var = model.var(np.array([z]))[0, 0]
    posterior = model.condition(z, [y], var=via_var)
    # 1-D Gaussian product: the posterior at the via-point combines prior and via-point precisions
    expected_var = prior_var * via_var / (prior_var + via_var)
    expected_mean = prior_mean + prior_var / (prior_var + via_var) * (y - prior_mean)
    assert posterior.var(np.array([z]))[0, 0] == pytest.approx(expected_var, rel=1e-6, abs=1e-9)
    assert posterior.mean(np.array([z]))[0, 0] == pytest.approx(expected_mean, rel=1e-6, abs=1e-6)


@given(z1=st.floats(0.0, 0.45), z2=st.floats(0.55, 1.0), y1=st.floats(-2, 2), y2=st.floats(-2, 2), v=st.floats(1e-3, 0.5))
def test_conditioning_twice_equals_conditioning_once_on_both(z1: float, z2: float, y1: float, y2: float, v: float) -> None:
    model = sp.ProMP(n_basis=8).fit(make_demos(n_dims=1))
    twice = model.condition(z1, [y1], var=v).condition(z2, [y2], var=v)
    once = model.condition([z1, z2], [[y1], [y2]], var=v)
    np.testing.assert_allclose(twice.weight_mean_, once.weight_mean_, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(twice.weight_cov_, once.weight_cov_, rtol=1e-6, atol=1e-9)


def test_log_likelihood_equals_dense_gaussian(model: sp.ProMP) -> None:
    Y = make_demos(n_demos=3, n_steps=40, seed=5)
    z = np.linspace(0, 1, 40)
    A = block_basis(model, z)
    cov = A @ model.weight_cov_ @ A.T + np.diag(np.repeat(model.noise_var_, 40))
    expected = [multivariate_normal.logpdf(y.T.reshape(-1), A @ model.weight_mean_, cov) for y in Y]
    np.testing.assert_allclose(model.log_likelihood(Y), expected, rtol=1e-9)
    lengths = [Y[0], Y[1, :25]]
    single = [model.log_likelihood(y)[0] for y in lengths]
    np.testing.assert_allclose(model.log_likelihood(lengths), single)


def test_log_likelihood_prefers_demonstrations_over_outliers(model: sp.ProMP) -> None:
    Y = make_demos(n_demos=3, seed=9)
    assert np.all(model.log_likelihood(Y) > model.log_likelihood(Y + 1.0))


def test_shapes_of_transform_inverse_transform_reconstruct(model: sp.ProMP) -> None:
    Y = make_demos(n_demos=4)
    W = model.transform(Y)
    assert W.shape == (4, 16)
    assert model.inverse_transform(W, sp.phase_grid(30)).shape == (4, 30, 2)
    assert model.inverse_transform(W[0], sp.phase_grid(30)).shape == (30, 2)
    assert model.reconstruct(Y).shape == Y.shape
    assert model.reconstruct(Y[0]).shape == Y[0].shape
    ragged = model.reconstruct([Y[0], Y[1, :35]])
    assert [r.shape for r in ragged] == [(60, 2), (35, 2)]
    one_d = sp.ProMP(n_basis=5).fit(Y[:, :, :1])
    assert one_d.reconstruct(Y[0, :, 0]).shape == (60,)


def test_demonstrations_of_different_lengths_use_their_own_phase() -> None:
    Y = make_demos(n_demos=3, n_steps=80)
    demos = [Y[0], Y[1, ::2], Y[2, :50]]
    model = sp.ProMP(n_basis=6, reg=0.0).fit(demos)
    for i, y in enumerate(demos):
        phi = model.basis_(np.linspace(0, 1, len(y)))
        expected = np.concatenate([np.linalg.lstsq(phi, y[:, d], rcond=None)[0] for d in range(2)])
        np.testing.assert_allclose(model.weights_[i], expected, rtol=1e-7, atol=1e-9)


def test_times_are_normalised_to_phase() -> None:
    Y = make_demos(n_demos=3)
    plain = sp.ProMP(n_basis=6).fit(Y)
    times = [np.linspace(2.0, 9.0, 60), np.linspace(-1, 0, 60), np.arange(60) * 0.01]
    timed = sp.ProMP(n_basis=6).fit(list(Y), t=times)
    np.testing.assert_allclose(timed.weight_mean_, plain.weight_mean_, atol=1e-10)
    shared = sp.ProMP(n_basis=6).fit(list(Y), t=np.linspace(0, 5, 60))
    np.testing.assert_allclose(shared.weight_cov_, plain.weight_cov_, atol=1e-12)


def test_inputs_are_not_modified() -> None:
    Y = make_demos(n_demos=4)
    before = Y.copy()
    model = sp.ProMP(n_basis=6).fit(Y)
    mean_before = model.weight_mean_.copy()
    via = np.array([0.1, 0.2])
    model.condition(0.5, via)
    model.log_likelihood(Y)
    model.reconstruct(Y)
    np.testing.assert_array_equal(Y, before)
    np.testing.assert_array_equal(model.weight_mean_, mean_before)
    np.testing.assert_array_equal(via, [0.1, 0.2])


def test_same_data_same_model() -> None:
    Y = make_demos()
    a, b = sp.ProMP(n_basis=7).fit(Y), sp.ProMP(n_basis=7).fit(Y)
    np.testing.assert_array_equal(a.weight_cov_, b.weight_cov_)


def test_with_distribution(model: sp.ProMP) -> None:
    new = model.with_distribution(np.zeros(16), np.eye(16))
    np.testing.assert_array_equal(new.mean(sp.phase_grid(5)), np.zeros((5, 2)))
    np.testing.assert_array_equal(new.noise_var_, model.noise_var_)
    with pytest.raises(sp.ValidationError, match="weight_cov"):
        model.with_distribution(np.zeros(16), -np.eye(16))
    with pytest.raises(sp.ValidationError, match="weight_mean"):
        model.with_distribution(np.zeros(3), np.eye(16))


@given(st.integers(1, 12), st.integers(1, 3), st.integers(0, 100))
def test_save_load_round_trip_is_exact(n_basis: int, n_dims: int, seed: int) -> None:
    import tempfile

    model = sp.ProMP(n_basis=n_basis, prior_scale=0.05).fit(make_demos(n_demos=3, n_dims=n_dims, seed=seed))
    with tempfile.TemporaryDirectory() as folder:
        path = model.save(f"{folder}/model.npz")
        loaded = sp.ProMP.load(path)
    assert loaded.get_params() == model.get_params()
    for name in ("weight_mean_", "weight_cov_", "noise_var_", "weights_"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(model, name))
    np.testing.assert_array_equal(loaded.var(sp.phase_grid(9)), model.var(sp.phase_grid(9)))


def test_conditioned_model_round_trips(model: sp.ProMP, tmp_path) -> None:
    posterior = model.condition(0.5, [0.0, 0.0])
    loaded = sp.ProMP.load(posterior.save(tmp_path / "posterior.npz"))
    np.testing.assert_array_equal(loaded.weight_cov_, posterior.weight_cov_)
    assert not hasattr(loaded, "weights_")


def test_load_refuses_pickles_foreign_and_corrupted_files(model: sp.ProMP, tmp_path) -> None:
    pickled = tmp_path / "pickled.npz"
    pickled.write_bytes(pickle.dumps({"weight_mean": [1, 2]}))
    with pytest.raises(sp.ModelFileError):
        sp.ProMP.load(pickled)
    objects = tmp_path / "objects.npz"
    np.savez(objects, weight_mean=np.array([{"a": 1}], dtype=object))
    with pytest.raises(sp.ModelFileError):
        sp.ProMP.load(objects)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.arange(3))
    with pytest.raises(sp.ModelFileError, match="not a segpromp model"):
        sp.ProMP.load(foreign)
    good = model.save(tmp_path / "good.npz")
    broken = tmp_path / "broken.npz"
    broken.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(sp.ModelFileError):
        sp.ProMP.load(broken)
    with pytest.raises(sp.ModelFileError, match="does not exist"):
        sp.ProMP.load(tmp_path / "missing.npz")
    import json

    from segpromp import io

    params, arrays = io.load_model(good, "ProMP")
    future = tmp_path / "future.npz"
    header = json.dumps({"format": io.MODEL_FORMAT, "version": 99, "class": "ProMP", "params": params})
    np.savez(future, __segpromp_header__=np.array(header), **arrays)
    with pytest.raises(sp.ModelFileError, match="version"):
        sp.ProMP.load(future)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (np.full((2, 10, 1), np.nan), "finite"),
        (np.full((2, 10, 1), np.inf), "finite"),
        ([], "at least one"),
        (np.zeros((1, 1, 2)), "at least 2 time steps"),
        ([np.zeros((10, 2)), np.zeros((10, 3))], "same number of dimensions"),
        ("text", "numeric"),
    ],
)
def test_fit_rejects_bad_demonstrations(data, match: str) -> None:
    with pytest.raises(sp.ValidationError, match=match):
        sp.ProMP().fit(data)


def test_fit_rejects_bad_hyperparameters_and_times() -> None:
    Y = make_demos(n_demos=2)
    with pytest.raises(sp.ValidationError, match="n_basis"):
        sp.ProMP(n_basis=0).fit(Y)
    with pytest.raises(sp.ValidationError, match="reg"):
        sp.ProMP(reg=-1.0).fit(Y)
    with pytest.raises(sp.ValidationError, match="strictly increasing"):
        sp.ProMP().fit(Y[0], t=np.r_[np.arange(59.0), 10.0])
    with pytest.raises(sp.ValidationError, match="one time vector per demonstration"):
        sp.ProMP().fit([Y[0], Y[1, :30]], t=[np.arange(60.0)])


def test_queries_reject_bad_input(model: sp.ProMP) -> None:
    with pytest.raises(sp.ValidationError, match=r"z must lie in \[0, 1\]"):
        model.mean(np.array([-0.1, 0.5]))
    with pytest.raises(sp.ValidationError, match="non-negative"):
        model.condition(0.5, [0.0, 0.0], var=-1.0)
    with pytest.raises(sp.ValidationError, match="y must hold 2 value"):
        model.condition(0.5, [0.0, 0.0, 0.0])
    with pytest.raises(sp.ValidationError, match="dims"):
        model.condition(0.5, [0.0], dims=[5])
    with pytest.raises(sp.ValidationError, match="derivative"):
        model.condition(0.5, [0.0, 0.0], derivative=2)
    with pytest.raises(sp.ValidationError, match="finite"):
        model.condition(0.5, [np.nan, 0.0])
    with pytest.raises(sp.ValidationError, match="match the model"):
        model.log_likelihood(np.zeros((10, 3)))
    with pytest.raises(sp.ValidationError, match="W must have 16"):
        model.inverse_transform(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="not fitted"):
        sp.ProMP().mean(sp.phase_grid(10))


@given(st.floats(-12.0, 12.0), st.integers(0, 3))
@settings(max_examples=30, deadline=None)
def test_a_change_of_units_changes_nothing(exponent: float, seed: int) -> None:
    """Every floor is relative: scaling the data by a scales means by a, variances by a², and
    shifts each log-likelihood by the Jacobian term -T D log a."""
    a = 10.0**exponent
    t = np.linspace(0.0, 1.0, 40)
    rng = np.random.RandomState(seed)
    demos = np.stack([np.column_stack([np.sin(2 * np.pi * t + p), np.cos(np.pi * t) * p]) for p in rng.uniform(0, 1, 6)])
    if seed % 2:  # noise-free, smooth demonstrations: the residual sits on the floor
        demos = demos + 1e-3 * rng.normal(size=demos.shape)
    base, scaled = sp.ProMP(n_basis=8).fit(demos), sp.ProMP(n_basis=8).fit(demos * a)
    np.testing.assert_allclose(scaled.weight_mean_, a * base.weight_mean_, rtol=1e-9, atol=1e-12 * a)
    np.testing.assert_allclose(scaled.weight_cov_, a**2 * base.weight_cov_, rtol=1e-7, atol=1e-12 * a**2)
    np.testing.assert_allclose(scaled.noise_var_, a**2 * base.noise_var_, rtol=1e-7)
    via = np.array([[0.3, -0.2]])
    z = sp.phase_grid(25)
    np.testing.assert_allclose(
        scaled.condition(0.5, a * via, var=a**2 * 1e-4).mean(z), a * base.condition(0.5, via, var=1e-4).mean(z), rtol=1e-6, atol=1e-9 * a
    )
    np.testing.assert_allclose(
        scaled.condition(0.5, a * via).mean(z), a * base.condition(0.5, via).mean(z), rtol=1e-6, atol=1e-9 * a
    )
    jacobian = -demos.shape[1] * demos.shape[2] * np.log(a)
    np.testing.assert_allclose(scaled.log_likelihood(demos * a), base.log_likelihood(demos) + jacobian, rtol=1e-7, atol=1e-6)


@given(
    st.lists(st.sampled_from([i / 8 for i in range(9)]), min_size=1, max_size=4, unique=True),  # distinct phases
    st.integers(0, 3),
    st.sampled_from(["twice", "same call", "subset later"]),
)
@settings(max_examples=40, deadline=None)
def test_an_exact_constraint_that_already_holds_is_accepted(model: sp.ProMP, phases: list[float], seed: int, how: str) -> None:
    z = np.array(phases)
    y = np.random.RandomState(seed).normal(size=(len(phases), 2))
    once = model.condition(z, y)
    if how == "twice":
        again = once.condition(z, y)
    elif how == "same call":
        again = model.condition(np.concatenate([z, z]), np.concatenate([y, y]))
    else:
        again = once.condition(z[:1], y[:1])
    scale = np.sqrt(np.diag(model.weight_cov_).max())
    np.testing.assert_allclose(again.weight_mean_, once.weight_mean_, atol=1e-6 * scale)
    np.testing.assert_allclose(again.mean(z), y, atol=1e-6 * scale)
    np.testing.assert_allclose(again.var(z), 0.0, atol=1e-9 * scale**2)


def test_an_exact_constraint_repeated_with_another_value_is_refused(model: sp.ProMP) -> None:
    with pytest.raises(sp.ValidationError, match="contradict"):
        model.condition([0.5, 0.5], [[1.0, 0.0], [2.0, 0.0]])
    with pytest.raises(sp.ValidationError, match="contradict"):
        model.condition(0.5, [1.0, 0.0]).condition(0.5, [1.5, 0.0])
    relaxed = model.condition(0.5, [1.0, 0.0]).condition(0.5, [1.5, 0.0], var=0.1)  # a soft one may disagree
    np.testing.assert_allclose(relaxed.mean(0.5)[0], [1.0, 0.0], atol=1e-6)
