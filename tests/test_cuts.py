"""Tests of the nearest-neighbour graph cut (segmentation/cuts.py) against brute force and on known regimes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.neighbors import NearestNeighbors

from segpromp.exceptions import ValidationError
from segpromp.segmentation.cuts import (
    cut_profile,
    graph_cut_change_points,
    integrated_autocorrelation_time,
    split_statistic,
)


def exact_profile(h: np.ndarray, k: int, e: int) -> dict[str, np.ndarray]:
    """Crossings from explicit loops; their mean and variance over every assignment of
    ``s`` of the graph's nodes to the left part (the exact permutation distribution)."""
    m = h.shape[0]
    dist = np.linalg.norm(h[:, None] - h[None], axis=-1)
    edges = set()
    for i in range(m):
        eligible = [j for j in np.argsort(dist[i], kind="stable") if abs(j - i) > e]
        edges |= {(min(i, j), max(i, j)) for j in eligible[:k]}
    out = {name: np.zeros(m) for name in ("crossings", "expected", "variance")}
    for s in range(m):
        out["crossings"][s] = sum((i < s) != (j < s) for i, j in edges)
        counts = [
            sum((i in left) != (j in left) for i, j in edges)
            for left in map(set, itertools.combinations(range(m), s))
        ]
        out["expected"][s], out["variance"][s] = np.mean(counts), np.var(counts)
    return out


@given(
    seed=st.integers(0, 10_000),
    m=st.integers(8, 11),
    k=st.integers(1, 4),
    e=st.integers(0, 2),
)
@settings(max_examples=10, deadline=None)
def test_profile_matches_the_exact_permutation_distribution(seed: int, m: int, k: int, e: int) -> None:
    h = np.random.default_rng(seed).standard_normal((m, 2))
    got = cut_profile(h, n_neighbors=k, exclusion=e)
    want = exact_profile(h, k, e)
    for name in want:
        np.testing.assert_allclose(got[name], want[name], atol=1e-9, err_msg=name)


def test_neighbours_are_the_sklearn_ones() -> None:
    """Crossings of the split at s count the kNN edges with one end either side."""
    h = np.random.default_rng(1).standard_normal((30, 2))
    index = NearestNeighbors(n_neighbors=4).fit(h).kneighbors(h, return_distance=False)[:, 1:]
    s = 13
    edges = {(min(i, j), max(i, j)) for i in range(30) for j in index[i]}
    want = sum((i < s) != (j < s) for i, j in edges)
    assert cut_profile(h, n_neighbors=3)["crossings"][s] == want


def test_two_regimes_are_split_where_they_change() -> None:
    rng = np.random.default_rng(0)
    h = np.concatenate([rng.normal(0.0, 1.0, (150, 2)), rng.normal(3.0, 1.0, (250, 2))])
    cps, z = graph_cut_change_points(h, min_size=20)
    assert cps.tolist() == [150]
    assert z[0] > 10


def test_stationary_rows_rarely_give_a_change_point() -> None:
    """Exchangeable rows: the scan over all splits exceeds z = 3 in at most 1 case in 10."""
    found = [graph_cut_change_points(np.random.default_rng(seed).standard_normal((300, 3)), min_size=15)[0].size
             for seed in range(50)]
    assert np.mean(np.asarray(found) > 0) <= 0.1


def test_three_regimes_and_recurrence() -> None:
    """A, B, A: both changes, although the first and last regimes are alike (with a fixed
    inflation: the estimated one counts the B-to-A change inside a part as dependence)."""
    rng = np.random.default_rng(2)
    a1, b, a2 = rng.normal(0, 1, (200, 2)), rng.normal(4, 1, (200, 2)), rng.normal(0, 1, (200, 2))
    cps, _ = graph_cut_change_points(np.concatenate([a1, b, a2]), min_size=20, exclusion=3, inflation=1.0)
    assert cps.tolist() == [200, 400]


