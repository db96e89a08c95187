import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import segpromp as sp
from segpromp.exceptions import ValidationError
from segpromp.segmentation import SpectralSegmenter
from segpromp.segmentation.base import labels_to_change_points, labels_to_segments
from segpromp.segmentation.features import quadrature_amplitude, window_features
from segpromp.segmentation.spectral import (
    prune_boundaries,
    refine_boundaries,
    spectral_state_labels,
    two_line_misfit,
)


def two_state(n=600, change=350, seed=0):
    rng = np.random.RandomState(seed)
    y = np.where(np.arange(n) < change, 0.0, 3.0) + 0.2 * rng.normal(size=n)
    return y


def test_spectral_state_labels_separates_blobs_and_picks_k_by_eigengap():
    rng = np.random.RandomState(0)
    centres = np.array([[0, 0], [6, 0], [0, 6]])
    h = np.concatenate([c + 0.3 * rng.normal(size=(80, 2)) for c in centres])
    labels, info = spectral_state_labels(h, random_state=0, temporal=False)
    assert info["n_states"] == 3
    truth = np.repeat([0, 1, 2], 80)
    assert sp.metrics.adjusted_rand(truth, labels) == 1.0
    assert info["sigma"] > 0 and info["eigenvalues"][0] == pytest.approx(0.0, abs=1e-8)
    v = info["eigenvectors"]
    assert v.shape == (240, info["eigenvalues"].size)
    np.testing.assert_allclose(v.T @ v, np.eye(v.shape[1]), atol=1e-8)
    # the clustered embedding is the first n_states eigenvectors, each row normalised
    np.testing.assert_allclose(info["embedding"], v[:, :3] / np.linalg.norm(v[:, :3], axis=1, keepdims=True))


