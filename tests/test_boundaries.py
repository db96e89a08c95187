"""Tests of the boundary criterion: the phases of minimum description length over the window states and nearest windows, named by type."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation.boundaries import _kt_code_length, _regime_bounds, _regime_types, change_point_cost, nearest_rows, regime_paths


def _kt(counts: list[float]) -> float:
    k = len(counts)
    return math.lgamma(sum(counts) + k / 2) - math.lgamma(k / 2) - sum(math.lgamma(c + 0.5) - math.lgamma(0.5) for c in counts)


def _regimes_code_length(path: np.ndarray, stops: list[int], k: int, tau: float, beta: float) -> float:
    starts = [0] + stops[:-1]
    return beta * (len(stops) - 1) + sum(_kt([np.count_nonzero(path[a:b] == s) / tau for s in range(k)]) for a, b in zip(starts, stops))


def _bounds(labels: np.ndarray) -> list[int]:
    return (np.flatnonzero(np.diff(labels)) + 1).tolist()


@settings(max_examples=80, deadline=None)
@given(st.lists(st.integers(0, 2), min_size=1, max_size=12), st.floats(0.3, 4.0), st.floats(0.0, 4.0), st.integers(1, 4))
def test_the_regimes_are_the_exact_minimum_of_the_code_length(path: list[int], tau: float, beta: float, m: int) -> None:
    path_ = np.asarray(path)
    k = 3
    starts, stops, _ = _regime_bounds(path_, k, tau, beta, m)
    assert starts[0] == 0 and stops[-1] == path_.size and np.array_equal(starts[1:], stops[:-1])
    assert len(stops) == 1 or np.min(stops - starts) >= m  # every regime at least m rows
    switches = _bounds(path_)
    assert set(stops[:-1].tolist()) <= set(switches)  # a regime starts where the state changes
    allowed = [
        sorted(cut) + [path_.size]
        for r in range(len(switches) + 1) for cut in itertools.combinations(switches, r)
        if np.min(np.diff([0, *sorted(cut), path_.size])) >= min(m, path_.size)
    ]
    brute = min(_regimes_code_length(path_, stops_, k, tau, beta) for stops_ in allowed)
    assert _regimes_code_length(path_, stops.tolist(), k, tau, beta) == pytest.approx(brute, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.3, 4.0), st.floats(0.0, 4.0), st.integers(1, 3), st.booleans())
def test_the_search_is_exact_for_any_symbols_and_code(seed: int, tau: float, beta: float, m: int, paired: bool) -> None:
    # rows emitting a distribution over symbols (soft counts), coded by KT or by one KT per pair of
    # symbols (a code of another alphabet, whose regret bound the caller gives)
    rng = np.random.default_rng(seed)
    path = rng.integers(0, 3, size=int(rng.integers(1, 11)))
    symbols = rng.dirichlet(np.ones(4), size=path.size)
    code = (lambda c: _kt_code_length(c.reshape(c.shape[:-1] + (2, 2))).sum(-1)) if paired else _kt_code_length
    regret = 2 * float(_kt_code_length(np.array([path.size / tau, 0.0]))) if paired else None
    starts, stops, cumulative = _regime_bounds(path, 3, tau, beta, m, symbols, code, regret)
    assert np.allclose(cumulative[-1], symbols.sum(axis=0))

    def length(stops_: list[int]) -> float:
        edges = [0, *stops_]
        return beta * (len(stops_) - 1) + sum(float(code(symbols[a:b].sum(axis=0) / tau)) for a, b in zip(edges[:-1], edges[1:]))

    switches = _bounds(path)
    allowed = [
        sorted(cut) + [path.size]
        for r in range(len(switches) + 1) for cut in itertools.combinations(switches, r)
        if np.min(np.diff([0, *sorted(cut), path.size])) >= min(m, path.size)
    ]
    assert length(stops.tolist()) == pytest.approx(min(length(s) for s in allowed), abs=1e-9)


def _unpruned_regime_cost(path: np.ndarray, k: int, tau: float, beta: float, m: int) -> float:
    """The least regime code length by the dynamic programme without pruning (the reference)."""
    bounds = np.concatenate([[0], np.flatnonzero(np.diff(path)) + 1, [path.size]])
    best = [-beta]
    for j in range(1, bounds.size):
        options = [
            best[i] + _kt([np.count_nonzero(path[bounds[i] : bounds[j]] == s) / tau for s in range(k)]) + beta
            for i in range(j) if bounds[j] - bounds[i] >= m
        ]
        best.append(min(options, default=math.inf))
    return best[-1]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.5, 3.0), st.integers(1, 6))
def test_pruning_keeps_the_regimes_exact_on_long_paths(seed: int, tau: float, m: int) -> None:
    rng = np.random.default_rng(seed)
    # regimes of alternating states, some of one state: where pruning matters
    parts = [rng.choice(3, size=int(rng.integers(1, 6))).repeat(int(rng.integers(1, 5))) for _ in range(int(rng.integers(3, 12)))]
    path = np.concatenate([np.tile(p, int(rng.integers(1, 8))) for p in parts])
    beta = math.log(max(2.0, path.size / tau))
    starts, stops, _ = _regime_bounds(path, 3, tau, beta, m)
    assert _regimes_code_length(path, stops.tolist(), 3, tau, beta) == pytest.approx(_unpruned_regime_cost(path, 3, tau, beta, m), abs=1e-9)


def test_a_fast_alternation_is_one_phase_and_a_lasting_change_is_kept() -> None:
    texture = np.tile([0, 0, 0, 1, 1, 1], 30)  # runs of 3 rows: faster than the phases
    path = np.concatenate([np.full(200, 2), texture, np.full(200, 2), np.full(200, 0)])
    (named,) = regime_paths([path], tau=1.5)
    assert _bounds(named) == [200, 200 + texture.size, 400 + texture.size]
    # the hold before and after the texture recurs: one type; the texture and the last hold are others
    assert named[0] == named[300 + texture.size] and len({named[0], named[250], named[-1]}) == 3
    # a boundary that costs more keeps fewer; one that costs nothing still leaves the texture whole,
    # which is shorter to code as one distribution than as 60 runs
    counts = [len(_bounds(regime_paths([path], tau=1.5, penalty=c)[0])) for c in (0.0, 1.0, 30.0)]
    assert counts[0] >= counts[1] >= counts[2] and counts[2] < 3


def test_neighbouring_phases_that_share_their_most_frequent_state_stay_apart() -> None:
    """Two textures, both mostly state 0, one with 1 and one with 2: two phases, not one."""
    a, b = np.tile([0, 0, 0, 0, 1, 1], 40), np.tile([0, 0, 0, 0, 2, 2], 40)
    (named,) = regime_paths([np.concatenate([a, b])], tau=1.0)
    (bound,) = _bounds(named)
    assert a.size <= bound <= a.size + 4  # the run of 0 where they meet may go to either


def test_a_phase_gets_the_same_name_in_every_recording() -> None:
    a = np.concatenate([np.full(100, 0), np.full(100, 1)])
    b = np.concatenate([np.full(150, 1), np.full(50, 2)])
    named_a, named_b = regime_paths([a, b], tau=2.0)
    assert _bounds(named_a) == [100] and _bounds(named_b) == [150]
    assert named_a[150] == named_b[0]  # state 1's phase in both
    assert len({named_a[0], named_a[150], named_b[-1]}) == 3


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 6), st.floats(0.5, 3.0))
def test_never_more_phase_types_than_states(seed: int, k: int, tau: float) -> None:
    rng = np.random.default_rng(seed)
    states = [rng.integers(0, k, size=int(rng.integers(1, 300))).repeat(int(rng.integers(1, 4))) for _ in range(3)]
    named = regime_paths(states, tau=tau, penalty=float(rng.uniform(0.0, 2.0)))
    assert all(lab.shape == s.shape for lab, s in zip(named, states))
    n_states = int(max(s.max() for s in states)) + 1
    assert np.unique(np.concatenate(named)).size <= n_states


def test_types_merge_exactly_while_the_code_shortens() -> None:
    """The types' code length ``Σ KT(pooled) + R log T`` at the result is below every single further merge."""
    rng = np.random.default_rng(3)
    counts = np.concatenate([rng.multinomial(40, p, size=4) for p in ([0.5, 0.5, 0, 0], [0, 0, 0.5, 0.5], [0.3, 0.0, 0.7, 0.0])]).astype(float)
    types = _regime_types(counts, max_types=4)

    def code(t: np.ndarray) -> float:
        return sum(_kt(counts[t == g].sum(axis=0).tolist()) for g in np.unique(t)) + counts.shape[0] * math.log(np.unique(t).size)

    # the three kinds of regime are found
    assert np.unique(types).size == 3 and all(np.unique(types[i : i + 4]).size == 1 for i in (0, 4, 8))
    for a, b in itertools.combinations(np.unique(types), 2):
        assert code(np.where(types == b, a, types)) > code(types)


