"""The contract every segmenter keeps, checked on each of them with the same inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation import PeakKMeansSegmenter, SpectralSegmenter
from segpromp.segmentation.base import labels_to_change_points, labels_to_segments


def _deep(**kw):
    pytest.importorskip("torch", reason="torch (extra segpromp[deep]) is not installed")
    from segpromp.segmentation import DeepSegmenter

    return DeepSegmenter(epochs=3, latent_dim=4, hidden_dim=8, verbose=False, **kw)


SEGMENTERS = {
    "peaks_kmeans": lambda **kw: PeakKMeansSegmenter(**kw),
    "spectral": lambda **kw: SpectralSegmenter(**kw),
    "deep": _deep,
    "deep_nearest_windows": lambda **kw: _deep(nearest_windows=True, **kw),
}


def recording(n: int = 600, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    x = np.where(t < n // 2, np.sin(2 * np.pi * t / 20), 3.0 + 0.2 * np.sin(2 * np.pi * t / 9))
    return np.column_stack([x, 0.5 * x]) + 0.05 * rng.standard_normal((n, 2))


@pytest.fixture(params=sorted(SEGMENTERS))
def make(request):
    return SEGMENTERS[request.param]


def _check_result(seg, n: int) -> None:
    cps = seg.change_points_
    assert seg.labels_.shape == (n,) and np.issubdtype(seg.labels_.dtype, np.integer)
    assert np.all(np.diff(cps) > 0) and np.all((cps > 0) & (cps < n))
    np.testing.assert_array_equal(cps, labels_to_change_points(seg.labels_))
    assert seg.segments_ == labels_to_segments(seg.labels_)
    assert seg.n_states_ == np.unique(seg.labels_).size
    assert seg.labels_[0] == 0  # states are numbered in order of appearance


def test_fit_returns_self_and_a_consistent_result(make) -> None:
    x = recording()
    seg = make(random_state=0)
    assert seg.fit(x) is seg
    _check_result(seg, x.shape[0])
    assert seg.n_recordings_ == 1


def test_same_seed_same_result_and_input_untouched(make) -> None:
    x = recording()
    copy = x.copy()
    a = make(random_state=4).fit(x)
    b = make(random_state=4).fit(x)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(x, copy)


def test_several_recordings_give_one_entry_each(make) -> None:
    xs = [recording(seed=1), recording(500, seed=2)]
    seg = make(random_state=0).fit(xs)
    assert seg.n_recordings_ == 2 and len(seg.labels_) == 2 and len(seg.change_points_) == 2
    assert [lab.shape[0] for lab in seg.labels_] == [600, 500]


@pytest.mark.parametrize("constant", [np.full(200, 3.0), np.zeros((200, 3)), np.full(1000, -2.0)])
def test_a_recording_without_variation_has_no_change_point(make, constant: np.ndarray) -> None:
    seg = make(random_state=0).fit(constant)
    assert seg.change_points_.size == 0 and seg.n_states_ == 1


@given(
    value=st.floats(-1e9, 1e9) | st.sampled_from([0.0, -0.0, 1e-300]),
    n_steps=st.integers(16, 1500),
    n_dims=st.integers(1, 4),
    n_recordings=st.integers(1, 3),
)
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_recordings_without_variation_never_have_change_points(make, value: float, n_steps: int, n_dims: int, n_recordings: int) -> None:
    constant = [np.full((n_steps + 7 * i, n_dims), value) for i in range(n_recordings)]
    seg = make(random_state=0).fit(constant if n_recordings > 1 else constant[0])
    change_points = seg.change_points_ if n_recordings > 1 else [seg.change_points_]
    assert all(cps.size == 0 for cps in change_points) and seg.n_states_ == 1


@pytest.mark.parametrize("name", ["spectral", "deep"])
@given(n_states=st.integers(2, 10), seed=st.integers(0, 3))
@settings(max_examples=6, deadline=None)
def test_a_requested_number_of_states_is_an_upper_bound_and_a_shortfall_warns(name: str, n_states: int, seed: int) -> None:
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seg = SEGMENTERS[name](n_states=n_states, random_state=seed).fit(recording(seed=seed))
    shortfall = [w for w in caught if "n_states_ is the number in the result" in str(w.message)]
    assert seg.n_states_ <= n_states
    assert bool(shortfall) == (seg.n_states_ < n_states)


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.array([1.0, np.nan, 2.0] * 20), "finite"),
        (np.array([[]]), "X"),
        (np.ones((3, 2, 2, 2)), "X"),
    ],
)
def test_bad_input_is_refused_with_a_clear_error(make, bad, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        make(random_state=0).fit(bad)