def test_without_a_cap_the_eigengap_chooses_up_to_what_the_graph_can_hold():
    """Fifteen blobs: a cap of ten states hides them; ``max_states=None`` allows ``m // (k + 1)``."""
    rng = np.random.RandomState(0)
    centres = 10.0 * np.column_stack([np.arange(15) % 5, np.arange(15) // 5])
    h = np.concatenate([c + 0.3 * rng.normal(size=(40, 2)) for c in centres])
    labels, info = spectral_state_labels(h, max_states=None, random_state=0, temporal=False)
    assert info["n_states"] == 15 and info["eigenvalues"].size == 600 // (info["n_neighbors"] + 1) + 1
    assert sp.metrics.adjusted_rand(np.repeat(np.arange(15), 40), labels) == 1.0
    assert spectral_state_labels(h, random_state=0, temporal=False)[1]["n_states"] <= 10  # the default cap
    # a number of states given above the cap is clustered on as many eigenvectors
    given, info = spectral_state_labels(h, n_states=15, random_state=0, temporal=False)
    assert info["embedding"].shape == (600, 15) and sp.metrics.adjusted_rand(np.repeat(np.arange(15), 40), given) == 1.0
    # a small graph holds few states: 30 rows with 10 neighbours each hold two
    small = spectral_state_labels(h[:: 20], max_states=None, random_state=0, temporal=False)[1]
    assert small["eigenvalues"].size == 30 // (small["n_neighbors"] + 1) + 1


def test_local_scaling_uses_each_rows_kth_neighbour_distance():
    """Zelnik-Manor & Perona: blobs of spreads 100x apart are still separated, σ_i from the k-th neighbour."""
    from sklearn.neighbors import NearestNeighbors

    rng = np.random.RandomState(0)
    h = np.concatenate([0.01 * rng.normal(size=(80, 2)), [8, 0] + rng.normal(size=(80, 2)), [0, 8] + rng.normal(size=(80, 2))])
    labels, info = spectral_state_labels(h, sigma="local", n_neighbors=10, max_states=5, random_state=0, temporal=False)
    kth = NearestNeighbors(n_neighbors=11).fit(h).kneighbors(h)[0][:, -1]
    assert info["sigma"] == pytest.approx(np.median(kth))
    assert info["n_states"] == 3 and sp.metrics.adjusted_rand(np.repeat([0, 1, 2], 80), labels) == 1.0
    with pytest.raises(ValidationError, match="sigma"):
        spectral_state_labels(h, sigma="global")


def test_spectral_state_labels_given_n_states_and_landmarks():
    rng = np.random.RandomState(1)
    h = np.concatenate([rng.normal(size=(3000, 1)), 8 + rng.normal(size=(3000, 1))])
    labels, info = spectral_state_labels(h, n_states=2, max_landmarks=300, random_state=0)
    assert info["landmarks"].size == 300 and info["n_states"] == 2
    assert sp.metrics.adjusted_rand(np.repeat([0, 1], 3000), labels) > 0.99


@pytest.mark.parametrize(
    "kwargs, name",
    [({"n_states": 0}, "n_states"), ({"sigma": -1.0}, "sigma"), ({"n_neighbors": 0}, "n_neighbors"),
     ({"max_states": 0}, "max_states")],
)
def test_spectral_state_labels_bad_arguments(kwargs, name):
    with pytest.raises(ValidationError, match=name):
        spectral_state_labels(np.random.RandomState(0).normal(size=(50, 2)), **kwargs)


def test_spectral_state_labels_bad_features():
    with pytest.raises(ValidationError, match="features"):
        spectral_state_labels(np.zeros(10))
    with pytest.raises(ValidationError, match="features"):
        spectral_state_labels(np.full((10, 2), np.nan))


def test_constant_features_are_one_state():
    labels, info = spectral_state_labels(np.ones((40, 3)))
    assert np.all(labels == 0) and info["n_states"] == 1


def test_window_features_reference():
    y = np.arange(50.0)
    f = window_features(y, [10])
    # a line: level = centred window mean, slope*w = 10, no residual
    assert np.allclose(f[20], [19.5, 10.0, 0.0], atol=1e-6)


def test_quadrature_amplitude_is_phase_invariant():
    t = np.linspace(0, 8 * np.pi, 2000)
    level, slope = 2.0 * np.sin(t)[:, None], 2.0 * np.cos(t)[:, None] * (t[1] - t[0])
    assert np.allclose(quadrature_amplitude(level, slope), 2.0, rtol=0.05)


def test_refine_boundaries_moves_to_the_jump():
    y = two_state(change=350)
    assert refine_boundaries(y, [340], radius=15).tolist() == [350]
    assert refine_boundaries(y, [340], radius=0).tolist() == [340]
    with pytest.raises(ValidationError, match="change_points"):
        refine_boundaries(y, [700], radius=5)
    with pytest.raises(ValidationError, match="radius"):
        refine_boundaries(y, [300], radius=-1)


def test_refine_boundaries_moves_only_where_two_lines_fit():
    """A jump in a noisy line moves to the jump with or without the fit check; the switch
    between two smooth oscillations, which no pair of lines fits, stays put with it."""
    y = two_state(change=350)
    assert refine_boundaries(y, [340], radius=15, max_misfit=4.0).tolist() == [350]
    t = np.arange(700)
    smooth = np.where(t < 350, np.sin(2 * np.pi * t / 40), 0.5 * np.sin(2 * np.pi * t / 25))[:, None]
    assert refine_boundaries(smooth, [340], radius=15).tolist() != [340]
    assert refine_boundaries(smooth, [340], radius=15, max_misfit=4.0).tolist() == [340]
    with pytest.raises(ValidationError, match="max_misfit"):
        refine_boundaries(y, [340], radius=15, max_misfit=-1.0)


def test_gaussian_cost_places_a_change_of_spread_that_two_lines_cannot():
    """Same mean, three times the spread after step 400: the residual of two lines hardly depends
    on the split, the two Gaussians' likelihood peaks at it."""
    rng = np.random.RandomState(0)
    y = np.concatenate([rng.normal(size=(400, 2)), 3.0 * rng.normal(size=(400, 2))])
    assert abs(int(refine_boundaries(y, [360], radius=60, cost="gaussian")[0]) - 400) <= 5
    assert abs(int(refine_boundaries(y, [360], radius=60)[0]) - 400) > 5
    with pytest.raises(ValidationError, match="cost"):
        refine_boundaries(y, [360], radius=60, cost="normal")
    with pytest.raises(ValidationError, match="max_misfit"):
        refine_boundaries(y, [360], radius=60, cost="gaussian", max_misfit=4.0)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    cost=st.sampled_from(["lines", "gaussian"]),
    radius=st.integers(1, 30),
    min_size=st.integers(1, 10),
    picks=st.lists(st.integers(1, 298), min_size=1, max_size=8, unique=True),
)
def test_refined_change_points_stay_ordered_near_and_apart(seed, cost, radius, min_size, picks):
    """Each point moves at most ``radius``, the points stay sorted and unique, and a moved point
    leaves at least ``min_size`` steps to its neighbours."""
    y = np.random.RandomState(seed).normal(size=(300, 3))
    start = np.array(sorted(picks))
    refined = refine_boundaries(y, start, radius=radius, min_size=min_size, cost=cost)
    assert refined.size == start.size
    assert np.all(np.abs(refined - start) <= radius)
    assert np.all(np.diff(refined) > 0)
    moved = refined != start
    gaps = np.diff(np.concatenate([[0], refined, [300]]))
    assert np.all(gaps[:-1][moved] >= min_size) and np.all(gaps[1:][moved] >= min_size)


def test_two_state_signal_segmented_within_a_few_samples():
    seg = SpectralSegmenter(random_state=0).fit(two_state())
    assert seg.change_points_.size == 1
    assert abs(int(seg.change_points_[0]) - 350) <= 3
    assert seg.n_states_ == 2


def test_recurring_states_and_multidimensional_input():
    rng = np.random.RandomState(2)
    level = np.repeat([0.0, 4.0, 0.0, 4.0], 150)
    y = np.stack([level, -0.5 * level, np.zeros(600)], axis=1) + 0.2 * rng.normal(size=(600, 3))
    seg = SpectralSegmenter(random_state=0).fit(y)
    assert seg.labels_.shape == (600,)
    assert np.all(np.abs(seg.change_points_ - np.array([150, 300, 450])) <= 3)
    assert seg.labels_[50] == seg.labels_[350] and seg.labels_[200] == seg.labels_[500]


def test_labels_consistent_across_recordings():
    a, b = two_state(seed=0), two_state(n=500, change=200, seed=1)[::-1].copy()
    # n_states given: this checks the shared labels, not the eigengap
    seg = SpectralSegmenter(n_states=2, random_state=0).fit([a, b])
    assert seg.n_recordings_ == 2
    assert seg.labels_[0][0] == seg.labels_[1][-1]  # level 0 in both
    assert seg.labels_[0][-1] == seg.labels_[1][0]  # level 3 in both
    assert abs(int(seg.change_points_[1][0]) - 300) <= 3


def test_determinism_and_no_input_modification():
    _, y, _ = sp.datasets.paper_trajectory(random_state=4)
    copy = y.copy()
    a = SpectralSegmenter(random_state=3).fit(y)
    b = SpectralSegmenter(random_state=3).fit(y)
    assert np.array_equal(a.labels_, b.labels_)
    assert np.array_equal(y, copy)


def test_long_recording_uses_landmarks():
    rng = np.random.RandomState(0)
    y = np.repeat([0.0, 2.0, 0.0], 10_000) + 0.1 * rng.normal(size=30_000)
    seg = SpectralSegmenter(random_state=0).fit(y)
    assert seg.spectral_info_["landmarks"].size <= 1000
    for true in (10_000, 20_000):
        assert np.min(np.abs(seg.change_points_ - true)) <= 20
    assert sp.metrics.covering([10_000, 20_000], seg.change_points_, 30_000) > 0.9


@pytest.mark.parametrize(
    "kwargs, name",
    [({"scales": [1, 2, 3]}, "scales"), ({"scales": [5, 10]}, "scales"), ({"min_duration": 0}, "min_duration"),
     ({"n_states": 0}, "n_states")],
)
def test_bad_hyperparameters(kwargs, name):
    with pytest.raises(ValidationError, match=name):
        SpectralSegmenter(**kwargs).fit(two_state())


def test_bad_input():
    with pytest.raises(ValidationError, match="X"):
        SpectralSegmenter().fit(np.zeros(4))
    with pytest.raises(ValidationError, match="X"):
        SpectralSegmenter().fit(np.array([0.0, np.nan] * 10))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(8, 160))