def test_a_change_point_costs_its_position() -> None:
    assert change_point_cost(1000, 10.0) == pytest.approx(math.log(100))
    assert change_point_cost(1000, 10.0, penalty=2.0) == pytest.approx(2 * math.log(100))
    assert change_point_cost(3, 10.0) == pytest.approx(math.log(2))  # at least one bit: two positions


def _neighbour_code_length(neighbours: np.ndarray, a: int, b: int, tau: float, exclusion: int) -> float:
    """The module docstring's ``N_r`` of regime ``[a, b)``, written out row by row (the reference): one draw per
    ``exclusion`` rows, or per ``tau`` where that is longer."""
    n, size, draw = neighbours.size, b - a, max(tau, exclusion)
    rows = range(a, b)
    inside = [i for i in rows if a <= neighbours[i] < b]
    exchangeable = len(inside) * math.log(size)
    harmonic = sum(1.0 / d for d in range(1, size + 1))
    local = sum(math.log(2.0) + math.log(harmonic) + math.log(abs(int(neighbours[i]) - i) - exclusion + 1) for i in inside)
    outside = (size - len(inside)) * math.log(max(n - size, 1))
    return _kt([len(inside) / draw, (size - len(inside)) / draw]) + (min(exchangeable, local) + outside) / draw + math.log(2.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.3, 4.0), st.floats(0.0, 4.0), st.integers(1, 3), st.integers(1, 3))