def test_thinning_keeps_the_change_within_one_step() -> None:
    rng = np.random.default_rng(3)
    h = np.concatenate([rng.normal(0, 1, (3001, 2)), rng.normal(3, 1, (2999, 2))])
    cps, z = graph_cut_change_points(h, min_size=100, exclusion=6, max_nodes=1000)
    assert abs(int(cps[np.argmax(z)]) - 3001) <= 6  # thinned to every 6th row


def test_inflation_and_threshold_make_it_more_conservative() -> None:
    rng = np.random.default_rng(4)
    h = np.concatenate([rng.normal(0, 1, (100, 2)), rng.normal(0.8, 1, (100, 2))])
    cps, z = graph_cut_change_points(h, min_size=10, threshold=-1e9, inflation=1.0)
    cps_inflated, z_inflated = graph_cut_change_points(h, min_size=10, threshold=-1e9, inflation=4.0)
    assert cps.tolist() == cps_inflated.tolist()
    np.testing.assert_allclose(z_inflated, z / 2.0)
    assert graph_cut_change_points(h, min_size=10, threshold=float(z.max()) + 1e-9, inflation=1.0)[0].size == 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"min_size": 0}, "min_size"),
        ({"min_size": 5, "exclusion": -1}, "exclusion"),
        ({"min_size": 5, "inflation": 0.5}, "inflation"),
        ({"min_size": 5, "n_neighbors": 0}, "n_neighbors"),
        ({"min_size": 5, "threshold": float("nan")}, "threshold"),
    ],
)
def test_bad_parameters(kwargs: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        graph_cut_change_points(np.zeros((50, 2)), **kwargs)


def test_bad_features() -> None:
    with pytest.raises(ValidationError, match="features"):
        cut_profile(np.array([[0.0], [np.inf], [1.0]]))
    with pytest.raises(ValidationError, match="exclusion"):
        cut_profile(np.zeros((5, 1)), exclusion=2)


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8])
def test_integrated_autocorrelation_time_of_ar1(phi: float) -> None:
    """AR(1) with coefficient φ: τ = (1 + φ) / (1 - φ)."""
    rng = np.random.default_rng(5)
    x = np.zeros((20_000, 2))
    noise = rng.standard_normal(x.shape)
    for t in range(1, x.shape[0]):
        x[t] = phi * x[t - 1] + noise[t]
    assert integrated_autocorrelation_time(x) == pytest.approx((1 + phi) / (1 - phi), rel=0.15)


def test_estimated_inflation_is_the_autocorrelation_time_within_the_regimes() -> None:
    """Rows repeated 4 times (like overlapping windows): τ ≈ 4, and z shrinks by about 2."""
    rng = np.random.default_rng(6)
    base = np.concatenate([rng.normal(0, 1, (60, 2)), rng.normal(1.5, 1, (60, 2))])
    h = np.repeat(base, 4, axis=0)
    _, z_fixed = graph_cut_change_points(h, min_size=20, exclusion=3, threshold=-1e9, inflation=1.0)
    cps, z_auto = graph_cut_change_points(h, min_size=20, exclusion=3, threshold=-1e9)
    within = np.concatenate([h[:240] - h[:240].mean(0), h[240:] - h[240:].mean(0)])
    assert 3.0 < integrated_autocorrelation_time(within) < 5.0
    assert cps[np.argmax(z_auto)] == 240
    assert z_auto.max() == pytest.approx(z_fixed.max() / np.sqrt(integrated_autocorrelation_time(within)))



def test_split_statistic_is_the_scan_statistic_at_that_split() -> None:
    rng = np.random.default_rng(8)
    h = np.concatenate([rng.normal(0, 1, (120, 2)), rng.normal(2, 1, (80, 2))])
    cps, z = graph_cut_change_points(h, min_size=10, exclusion=2)
    assert cps.size == 1 and abs(int(cps[0]) - 120) <= 2
    assert split_statistic(h, int(cps[0]), exclusion=2) == pytest.approx(z[0])
    assert split_statistic(h, 60, exclusion=2) < z[0]  # a split inside one regime is weaker
    assert split_statistic(h[:8], 4, exclusion=2) == -np.inf  # too short for a graph
    with pytest.raises(ValidationError, match="split"):
        split_statistic(h, 0)
