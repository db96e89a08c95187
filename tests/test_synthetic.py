"""The paper's Algorithm 2 generator and its ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import segpromp as sp
from segpromp.exceptions import ValidationError


def test_reproduces_algorithm_2_step_by_step() -> None:
    t, y, truth = sp.datasets.paper_trajectory(num_points=1000, num_obstacles=5, noise_level=0.1, random_state=3)
    rng = np.random.RandomState(3)
    expected_t = np.linspace(0, 4 * np.pi, 1000)
    expected = np.sin(expected_t) + rng.normal(0, 0.1, 1000)
    for obstacle in rng.randint(0, 1000, 5):
        expected[max(0, obstacle - 50) : min(1000, obstacle + 50)] *= rng.uniform(-1, 1)
    np.testing.assert_array_equal(t, expected_t)
    np.testing.assert_array_equal(y, expected)
    assert len(truth.windows) == 5


@given(st.integers(0, 10_000), st.integers(0, 8), st.integers(150, 1500))
def test_ground_truth_is_consistent(seed: int, n_obstacles: int, n_points: int) -> None:
    t, y, truth = sp.datasets.paper_trajectory(num_points=n_points, num_obstacles=n_obstacles, random_state=seed)
    cps = truth.change_points
    assert np.all(np.diff(cps) > 0) and np.all((cps > 0) & (cps < n_points))
    edges = {e for start, stop, _ in truth.windows for e in (start, stop) if 0 < e < n_points}
    assert set(cps.tolist()) == edges
    factor = np.ones(n_points)
    for start, stop, scale in truth.windows:
        assert 0 <= start < stop <= n_points
        factor[start:stop] *= scale
    np.testing.assert_allclose(truth.clean, np.sin(t) * factor)
    # labels change only at change points and are 0 where undisturbed
    switches = np.flatnonzero(np.diff(truth.labels)) + 1
    assert set(switches.tolist()) <= set(cps.tolist())
    assert np.all(truth.labels[factor == 1.0] == 0)


def test_noise_free_equals_clean_and_seed_is_reproducible() -> None:
    _, y, truth = sp.datasets.paper_trajectory(noise_level=0.0, random_state=1)
    np.testing.assert_array_equal(y, truth.clean)
    a = sp.datasets.paper_trajectory(random_state=7)[1]
    b = sp.datasets.paper_trajectory(random_state=7)[1]
    np.testing.assert_array_equal(a, b)


def test_rejects_bad_arguments() -> None:
    with pytest.raises(sp.ValidationError, match="num_points"):
        sp.datasets.paper_trajectory(num_points=1)
    with pytest.raises(sp.ValidationError, match="noise_level"):
        sp.datasets.paper_trajectory(noise_level=-0.1)
    with pytest.raises(sp.ValidationError, match="random_state"):
        sp.datasets.paper_trajectory(random_state="seed")


def test_synthetic_task_ground_truth_is_consistent() -> None:
    from segpromp.datasets import STATE_KINDS, synthetic_task

    y, truth = synthetic_task(n_steps=20_000, n_segments=12, n_dims=5, n_states=4, random_state=3)
    assert y.shape == truth.clean.shape == (20_000, 5)
    assert truth.change_points.size == 11 and np.all(np.diff(truth.change_points) >= 400)  # 2 x the longest period
    bounds = np.concatenate([[0], truth.change_points, [20_000]])
    assert [(a, b) for a, b, _ in truth.segments] == list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
    assert all(np.all(truth.labels[a:b] == s) for a, b, s in truth.segments)
    assert all(s1 != s2 for (_, _, s1), (_, _, s2) in zip(truth.segments[:-1], truth.segments[1:]))
    assert sorted(truth.kinds) == sorted(STATE_KINDS)
    assert np.abs(np.diff(truth.clean, axis=0)).max() < 0.2  # continuous: every phase starts where the last ended
    assert np.std(y - truth.clean) == pytest.approx(0.02, rel=0.05)
    same, _ = synthetic_task(n_steps=20_000, n_segments=12, n_dims=5, n_states=4, random_state=3)
    np.testing.assert_array_equal(y, same)


def test_synthetic_task_states_recur_with_their_own_motion() -> None:
    from segpromp.datasets import synthetic_task

    y, truth = synthetic_task(n_steps=30_000, n_segments=20, n_dims=3, n_states=4, noise_level=0.0, random_state=0)
    for state, kind in enumerate(truth.kinds):
        parts = [truth.clean[a:b] for a, b, s in truth.segments if s == state]
        if kind == "hold":
            assert all(np.ptp(p, axis=0).max() == 0 for p in parts)
        if kind in ("oscillation", "circle"):
            assert all(np.ptp(p, axis=0).max() > 0.2 for p in parts)


def test_synthetic_task_with_the_kinds_given_moves_between_holds() -> None:
    """``kinds=("hold", "reach")``: two states that alternate, a pick-and-place recording."""
    from segpromp.datasets import synthetic_task

    y, truth = synthetic_task(n_steps=6_000, n_segments=15, n_dims=4, noise_level=0.0, period_range=(2.0, 50.0), kinds=("hold", "reach"), random_state=1)
    assert truth.kinds == ["hold", "reach"] and set(truth.labels.tolist()) == {0, 1}
    assert [s for _, _, s in truth.segments][:2] in ([0, 1], [1, 0]) and truth.change_points.size == 14
    for a, b, s in truth.segments:
        moved = np.ptp(truth.clean[a:b], axis=0).max()
        assert moved == 0 if s == 0 else moved > 0
    np.testing.assert_array_equal(y, truth.clean)
    reaches = synthetic_task(n_steps=6_000, n_segments=15, n_dims=4, period_range=(2.0, 50.0), kinds=("reach", "reach"), random_state=1)[1]
    assert reaches.kinds == ["reach", "reach"]


def test_synthetic_task_bad_parameters() -> None:
    from segpromp.datasets import synthetic_task

    with pytest.raises(ValidationError, match="n_steps"):
        synthetic_task(n_steps=1000, n_segments=10)  # segments of at least 400 steps do not fit
    with pytest.raises(ValidationError, match="n_dims"):
        synthetic_task(n_dims=1)
    with pytest.raises(ValidationError, match="period_range"):
        synthetic_task(period_range=(50.0,))
    with pytest.raises(ValidationError, match="n_states"):
        synthetic_task(n_states=1)
    with pytest.raises(ValidationError, match="kinds"):
        synthetic_task(kinds=("hold", "jump"))
    with pytest.raises(ValidationError, match="kinds"):
        synthetic_task(kinds=())
    with pytest.raises(ValidationError, match="n_states must be the number of kinds"):
        synthetic_task(n_states=3, kinds=("hold", "reach"))


@given(st.integers(0, 2**31 - 1), st.booleans())
def test_grating_task_phases_durations_and_contexts(seed: int, quaternions: bool) -> None:
    data = sp.datasets.grating_task(n_demos=3, spread=0.1, quaternions=quaternions, random_state=seed)
    assert len(data.demos) == len(data.labels) == 3 and data.contexts.shape == (3, 1)
    for y, lab, (c,) in zip(data.demos, data.labels, data.contexts):
        assert y.shape == (lab.size, 7 if quaternions else 3)
        durations = np.bincount(lab)
        assert np.all(np.diff(lab) >= 0) and durations.size == 3  # reach, grate, retreat, in that order
        assert 110 <= durations[0] <= 129 and 370 <= durations[1] <= 429 and 80 <= durations[2] <= 99
        # the grating happens at the context's x, to within the work point's jitter (σ 5 mm: 7σ, never by chance)
        assert abs(c) <= 0.1 and abs(y[lab == 1, 0].mean() - (0.4 + c)) < 0.035
        assert np.linalg.norm(np.diff(y[:, :3], axis=0), axis=1).max() < 0.02  # continuous: no jump between phases
        np.testing.assert_allclose(y[-1, :3], [0.0, 0.2, 0.4], atol=1e-3)
        if quaternions:
            np.testing.assert_allclose(np.linalg.norm(y[:, 3:], axis=1), 1.0, atol=1e-12)


def test_grating_task_oscillates_with_the_amplitude_asked_for() -> None:
    from scipy.ndimage import uniform_filter1d

    for amplitude in (0.01, 0.05):
        data = sp.datasets.grating_task(n_demos=2, amplitude=amplitude, random_state=0)
        x = data.demos[0][data.labels[0] == 1, 0]
        residual = x - uniform_filter1d(x, 41, mode="nearest")  # one period (38-42 steps) averaged out
        assert np.std(residual[40:-40]) == pytest.approx(amplitude / np.sqrt(2), rel=0.15)


def test_grating_task_bad_parameters() -> None:
    with pytest.raises(ValidationError, match="n_demos"):
        sp.datasets.grating_task(n_demos=0)
    with pytest.raises(ValidationError, match="amplitude"):
        sp.datasets.grating_task(amplitude=-1.0)