def test_the_search_with_neighbours_is_the_exact_minimum(seed: int, tau: float, beta: float, m: int, exclusion: int) -> None:
    rng = np.random.default_rng(seed)
    path = rng.integers(0, 3, size=int(rng.integers(2 * exclusion, 13)))
    n = path.size
    neighbours = np.array([rng.choice([j for j in range(n) if abs(j - i) >= exclusion]) for i in range(n)])
    starts, stops, _ = _regime_bounds(path, 3, tau, beta, m, neighbours=neighbours, exclusion=exclusion)

    def length(stops_: list[int]) -> float:
        edges = [0, *stops_]
        return beta * (len(stops_) - 1) + sum(
            _kt([np.count_nonzero(path[a:b] == s) / tau for s in range(3)]) + _neighbour_code_length(neighbours, a, b, tau, exclusion)
            for a, b in zip(edges[:-1], edges[1:])
        )

    switches = _bounds(path)
    allowed = [
        sorted(cut) + [n]
        for r in range(len(switches) + 1) for cut in itertools.combinations(switches, r)
        if np.min(np.diff([0, *sorted(cut), n])) >= min(m, n)
    ]
    assert length(stops.tolist()) == pytest.approx(min(length(s) for s in allowed), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 6), st.integers(1, 4))
def test_nearest_rows_are_the_nearest_beyond_the_exclusion(seed: int, exclusion: int, dims: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(int(rng.integers(2 * exclusion, 40)), dims))
    nearest = nearest_rows(x, exclusion)
    distance = np.linalg.norm(x[:, None] - x[None], axis=-1)
    lags = np.abs(np.arange(len(x))[:, None] - np.arange(len(x))[None])
    distance[lags < exclusion] = np.inf
    assert np.all(np.abs(nearest - np.arange(len(x))) >= exclusion)
    assert np.allclose(distance[np.arange(len(x)), nearest], distance.min(axis=1))
    assert nearest_rows(x[: 2 * exclusion - 1], exclusion) is None  # some row has every other within reach


