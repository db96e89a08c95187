import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import segpromp.segmentation as seg
from segpromp.exceptions import ValidationError
from segpromp.segmentation.base import (
    BaseSegmenter,
    change_points_to_labels,
    labels_to_change_points,
    labels_to_segments,
    merge_short_segments,
    relabel_in_order_of_appearance,
)

label_arrays = st.lists(st.integers(0, 3), min_size=1, max_size=60).map(np.array)


def test_labels_to_change_points_and_segments_reference():
    labels = np.array([2, 2, 0, 0, 0, 2, 1])
    assert labels_to_change_points(labels).tolist() == [2, 5, 6]
    assert labels_to_segments(labels) == [(0, 2, 2), (2, 5, 0), (5, 6, 2), (6, 7, 1)]


def test_change_points_to_labels_reference():
    assert change_points_to_labels([2, 5], 7).tolist() == [0, 0, 1, 1, 1, 2, 2]
    assert change_points_to_labels([], 3).tolist() == [0, 0, 0]


@pytest.mark.parametrize("cps", [[0], [7], [3, 3], [5, 2], [1.5]])
def test_change_points_to_labels_rejects_bad_points(cps):
    with pytest.raises(ValidationError, match="change_points"):
        change_points_to_labels(cps, 7)


def test_relabel_in_order_of_appearance():
    assert relabel_in_order_of_appearance([5, 5, 2, 7, 2, 5]).tolist() == [0, 0, 1, 2, 1, 0]


@pytest.mark.parametrize("bad", [[], [[1, 2]], [0.5, 1.0], ["a"]])
def test_label_helpers_reject_bad_labels(bad):
    with pytest.raises(ValidationError, match="labels"):
        labels_to_change_points(bad)


def test_merge_short_segments_reference():
    labels = np.array([0] * 10 + [1] * 2 + [0] * 10 + [2] * 3 + [3] * 8)
    merged = merge_short_segments(labels, 4)
    # the 2-run joins its (equal) neighbours; the 3-run joins the longer left run
    assert merged.tolist() == [0] * 25 + [3] * 8
    assert labels.tolist()[10] == 1  # input untouched


def test_merge_short_segments_all_short_is_one_run():
    assert np.unique(merge_short_segments(np.array([0, 1, 2, 3, 4]), 10)).size == 1


def test_merge_short_segments_rejects_negative():
    with pytest.raises(ValidationError, match="min_duration"):
        merge_short_segments([0, 1], -1)


@settings(max_examples=60, deadline=None)
@given(label_arrays, st.integers(0, 12))
def test_merge_short_segments_invariants(labels, min_duration):
    merged = merge_short_segments(labels, min_duration)
    segments = labels_to_segments(merged)
    lengths = [b - a for a, b, _ in segments]
    if len(segments) > 1:
        assert min(lengths) >= min_duration
    assert set(np.unique(merged)) <= set(np.unique(labels))


@settings(max_examples=60, deadline=None)
@given(label_arrays)
def test_round_trip_invariants(labels):
    cps = labels_to_change_points(labels)
    assert np.all(np.diff(cps) > 0) and np.all((cps > 0) & (cps < labels.size))
    segs = labels_to_segments(labels)
    assert segs[0][0] == 0 and segs[-1][1] == labels.size
    assert all(a == b for (_, a, _), (b, _, _) in zip(segs[:-1], segs[1:]))
    same = change_points_to_labels(cps, labels.size)
    assert np.array_equal(labels_to_change_points(same), cps)


class _Halves(BaseSegmenter):
    """Splits every recording in the middle; first half state 7, second half state 3."""

    def _fit_labels(self, recordings):
        return [np.where(np.arange(r.shape[0]) < r.shape[0] // 2, 7, 3) for r in recordings]


def test_base_contract_single_and_list():
    one = _Halves().fit(np.zeros(10))
    assert one.change_points_.tolist() == [5]
    assert one.labels_.tolist() == [0] * 5 + [1] * 5
    assert one.segments_ == [(0, 5, 0), (5, 10, 1)]
    assert one.n_recordings_ == 1 and one.n_states_ == 2
    many = _Halves().fit([np.zeros((10, 2)), np.zeros((6, 2))])
    assert many.n_recordings_ == 2
    assert [c.tolist() for c in many.change_points_] == [[5], [3]]
    assert many.labels_[1].tolist() == [0, 0, 0, 1, 1, 1]
    assert np.array_equal(_Halves().fit_predict(np.zeros(4)), [0, 0, 1, 1])


@pytest.mark.parametrize("bad", [np.array([1.0, np.nan, 2.0]), np.zeros((2, 2, 2, 2)), [np.zeros((5, 2)), np.zeros((5, 3))], [1.0]])
def test_base_rejects_bad_input(bad):
    with pytest.raises(ValidationError, match="X"):
        _Halves().fit(bad)


def test_package_exports_and_lazy_deep():
    assert set(seg.__all__) >= {"BaseSegmenter", "PeakKMeansSegmenter", "SpectralSegmenter", "DeepSegmenter", "metrics"}
    with pytest.raises(AttributeError):
        seg.NoSuchSegmenter