def test_segmentation_invariants(seed, n):
    y = np.random.RandomState(seed).normal(size=(n, 2)).cumsum(axis=0)
    seg = SpectralSegmenter(random_state=0).fit(y)
    cps = seg.change_points_
    assert np.all(np.diff(cps) > 0) and np.all((cps > 0) & (cps < n))
    assert np.array_equal(labels_to_change_points(seg.labels_), cps)
    assert seg.segments_ == labels_to_segments(seg.labels_)


def test_prune_boundaries_keeps_real_and_drops_spurious():
    y = two_state(change=350)
    assert prune_boundaries(y, [150, 350, 500], radius=20).tolist() == [350]
    assert prune_boundaries(y, [], radius=20).size == 0
    with pytest.raises(ValidationError, match="alpha"):
        prune_boundaries(y, [350], radius=20, alpha=0.0)
    with pytest.raises(ValidationError, match="radius"):
        prune_boundaries(y, [350], radius=0)


def test_alpha_none_keeps_more_boundaries():
    _, y, _ = sp.datasets.paper_trajectory(random_state=7)
    pruned = SpectralSegmenter(random_state=0).fit(y).change_points_
    unpruned = SpectralSegmenter(alpha=None, random_state=0).fit(y).change_points_
    assert set(pruned.tolist()) <= set(unpruned.tolist()) or pruned.size < unpruned.size
    with pytest.raises(ValidationError, match="alpha"):
        SpectralSegmenter(alpha=2.0).fit(y)


def test_paper_trajectory_covering_beats_the_baseline():
    _, y, truth = sp.datasets.paper_trajectory(random_state=1)
    seg = SpectralSegmenter(random_state=0).fit(y)
    assert sp.metrics.covering(truth.change_points, seg.change_points_, y.size) > 0.75


def test_two_line_misfit_is_about_one_at_a_jump_and_large_on_smooth_motion():
    y = two_state(change=350)
    assert two_line_misfit(y, 345, radius=15) < 2.0
    t = np.arange(700)
    smooth = np.sin(2 * np.pi * t / 40)[:, None]
    assert two_line_misfit(smooth, 350, radius=15) > 10
    assert two_line_misfit(y, 345, radius=15, lo=343, hi=346) == np.inf  # too short to split
    with pytest.raises(ValidationError, match="change_point"):
        two_line_misfit(y, 0, radius=15)
    with pytest.raises(ValidationError, match="radius"):
        two_line_misfit(y, 345, radius=0)