def _texture_features(rng: np.random.Generator, states: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Rows whose first column tells the states apart and whose second is ``shift``, both with noise."""
    return np.column_stack([3.0 * states, shift]) + rng.normal(size=(states.size, 2))


def test_neighbours_tell_apart_phases_that_share_their_states() -> None:
    """Two phases pass through states 0 and 1 in the same shares; their windows differ in another feature."""
    rng = np.random.default_rng(0)
    states = np.arange(400) % 2
    features = _texture_features(rng, states, np.where(np.arange(400) < 200, 0.0, 3.0))
    (alone,) = regime_paths([states], tau=2.5, min_length=5)
    (both,) = regime_paths([states], tau=2.5, min_length=5, neighbours=[nearest_rows(features, 5)], exclusion=5)
    assert _bounds(alone) == []  # the states see one texture
    (bound,) = _bounds(both)
    assert abs(bound - 200) <= 5


def test_neighbours_do_not_cut_a_drift() -> None:
    """One texture whose other feature drifts: every window is nearest to windows close in time, one phase."""
    rng = np.random.default_rng(1)
    states = np.arange(400) % 2
    features = _texture_features(rng, states, np.linspace(0.0, 40.0, 400))
    (both,) = regime_paths([states], tau=2.5, min_length=5, neighbours=[nearest_rows(features, 5)], exclusion=5)
    assert _bounds(both) == []


def test_neighbouring_regimes_keep_their_boundary_in_their_names() -> None:
    """Alike state counts pool into one type, unless the regimes are neighbours; then only to respect max_types."""
    counts = np.array([[10.0, 10.0], [10.0, 10.0], [10.0, 10.0]])
    assert np.unique(_regime_types(counts, max_types=2)).size == 1
    types = _regime_types(counts, max_types=2, apart=np.array([1, 2]))
    assert types[0] != types[1] and types[1] != types[2] and types[0] == types[2]
    assert np.unique(_regime_types(counts, max_types=1, apart=np.array([1, 2]))).size == 1


def test_regime_paths_bad_input() -> None:
    with pytest.raises(ValidationError, match="tau"):
        regime_paths([np.zeros(5, dtype=int)], tau=0.0)
    with pytest.raises(ValidationError, match="penalty"):
        regime_paths([np.zeros(5, dtype=int)], tau=1.0, penalty=-1.0)
    with pytest.raises(ValidationError, match="min_length"):
        regime_paths([np.zeros(5, dtype=int)], tau=1.0, min_length=0)
    with pytest.raises(ValidationError, match="states"):
        regime_paths([np.array([0, -1, 1])], tau=1.0)
    with pytest.raises(ValidationError, match="states"):
        regime_paths([np.array([0.5, 1.0])], tau=1.0)
    with pytest.raises(ValidationError, match="states"):
        regime_paths([], tau=1.0)
    with pytest.raises(ValidationError, match="neighbours"):
        regime_paths([np.zeros(5, dtype=int)], tau=1.0, neighbours=[np.arange(5)], exclusion=1)  # each its own
    with pytest.raises(ValidationError, match="neighbours"):
        regime_paths([np.zeros(5, dtype=int)], tau=1.0, neighbours=[np.array([4, 4, 0, 0, 0])], exclusion=3)  # too close
    with pytest.raises(ValidationError, match="neighbours"):
        regime_paths([np.zeros(5, dtype=int)], tau=1.0, neighbours=[])
