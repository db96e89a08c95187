"""Tests of the boundary criterion: the minimum-description-length state path and its regimes."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation.boundaries import (
    _regime_bounds, change_point_penalty, minimum_description_path, regime_paths, segment_states, state_costs,
)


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


def test_unscored_ends_take_the_state_that_continues_the_path() -> None:
    """Rows that read padding (distorted, here: like another state) do not open a phase of their own."""
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.normal(0.0, 0.3, (300, 3)), rng.normal(3.0, 0.3, (300, 3))])
    x[:6] += 6.0  # the first 6 rows look like nothing else
    labels = [np.where(np.arange(600) < 6, 2, (np.arange(600) >= 300).astype(int))]
    (scored,), _ = segment_states([x], labels, tau=1.0, min_length=3)
    assert (np.flatnonzero(np.diff(scored)) + 1).tolist() == [6, 300]
    (unscored,), _ = segment_states([x], labels, tau=1.0, min_length=3, unscored=6)
    assert (np.flatnonzero(np.diff(unscored)) + 1).tolist() == [300] and unscored[0] == 0
    with pytest.raises(ValidationError, match="unscored"):
        segment_states([x], labels, tau=1.0, unscored=-1)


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


def _kt(counts: list[float]) -> float:
    k = len(counts)
    return math.lgamma(sum(counts) + k / 2) - math.lgamma(k / 2) - sum(math.lgamma(c + 0.5) - math.lgamma(0.5) for c in counts)


def _regimes_code_length(path: np.ndarray, stops: list[int], k: int, tau: float, beta: float) -> float:
    starts = [0] + stops[:-1]
    return beta * (len(stops) - 1) + sum(_kt([np.count_nonzero(path[a:b] == s) / tau for s in range(k)]) for a, b in zip(starts, stops))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 2), min_size=1, max_size=12), st.floats(0.3, 4.0), st.floats(0.0, 4.0))
def test_the_regimes_are_the_exact_minimum_of_the_code_length(path: list[int], tau: float, beta: float) -> None:
    path_ = np.asarray(path)
    k = 3
    starts, stops, _ = _regime_bounds(path_, k, tau, beta)
    assert starts[0] == 0 and stops[-1] == path_.size and np.array_equal(starts[1:], stops[:-1])
    switches = (np.flatnonzero(np.diff(path_)) + 1).tolist()
    assert set(stops[:-1].tolist()) <= set(switches)  # a regime starts where the state changes
    brute = min(
        _regimes_code_length(path_, sorted(cut) + [path_.size], k, tau, beta)
        for r in range(len(switches) + 1) for cut in itertools.combinations(switches, r)
    )
    assert _regimes_code_length(path_, stops.tolist(), k, tau, beta) == pytest.approx(brute, abs=1e-9)


def test_a_fast_alternation_is_one_regime_and_a_lasting_change_is_kept() -> None:
    texture = np.tile([0, 0, 0, 1, 1, 1], 30)  # runs of 3 rows: faster than the phases
    path = np.concatenate([np.full(200, 2), texture, np.full(200, 2), np.full(200, 0)])
    (named,) = regime_paths([path], tau=1.5)
    bounds = (np.flatnonzero(np.diff(named)) + 1).tolist()
    assert bounds == [200, 200 + texture.size, 400 + texture.size]
    assert named[250] in (0, 1) and named[0] == 2 and named[-1] == 0  # each regime named after its most frequent state
    # with regimes of one draw per row the alternation stays apart only where coding it apart is shorter
    (every_switch,) = regime_paths([path], tau=1.5, penalty=0.0)
    assert np.flatnonzero(np.diff(every_switch)).size >= 3


def test_regimes_keep_the_state_names_across_recordings() -> None:
    a = np.concatenate([np.full(100, 0), np.full(100, 1)])
    b = np.concatenate([np.full(150, 1), np.full(50, 2)])
    named = regime_paths([a, b], tau=2.0)
    np.testing.assert_array_equal(named[0], a)
    np.testing.assert_array_equal(named[1], b)


def test_regime_paths_bad_input() -> None:
    with pytest.raises(ValidationError, match="tau"):
        regime_paths([np.zeros(5, dtype=int)], tau=0.0)
    with pytest.raises(ValidationError, match="penalty"):
        regime_paths([np.zeros(5, dtype=int)], tau=1.0, penalty=-1.0)
    with pytest.raises(ValidationError, match="paths"):
        regime_paths([np.array([0, -1, 1])], tau=1.0)


def _unpruned_regime_cost(path: np.ndarray, k: int, tau: float, beta: float) -> float:
    """The least regime code length by the dynamic programme without pruning (the reference)."""
    bounds = np.concatenate([[0], np.flatnonzero(np.diff(path)) + 1, [path.size]])
    best = [-beta]
    for j in range(1, bounds.size):
        best.append(min(best[i] + _kt([np.count_nonzero(path[bounds[i] : bounds[j]] == s) / tau for s in range(k)]) + beta for i in range(j)))
    return best[-1]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.5, 3.0))
def test_pruning_keeps_the_regimes_exact_on_long_paths(seed: int, tau: float) -> None:
    rng = np.random.default_rng(seed)
    # regimes of alternating states, some of one state: where pruning matters
    parts = [rng.choice(3, size=int(rng.integers(1, 6))).repeat(int(rng.integers(1, 5))) for _ in range(int(rng.integers(3, 12)))]
    path = np.concatenate([np.tile(p, int(rng.integers(1, 8))) for p in parts])
    beta = math.log(max(2.0, path.size / tau))
    starts, stops, _ = _regime_bounds(path, 3, tau, beta)
    assert _regimes_code_length(path, stops.tolist(), 3, tau, beta) == pytest.approx(_unpruned_regime_cost(path, 3, tau, beta), abs=1e-9)
