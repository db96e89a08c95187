"""Tests of the boundary criterion: the minimum-description-length state path."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation.boundaries import change_point_penalty, minimum_description_path, segment_states, state_costs


def _runs(path: np.ndarray) -> list[int]:
    bounds = np.flatnonzero(np.diff(path)) + 1
    return np.diff(np.concatenate([[0], bounds, [path.size]])).tolist()


def _total(costs: np.ndarray, path: np.ndarray, penalty: float) -> float:
    return float(costs[np.arange(path.size), path].sum() + penalty * np.count_nonzero(np.diff(path)))


def _brute_force(costs: np.ndarray, penalty: float, min_length: int) -> float:
    n, k = costs.shape
    best = math.inf
    for path in itertools.product(range(k), repeat=n):
        path = np.asarray(path)
        if min(_runs(path)) >= min_length or len(_runs(path)) == 1:
            best = min(best, _total(costs, path, penalty))
    return best


@settings(max_examples=60, deadline=None)
@given(
    st.integers(2, 8), st.integers(1, 3), st.integers(1, 3), st.floats(0.0, 3.0),
    st.integers(0, 2**31 - 1),
)
def test_the_path_is_the_exact_minimum(n: int, k: int, m: int, penalty: float, seed: int) -> None:
    costs = np.random.default_rng(seed).exponential(1.0, (n, k))
    path = minimum_description_path(costs, penalty, m)
    runs = _runs(path)
    assert len(runs) == 1 or min(runs) >= m
    assert _total(costs, path, penalty) == pytest.approx(_brute_force(costs, penalty, m) if n >= 2 * m else costs.sum(axis=0).min())


def test_a_switch_is_kept_exactly_when_it_pays_its_penalty() -> None:
    costs = np.zeros((20, 2))
    costs[:10, 1] = 0.5  # the first half prefers state 0 by 0.5 a window: 5 in all
    costs[10:, 0] = 0.5
    assert _runs(minimum_description_path(costs, 4.9, 1)) == [10, 10]
    assert _runs(minimum_description_path(costs, 5.1, 1)) == [20]
    # a run shorter than min_length is never made, whatever it saves
    costs[4:6, 0] = 100.0
    assert 2 not in _runs(minimum_description_path(costs, 0.0, 3))


def test_the_penalty_is_the_code_length_of_a_change_point() -> None:
    assert change_point_penalty(1000, 10.0, 3) == pytest.approx(math.log(100) + math.log(2))
    assert change_point_penalty(1000, 10.0, 2) == pytest.approx(math.log(100))


def test_state_costs_are_mahalanobis_distances_over_tau() -> None:
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0.0, 1.0, (500, 2)), rng.normal(3.0, 1.0, (500, 2))])
    labels = np.repeat([0, 1], 500)
    (costs,) = state_costs([x], [labels], tau=2.0)
    # about ½ |x − μ|² / τ with the unit covariance; the other state costs ½ |3 (1, 1)|² / τ more on average
    assert np.mean(costs[:500, 0]) == pytest.approx(0.5 * 2 / 2.0, rel=0.15)
    assert np.mean(costs[:500, 1] - costs[:500, 0]) == pytest.approx(0.5 * 18 / 2.0, rel=0.15)


def test_costs_do_not_depend_on_units() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 3))
    labels = (np.arange(200) >= 100).astype(int)
    (a,) = state_costs([x], [labels], 1.0)
    (b,) = state_costs([1e6 * x + 5.0], [labels], 1.0)
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-9)


def test_segment_states_absorbs_flicker_and_keeps_real_changes() -> None:
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.normal(0.0, 1.0, (300, 4)), rng.normal(2.0, 1.0, (300, 4))])
    noisy = (np.arange(600) >= 300).astype(int)
    flip = rng.random(600) < 0.1
    noisy[flip] = 1 - noisy[flip]
    (path,), beta = segment_states([x], [noisy], tau=1.0, min_length=1)
    assert beta == pytest.approx(math.log(600))
    assert np.flatnonzero(np.diff(path)).size == 1 and abs(int(np.flatnonzero(np.diff(path))[0]) + 1 - 300) <= 5


def test_bad_input() -> None:
    with pytest.raises(ValidationError, match="costs"):
        minimum_description_path(np.zeros(5), 1.0, 1)
    with pytest.raises(ValidationError, match="penalty"):
        minimum_description_path(np.zeros((5, 2)), -1.0, 1)
    with pytest.raises(ValidationError, match="min_length"):
        minimum_description_path(np.zeros((5, 2)), 1.0, 0)
    with pytest.raises(ValidationError, match="costs"):
        minimum_description_path(np.full((5, 2), np.nan), 1.0, 1)
    with pytest.raises(ValidationError, match="tau"):
        segment_states([np.zeros((5, 2))], [np.zeros(5, dtype=int)], tau=0.5)
    with pytest.raises(ValidationError, match="one row per window"):
        segment_states([np.zeros((5, 2))], [np.zeros(4, dtype=int)], tau=1.0)
