import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation.metrics import adjusted_rand, covering, f1_score


def test_covering_reference_examples():
    # TCPDBench/TSSB doctests, one annotator each, and hand computations
    assert covering([10, 20], [10, 20], 45) == 1.0
    # true {0..9},{10..44}; pred one segment: (10*10/45 + 35*35/45) / 45
    assert covering([10], [], 45) == pytest.approx((10 * 10 / 45 + 35 * 35 / 45) / 45)
    # true [0,4),[4,6) by pred [0,3),[3,6): 4*max(3/4, 1/6) + 2*max(0, 2/3)
    assert covering([4], [3], 6) == pytest.approx((4 * 0.75 + 2 * (2 / 3)) / 6)
    assert covering([], [1, 2, 3], 6) == pytest.approx(3 / 6)


def test_covering_ignores_zero_and_duplicates():
    assert covering([0, 10], [10, 10, 0], 30) == 1.0


def test_f1_reference_examples():
    # perfect, with index 0 counted on both sides
    assert f1_score([10, 20], [10, 20], 100) == 1.0
    # margin int(0.01*100)=1: 11 matches 10, 25 does not match 20
    # P = |{0,10}| / |{0,11,25}| = 2/3, R = 2/3
    assert f1_score([10, 20], [11, 25], 100) == pytest.approx(2 / 3)
    # no predictions: P = 1/1, R = 1/3 -> F = 0.5
    assert f1_score([10, 20], [], 100) == pytest.approx(0.5)
    # one prediction may match only one true point: {10, 11} vs {10}, margin 5
    assert f1_score([10, 11], [10], 1000, margin=0.005) == pytest.approx(2 * 1 * (2 / 3) / (1 + 2 / 3))


def test_f1_margin_is_floor_of_fraction():
    assert f1_score([50], [52], 199, margin=0.01) < 1.0  # int(1.99) = 1
    assert f1_score([50], [52], 200, margin=0.01) == 1.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 99), max_size=8), st.lists(st.integers(1, 99), max_size=8))
def test_scores_in_unit_interval_and_perfect_on_self(true, pred):
    for score in (covering(true, pred, 100), f1_score(true, pred, 100)):
        assert 0.0 < score <= 1.0
    assert covering(true, true, 100) == pytest.approx(1.0)
    assert f1_score(true, true, 100) == 1.0


@pytest.mark.parametrize("bad", [[-1], [100], [1.5], [np.nan]])
def test_metrics_reject_bad_change_points(bad):
    with pytest.raises(ValidationError, match="pred_cps"):
        covering([10], bad, 100)
    with pytest.raises(ValidationError, match="pred_cps"):
        f1_score([10], bad, 100)


def test_metrics_reject_bad_n_and_margin():
    with pytest.raises(ValidationError, match="n"):
        covering([1], [1], 0)
    with pytest.raises(ValidationError, match="margin"):
        f1_score([1], [1], 10, margin=-0.1)


def test_adjusted_rand():
    assert adjusted_rand([0, 0, 1, 1], [5, 5, 3, 3]) == 1.0
    assert adjusted_rand([0, 0, 1, 1], [0, 1, 0, 1]) < 0.0
    with pytest.raises(ValidationError, match="same length"):
        adjusted_rand([0, 1], [0, 1, 1])
    with pytest.raises(ValidationError, match="1-D"):
        adjusted_rand([], [])
