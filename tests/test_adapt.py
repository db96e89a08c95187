"""Tests for segpromp.adapt: online adaptation, phase estimation and obstacle avoidance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import segpromp as sp
from segpromp import InfeasibleError, OnlineAdapter, ProMP, avoid_obstacles
from segpromp.exceptions import ValidationError


def _demos(n: int, n_steps: int, n_dims: int, seed: int) -> np.ndarray:
    rng = np.random.RandomState(seed)
    z = np.linspace(0.0, 1.0, n_steps)
    freq = 1.0 + 0.2 * rng.normal(size=(n, 1, n_dims))
    amp = 1.0 + 0.2 * rng.normal(size=(n, 1, n_dims))
    return amp * np.sin(2 * np.pi * freq * z[None, :, None]) + 0.05 * rng.normal(size=(n, n_steps, n_dims))


@pytest.fixture(scope="module")
def promp3() -> ProMP:
    return ProMP(n_basis=8).fit(_demos(20, 80, 3, 0))


@pytest.fixture(scope="module")
def promp2d() -> ProMP:
    """A 2-D path from (0, 0) to (1, 0) bulging upwards, with some spread."""
    rng = np.random.RandomState(1)
    z = np.linspace(0.0, 1.0, 100)
    x = z[None] + 0.03 * rng.normal(size=(15, 1))
    y = (0.4 + 0.05 * rng.normal(size=(15, 1))) * np.sin(np.pi * z[None])
    return ProMP(n_basis=10).fit(np.stack([x, y], axis=-1) + 0.01 * rng.normal(size=(15, 100, 2)))


# ------------------------------------------------------------------ OnlineAdapter
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    phases=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6),
    obs_var=st.floats(1e-4, 1.0),
    seed=st.integers(0, 1000),
)
def test_k_updates_equal_one_batch_conditioning(promp3, phases, obs_var, seed) -> None:
    y = np.random.RandomState(seed).normal(size=(len(phases), 3))
    adapter = OnlineAdapter(promp3, obs_var=obs_var)
    for zi, yi in zip(phases, y):
        adapter.update(zi, yi)
    batch = promp3.condition(np.array(phases), y, var=obs_var)
    np.testing.assert_allclose(adapter.promp.weight_mean_, batch.weight_mean_, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(adapter.promp.weight_cov_, batch.weight_cov_, rtol=1e-6, atol=1e-9)
    assert adapter.n_updates_ == len(phases)


def test_partial_observations_equal_conditioning_on_those_dims(promp3) -> None:
    var = np.array([0.01, 0.02, 0.03])
    adapter = OnlineAdapter(promp3, obs_var=var).update(0.3, [0.5, -0.2], dims=[2, 0]).update(0.6, [0.1], dims=[1])
    step = promp3.condition(0.3, [0.5, -0.2], var=var[[2, 0]], dims=[2, 0]).condition(0.6, [0.1], var=0.02, dims=[1])
    np.testing.assert_allclose(adapter.promp.weight_mean_, step.weight_mean_, atol=1e-10)
    np.testing.assert_allclose(adapter.promp.weight_cov_, step.weight_cov_, atol=1e-10)


def test_default_obs_var_is_the_model_noise(promp3) -> None:
    adapter = OnlineAdapter(promp3).update(0.5, [1.0, 0.0, -1.0])
    batch = promp3.condition(0.5, [1.0, 0.0, -1.0], var=promp3.noise_var_[None, :])
    np.testing.assert_allclose(adapter.mean(sp.phase_grid(20)), batch.mean(sp.phase_grid(20)), atol=1e-10)
    np.testing.assert_allclose(adapter.var(sp.phase_grid(20)), batch.var(sp.phase_grid(20)), atol=1e-10)


def test_prior_is_never_modified_and_reset_restores_it(promp3) -> None:
    mean0, cov0 = promp3.weight_mean_.copy(), promp3.weight_cov_.copy()
    y = np.array([2.0, 2.0, 2.0])
    adapter = OnlineAdapter(promp3, obs_var=0.01)
    adapter.update(0.5, y)
    assert np.abs(adapter.mean([0.5])[0] - y).max() < np.abs(promp3.mean([0.5])[0] - y).max()
    np.testing.assert_array_equal(promp3.weight_mean_, mean0)
    np.testing.assert_array_equal(promp3.weight_cov_, cov0)
    adapter.reset()
    np.testing.assert_array_equal(adapter.promp.weight_mean_, mean0)
    assert adapter.n_updates_ == 0


def test_observing_reduces_variance_near_the_observation(promp3) -> None:
    adapter = OnlineAdapter(promp3, obs_var=1e-4).update(0.4, [0.0, 0.0, 0.0])
    assert np.all(adapter.var([0.4])[0] < 0.05 * promp3.var([0.4])[0])


def test_phase_estimation_recovers_the_speed() -> None:
    promp = ProMP(n_basis=12).fit(_demos(20, 200, 2, 2))
    truth = promp.mean(sp.phase_grid(400)) + 0.02 * np.random.RandomState(5).normal(size=(400, 2))
    speed, duration = 1.5, 2.0
    times = np.linspace(0.0, duration / speed, 400)  # the whole movement, 1.5x faster
    assumed = OnlineAdapter(promp, obs_var=1e-3)
    estimated = OnlineAdapter(promp, obs_var=1e-3, phase_estimation=True, duration=duration)
    for ti, yi in zip(times[:160], truth[:160]):
        estimated.update(ti, yi)
        assumed.update(min(ti / duration, 1.0), yi)
    assert estimated.speed_ == pytest.approx(speed, rel=0.05)
    assert estimated.phase_at(times[159]) == pytest.approx(0.4, abs=0.03)
    rest = np.linspace(0.0, 1.0, 400)[160:]
    err_est = np.abs(estimated.mean(rest) - truth[160:]).mean()
    err_assumed = np.abs(assumed.mean(rest) - truth[160:]).mean()
    assert err_est < 0.5 * err_assumed


def test_phase_estimation_with_one_speed_equals_plain_updates(promp3) -> None:
    timed = OnlineAdapter(promp3, obs_var=0.01, phase_estimation=True, duration=2.0, speeds=[1.0])
    plain = OnlineAdapter(promp3, obs_var=0.01)
    for t in np.linspace(0.0, 1.0, 10):
        timed.update(t, [0.1, 0.2], dims=[2, 0])
        plain.update(t / 2.0, [0.1, 0.2], dims=[2, 0])
    np.testing.assert_allclose(timed.promp.weight_mean_, plain.promp.weight_mean_, atol=1e-12)
    np.testing.assert_allclose(timed.promp.weight_cov_, plain.promp.weight_cov_, atol=1e-12)
    assert timed.n_updates_ == 10 and timed.speed_ == 1.0


@pytest.mark.parametrize(
    "z, y, dims, match",
    [
        (0.5, [np.nan, 0.0, 0.0], None, "finite"),
        (1.5, [0.0, 0.0, 0.0], None, r"\[0, 1\]"),
        (float("nan"), [0.0, 0.0, 0.0], None, "finite"),
        (0.5 + 0j, [0.0, 0.0, 0.0], None, "real number"),
        (0.5, [0.0, 0.0, 1j], None, "complex"),
        ("x", [0.0, 0.0, 0.0], None, "real number"),
        (0.5, ["a", "b", "c"], None, "numeric"),
        (0.5, [0.0, 0.0], None, "3 value"),
        (0.5, [0.0], [5], "dims"),
        (0.5, [0.0, 1.0], [1, 1], "repeat"),
    ],
)
def test_bad_updates(promp3, z, y, dims, match) -> None:
    adapter = OnlineAdapter(promp3)
    with pytest.raises(ValidationError, match=match):
        adapter.update(z, y, dims=dims)
    assert adapter.n_updates_ == 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"obs_var": -1.0}, "non-negative"),
        ({"obs_var": [0.1, 0.2]}, "3 entries"),
        ({"obs_var": np.nan}, "finite"),
        ({"phase_estimation": True, "duration": 0.0}, "duration"),
        ({"phase_estimation": True, "speeds": [1.0, -2.0]}, "speeds"),
    ],
)
def test_bad_adapter_arguments(promp3, kwargs, match) -> None:
    with pytest.raises(ValidationError, match=match):
        OnlineAdapter(promp3, **kwargs)


def test_adapter_needs_a_fitted_promp() -> None:
    with pytest.raises(sp.NotFittedError, match="not fitted"):
        OnlineAdapter(ProMP())
    with pytest.raises(ValidationError, match="fitted ProMP"):
        OnlineAdapter("model.npz")
    with pytest.raises(ValidationError, match="phase_estimation"):
        OnlineAdapter(ProMP(n_basis=4).fit(_demos(3, 20, 1, 0))).phase_at(0.1)


def test_negative_time_with_phase_estimation(promp3) -> None:
    with pytest.raises(ValidationError, match=">= 0"):
        OnlineAdapter(promp3, phase_estimation=True).update(-0.1, [0.0, 0.0, 0.0])


# ------------------------------------------------------------------ avoid_obstacles
def _clearance(promp: ProMP, centers, radii, margin, z=sp.phase_grid(200)) -> float:
    c = np.atleast_2d(centers)
    p = promp.mean(z)[:, : c.shape[1]]
    return float((np.linalg.norm(p[:, None] - c[None], axis=2) - (np.asarray(radii) + margin)).min())


def test_avoidance_keeps_the_clearance_and_stays_close(promp2d) -> None:
    centers, radii = [[0.5, 0.4], [0.2, 0.2]], [0.08, 0.05]
    adapted, info = avoid_obstacles(promp2d, centers, radii, margin=0.02, return_info=True)
    assert _clearance(promp2d, centers, radii, 0.02) < 0  # the original collides
    assert _clearance(adapted, centers, radii, 0.02) >= 0
    assert info["min_clearance"] >= 0
    np.testing.assert_array_equal(adapted.weight_cov_, promp2d.weight_cov_)
    diff = adapted.weight_mean_ - promp2d.weight_mean_
    assert info["mahalanobis"] == pytest.approx(np.sqrt(diff @ np.linalg.solve(promp2d.weight_cov_, diff)), rel=1e-6)


def test_avoidance_matches_the_closed_form_for_one_active_constraint() -> None:
    promp = ProMP(n_basis=6).fit(_demos(10, 50, 1, 3))
    z = np.array([0.5])
    level = float(promp.mean(z)[0, 0])
    adapted = avoid_obstacles(promp, [level - 0.05], 0.1, z=z)  # push up to level - 0.05 + 0.1
    phi = promp.basis_(z)[0]
    mu, sigma = promp.weight_mean_, promp.weight_cov_
    target = level + 0.05
    expected = mu + sigma @ phi * (target - phi @ mu) / (phi @ sigma @ phi)
    np.testing.assert_allclose(adapted.weight_mean_, expected, atol=1e-6)


def test_clear_mean_is_returned_unchanged(promp2d) -> None:
    adapted = avoid_obstacles(promp2d, [5.0, 5.0], 0.1)
    np.testing.assert_array_equal(adapted.weight_mean_, promp2d.weight_mean_)


def test_pinned_trajectory_inside_an_obstacle_is_infeasible(promp2d) -> None:
    pinned = promp2d.condition([0.5], [[0.5, 0.4]], var=0.0)
    with pytest.raises(InfeasibleError, match="infeasible"):
        avoid_obstacles(pinned, [0.5, 0.4], 0.05, z=np.linspace(0.0, 1.0, 201))  # phase 0.5 is checked


def test_one_dimensional_interval_around_a_pinned_point_is_infeasible() -> None:
    promp = ProMP(n_basis=6).fit(_demos(10, 50, 1, 3)).condition([0.5], [0.2], var=0.0)
    with pytest.raises(InfeasibleError):
        avoid_obstacles(promp, [0.25], 0.1, z=[0.2, 0.5, 0.8])
    with pytest.raises(InfeasibleError):  # the pinned phase is checked even when z leaves it out
        avoid_obstacles(promp, [0.25], 0.1, z=[0.2, 0.8])


@given(phase=st.floats(0.05, 0.95), offset=st.floats(-0.03, 0.03))
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_a_mean_pinned_inside_an_obstacle_is_infeasible_at_any_phase(promp2d, phase: float, offset: float) -> None:
    point = promp2d.mean(np.array([phase]))[0]
    pinned = promp2d.condition(phase, point, var=0.0)
    with pytest.raises(InfeasibleError):
        avoid_obstacles(pinned, point + offset, 0.05)  # the default phases need not contain the pinned one


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    centers=st.lists(st.tuples(st.floats(-0.2, 1.2), st.floats(-0.3, 0.7)), min_size=1, max_size=4),
    radii=st.lists(st.floats(0.0, 0.2), min_size=4, max_size=4),
    margin=st.floats(0.0, 0.05),
)
def test_random_obstacles_are_cleared_or_reported(promp2d, centers, radii, margin) -> None:
    radii = radii[: len(centers)]
    try:
        adapted = avoid_obstacles(promp2d, centers, radii, margin=margin, z=sp.phase_grid(100))
    except InfeasibleError:
        return
    assert _clearance(adapted, centers, radii, margin, z=sp.phase_grid(100)) >= 0


def test_avoidance_does_not_modify_inputs(promp2d) -> None:
    centers, radii = np.array([[0.5, 0.4]]), np.array([0.1])
    mean0 = promp2d.weight_mean_.copy()
    avoid_obstacles(promp2d, centers, radii)
    np.testing.assert_array_equal(centers, [[0.5, 0.4]])
    np.testing.assert_array_equal(radii, [0.1])
    np.testing.assert_array_equal(promp2d.weight_mean_, mean0)


@pytest.mark.parametrize(
    "centers, radii, kwargs, match",
    [
        ([0.5, 0.4], -0.1, {}, "radii must be non-negative"),
        ([0.5, 0.4, 0.1], 0.1, {}, "at most 2"),
        ([[0.5, 0.4], [0.1, 0.1]], [0.1, 0.1, 0.1], {}, "one entry per obstacle"),
        ([np.nan, 0.4], 0.1, {}, "centers must be finite"),
        ([0.5, 0.4], 0.1, {"margin": -1.0}, "margin"),
        ([0.5, 0.4], 0.1, {"z": [0.5, 2.0]}, r"\[0, 1\]"),
        ([0.5, 0.4], 0.1, {"max_iter": 0}, "max_iter"),
        (np.zeros((0, 2)), 0.1, {}, "at least one obstacle"),
    ],
)
def test_bad_obstacles(promp2d, centers, radii, kwargs, match) -> None:
    with pytest.raises(ValidationError, match=match):
        avoid_obstacles(promp2d, centers, radii, **kwargs)


def test_avoidance_needs_a_fitted_promp() -> None:
    with pytest.raises(ValidationError, match="fitted ProMP"):
        avoid_obstacles("model", [0.0], 1.0)


# ------------------------------------------------------------------ demo and figures
def test_built_in_adaptation_demo_tracks_the_disturbance(tmp_path) -> None:
    from segpromp.adapt_demo import run_adapt_demo

    summary = run_adapt_demo(out_dir=tmp_path, verbose=False)
    assert summary["improvement"] >= 2.0 and summary["rmse_adapted"] * 2.0 <= summary["rmse_exact"]
    assert summary["drift"] > 0 and 0.4 <= summary["detector_first_fired_at"] <= 0.45
    assert summary["obstacle"]["replanned_clearance"] >= -1e-3
    assert (tmp_path / "adapt.png").stat().st_size > 0
    assert (tmp_path / "adapt_summary.json").exists()
    assert summary["gif"] is None


def test_adaptation_demo_on_a_model_file_writes_a_gif(tmp_path, promp3) -> None:
    from PIL import Image

    from segpromp.adapt_demo import run_adapt_demo

    path = promp3.save(tmp_path / "model.npz")
    summary = run_adapt_demo(path, out_dir=tmp_path / "out", animate=tmp_path / "a.gif", verbose=False, n_frames=3)
    assert summary["n_dims"] == 3 and summary["source"] == str(path)
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == 3


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"model": "missing.npz"}, "does not exist"),
        ({"model": 3}, "model must be"),
        ({"observed_fraction": 1.0}, "observed_fraction"),
    ],
)
def test_adaptation_demo_bad_arguments(tmp_path, kwargs, match) -> None:
    from segpromp.adapt_demo import run_adapt_demo

    with pytest.raises(ValueError, match=match):
        run_adapt_demo(out_dir=tmp_path, verbose=False, **kwargs)


def test_disturbed_paper_trajectory_scales_from_the_onset() -> None:
    from segpromp.adapt_demo import disturbed_paper_trajectory

    t, y, clean = disturbed_paper_trajectory(100, onset=0.3, factor=-0.5, noise_level=0.0, random_state=0)
    np.testing.assert_allclose(clean[:30], np.sin(t[:30]))
    np.testing.assert_allclose(clean[30:], -0.5 * np.sin(t[30:]))
    np.testing.assert_array_equal(y, clean)


@pytest.mark.parametrize("one_dim", [False, True])
def test_plot_avoidance(promp2d, one_dim) -> None:
    from segpromp.plotting import plot_avoidance

    model = ProMP(n_basis=6).fit(_demos(10, 50, 1, 3)) if one_dim else promp2d
    centers, radii = ([[0.9]], [0.1]) if one_dim else ([[0.5, 0.4]], [0.08])
    adapted = avoid_obstacles(model, centers, radii, margin=0.01)
    fig = plot_avoidance(model, adapted, centers, radii, margin=0.01)
    assert fig.axes and fig.axes[0].get_legend() is not None


# ------------------------------------------------------------------ drift, detector, re-planning
def _amplitude_model(seed: int = 0) -> tuple[ProMP, np.ndarray]:
    rng = np.random.RandomState(seed)
    t = np.linspace(0.0, 4 * np.pi, 400)
    demos = np.stack([rng.uniform(0.7, 1.3) * np.sin(t) + 0.1 * rng.normal(size=t.size) for _ in range(30)])
    return ProMP(n_basis=20).fit(demos[:, :, None]), t


@pytest.mark.parametrize("obs_var", [0.0, 1e-12, 1e-6, 1e-2])
def test_covariance_stays_symmetric_psd_over_ten_thousand_updates(promp3, obs_var: float) -> None:
    rng = np.random.RandomState(int(obs_var * 1e6) % 97)
    phases = np.concatenate([np.repeat(rng.uniform(0, 1, 50), 20), rng.uniform(0, 1, 9000)])  # exact repeats too
    values = promp3.sample(1, phases, random_state=rng)[0]
    for drift in (0.0, "auto"):
        adapter = OnlineAdapter(promp3, obs_var=obs_var, drift=drift)
        for zi, yi, dims in zip(phases, values, rng.randint(0, 3, phases.size)):
            adapter.update(zi, yi[: dims + 1], dims=list(range(dims + 1)))
        cov = adapter.promp.weight_cov_
        scale = np.abs(promp3.weight_cov_).max()
        assert np.isfinite(cov).all() and np.linalg.eigvalsh(cov).min() >= -1e-9 * scale, np.linalg.eigvalsh(cov).min() / scale
        assert np.isfinite(adapter.mean(sp.phase_grid(20))).all()


def test_drift_adds_the_prior_shaped_random_walk(promp3) -> None:
    adapter = OnlineAdapter(promp3, obs_var=1e12, drift=2.0)  # observations that carry no information
    adapter.update(0.2, [0.0, 0.0, 0.0]).update(0.7, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(adapter.promp.weight_cov_, promp3.weight_cov_ * (1.0 + 2.0 * 0.7), rtol=1e-6)
    assert adapter.drift_ == 2.0


def test_auto_drift_follows_a_disturbance_no_demonstration_showed_and_does_no_harm() -> None:
    promp, t = _amplitude_model()
    z = np.linspace(0.0, 1.0, t.size)
    rng = np.random.RandomState(5)
    observed = 240
    for factor, kind in ((1.0, "undisturbed"), (0.4, "halved")):
        clean = 1.2 * np.sin(t) * np.where(z >= 0.3, factor, 1.0)
        y = clean + 0.1 * rng.normal(size=t.size)
        exact, auto = OnlineAdapter(promp), OnlineAdapter(promp, drift="auto")
        for zi, yi in zip(z[:observed], y[:observed]):
            exact.update(zi, [yi])
            auto.update(zi, [yi])
        rest = z[observed:]

        def error(adapter: OnlineAdapter) -> float:
            return float(np.sqrt(np.mean((adapter.mean(rest)[:, 0] - clean[observed:]) ** 2)))

        if kind == "undisturbed":
            assert error(auto) <= 1.1 * error(exact) and auto.drift_ == 0.0 and not auto.events_
        else:
            prior = float(np.sqrt(np.mean((promp.mean(rest)[:, 0] - clean[observed:]) ** 2)))
            assert prior >= 2.0 * error(auto) and auto.drift_ > 0
            assert auto.events_ and 0.3 <= auto.events_[0][0] <= 0.35  # the detector fires soon after the onset


def test_detector_false_alarms_stay_within_alpha_on_the_models_own_executions(promp3) -> None:
    z = sp.phase_grid(200)
    rng = np.random.RandomState(3)
    executions = promp3.sample(60, z, random_state=rng, noise=True)
    alarms = 0
    for y in executions:
        adapter = OnlineAdapter(promp3, alpha=0.05)
        for zi, yi in zip(z, y):
            adapter.update(zi, yi)
        alarms += bool(adapter.events_)
    assert alarms <= 8  # 5 % of 60 is 3; 8 is beyond the binomial 99.5 % quantile


def test_replanning_keeps_position_and_velocity_and_clears_the_obstacle(promp2d) -> None:
    adapter = OnlineAdapter(promp2d, drift="auto")
    z = sp.phase_grid(100)
    path = promp2d.mean(z)
    for zi, yi in zip(z[:40], path[:40]):
        adapter.update(zi, yi)
    before = adapter.promp
    obstacle = before.mean(np.array([0.6]))[0]
    after = adapter.avoid(obstacle, 0.05, z_now=z[39])
    at = np.array([z[39]])
    np.testing.assert_allclose(after.mean(at), before.mean(at), atol=1e-9)
    derivative = lambda model: model.basis_.derivative(at) @ model.weight_mean_.reshape(2, -1).T
    np.testing.assert_allclose(derivative(after), derivative(before), atol=1e-8)
    remainder = z[39] + (1 - z[39]) * sp.phase_grid(200)
    assert _clearance(after, obstacle, 0.05, 0.0, z=remainder) >= -1e-9
    assert adapter.promp is after and adapter.n_updates_ == 40


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"drift": -1.0}, "drift must be >= 0"), ({"drift": "fast"}, "'auto'"), ({"alpha": 1.0}, "alpha"),
     ({"drift": 1.0, "phase_estimation": True}, "drift must be 0")],
)
def test_bad_drift_and_detector_arguments(promp3, kwargs, match) -> None:
    with pytest.raises(ValidationError, match=match):
        OnlineAdapter(promp3, **kwargs)


def test_avoid_obstacles_windows_limit_an_obstacle_to_its_phases():
    z = np.linspace(0.0, 1.0, 100)
    demos = [np.column_stack([z, 0.01 * i + 0 * z]) for i in range(5)]
    promp = sp.ProMP(n_basis=15).fit(demos)
    center, radius = np.array([[0.5, 0.02]]), 0.1
    outside = sp.avoid_obstacles(promp, center, radius, z=z, windows=[(0.0, 0.2)])
    np.testing.assert_allclose(outside.mean(z), promp.mean(z))  # the obstacle is not there then
    inside = sp.avoid_obstacles(promp, center, radius, z=z, windows=[(0.3, 0.7)])
    distance = np.linalg.norm(inside.mean(z) - center, axis=1)
    assert np.all(distance[(z >= 0.3) & (z <= 0.7)] >= radius - 1e-9)
    with pytest.raises(sp.ValidationError, match="windows"):
        sp.avoid_obstacles(promp, center, radius, z=z, windows=[(0.0, 0.2), (0.3, 0.4)])


@pytest.mark.parametrize("seed", range(4))
def test_compiled_bank_update_is_the_textbook_kalman_update(seed: int) -> None:
    """fold_bank against Σ = C + aΣ_w, P = ΣΨᵀ, S = ΨP + R, μ += PS⁻¹ν, C -= PS⁻¹Pᵀ with a dense Ψ."""
    from segpromp._kalman import fold_bank

    rng = np.random.RandomState(seed)
    n_dims, n_basis, n_members = 3, 5, 3
    n = n_dims * n_basis
    prior = np.cov(rng.normal(size=(n, 4 * n))) + 0.1 * np.eye(n)
    cov = np.stack([prior - 0.05 * np.eye(n) * m for m in range(n_members)])
    mean = rng.normal(size=(n_members, n))
    drift = np.array([0.0, 0.3, 2.0])
    phi = np.repeat(rng.uniform(0.1, 1.0, size=(1, n_basis)), n_members, axis=0)
    dims = np.sort(rng.choice(n_dims, size=rng.randint(1, n_dims + 1), replace=False)).astype(np.int64)
    y, noise = rng.normal(size=dims.size), rng.uniform(0.01, 0.1, size=dims.size)
    psi = np.zeros((dims.size, n))
    for row, dim in enumerate(dims):
        psi[row, dim * n_basis : (dim + 1) * n_basis] = phi[0]
    expected_mean, expected_cov, expected_loglik = [], [], []
    for m in range(n_members):
        sigma = cov[m] + drift[m] * prior
        P = sigma @ psi.T
        S = psi @ P + np.diag(noise)
        innovation = y - psi @ mean[m]
        expected_mean.append(mean[m] + P @ np.linalg.solve(S, innovation))
        expected_cov.append(cov[m] - P @ np.linalg.solve(S, P.T))
        expected_loglik.append(-0.5 * (innovation @ np.linalg.solve(S, innovation) + np.linalg.slogdet(2 * np.pi * S)[1]))
    loglik, nis, rank, whitened = fold_bank(cov, mean, prior, drift, phi, y, dims, noise, np.ones(n_members))
    np.testing.assert_allclose(mean, expected_mean, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(cov, expected_cov, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(loglik, expected_loglik, rtol=1e-9)
    np.testing.assert_allclose(nis, (whitened**2).sum(axis=1), rtol=1e-12)
    assert (rank == dims.size).all()
