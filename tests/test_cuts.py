"""Tests of the raw-window graph scan (segmentation/cuts.py) against brute force and on known regimes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation.cuts import (
    cut_profile,
    graph_cut_change_points,
    integrated_autocorrelation_time,
    split_statistic,
)


def brute_windows(x: np.ndarray, window: int, centres: np.ndarray) -> np.ndarray:
    """Windows of ``window`` steps centred at ``centres`` (clipped), channel means removed, by loops."""
    out = []
    for c in centres:
        idx = [min(max(c - window // 2 + i, 0), x.shape[0] - 1) for i in range(window)]
        win = x[idx]
        out.append((win - win.mean(axis=0)).ravel())
    return np.array(out)


def brute_profile(x: np.ndarray, window: int, step: int, k: int) -> dict[str, np.ndarray]:
    """The module's graph and moments from explicit loops: each edge's crossing probability is
    its share of all the positions an edge of its lag can take."""
    n = x.shape[0]
    queries, database = np.arange(0, n, step), np.arange(n)
    q_rows, db_rows = brute_windows(x, window, queries), brute_windows(x, window, database)
    edges: list[list[tuple[int, int]]] = []
    for q, row in zip(queries, q_rows):
        dist = np.linalg.norm(db_rows - row, axis=1)
        eligible = [int(j) for j in np.argsort(dist, kind="stable") if abs(int(j) - q) > window]
        edges.append([(min(q, j), max(q, j)) for j in eligible[:k]])
    out = {name: np.zeros(queries.size) for name in ("crossings", "expected", "variance")}
    for i, s in enumerate(queries):
        sd_per_query = []
        for query_edges in edges:
            sds = []
            for a, b in query_edges:
                out["crossings"][i] += a < s <= b
                d = b - a
                p = sum(lo < s <= lo + d for lo in range(n - d)) / (n - d)
                out["expected"][i] += p
                sds.append(np.sqrt(p * (1 - p)))
            sd_per_query.append(sum(sds))
        out["variance"][i] = sum(v**2 for v in sd_per_query)
    return out


@given(
    seed=st.integers(0, 10_000),
    n=st.integers(40, 60),
    window=st.integers(3, 6),
    step=st.integers(1, 3),
    k=st.integers(1, 3),
)
@settings(max_examples=10, deadline=None)
def test_profile_matches_brute_force(seed: int, n: int, window: int, step: int, k: int) -> None:
    x = np.random.default_rng(seed).standard_normal((n, 2))
    got = cut_profile(x, window=window, step=step, n_neighbors=k, n_points=window)
    want = brute_profile(x, window, step, k)
    np.testing.assert_array_equal(got["splits"], np.arange(0, n, step))
    for name in want:
        np.testing.assert_allclose(got[name], want[name], atol=1e-6, err_msg=name)
    np.testing.assert_allclose(got["z"], (want["expected"] - want["crossings"]) / np.sqrt(np.maximum(want["variance"], 1e-12)))


def test_null_mean_is_the_mean_over_random_placements_of_the_edges() -> None:
    """Placing every edge of a graph uniformly at random among the positions of its lag gives
    crossings whose average is ``expected``, and whose variance is at most ``variance``."""
    rng = np.random.default_rng(0)
    x = rng.standard_normal((80, 1))
    profile = cut_profile(x, window=5, step=4, n_neighbors=3, n_points=5)
    graph_lags = []
    queries = profile["splits"]
    rows, db = brute_windows(x, 5, queries), brute_windows(x, 5, np.arange(80))
    for q, row in zip(queries, rows):
        order = [int(j) for j in np.argsort(np.linalg.norm(db - row, axis=1), kind="stable") if abs(int(j) - q) > 5]
        graph_lags += [abs(j - q) for j in order[:3]]
    lags = np.array(graph_lags)
    draws = np.array([
        [np.sum((lo < s) & (s <= lo + lags)) for s in queries]
        for lo in (rng.integers(0, 80 - lags) for _ in range(4000))
    ])
    np.testing.assert_allclose(draws.mean(axis=0), profile["expected"], atol=0.15)
    assert np.all(draws.var(axis=0) <= profile["variance"] * 1.05 + 1e-9)


def stationary(kind: str, rng: np.random.Generator, n: int = 600) -> np.ndarray:
    t = np.arange(n)
    if kind == "white":
        return rng.standard_normal((n, 2))
    if kind == "ar1":
        x, e = np.zeros((n, 2)), rng.standard_normal((n, 2))
        for i in range(1, n):
            x[i] = 0.8 * x[i - 1] + e[i]
        return x
    return np.sin(2 * np.pi * t / 12 + rng.uniform(0, 2 * np.pi))[:, None] + 0.3 * rng.standard_normal((n, 1))


@pytest.mark.parametrize("kind", ["white", "ar1", "periodic"])
def test_stationary_signals_rarely_give_a_change_point(kind: str) -> None:
    """At most 1 recording in 10 of a stationary process gets a change point (z > 3)."""
    found = [
        graph_cut_change_points(stationary(kind, np.random.default_rng(seed)), window=12, min_size=50, step=3)[0].size
        for seed in range(30)
    ]
    assert np.mean(np.asarray(found) > 0) <= 0.1


def test_a_change_of_frequency_is_found_where_it_happens() -> None:
    t = np.arange(600)
    phase = np.cumsum(2 * np.pi * np.where(t < 350, 1 / 12, 1 / 7))
    x = np.sin(phase)[:, None] + 0.3 * np.random.default_rng(1).standard_normal((600, 1))
    cps, z = graph_cut_change_points(x, window=12, min_size=50, step=3)
    assert cps.size == 1 and abs(int(cps[0]) - 350) <= 6
    assert z[0] > 5


@pytest.mark.parametrize("seed", range(3))
def test_changes_of_shape_at_the_same_frequency(seed: int) -> None:
    """Sine, square, sawtooth of one period: both changes, within one window."""
    t = np.arange(900)
    phase = 2 * np.pi * t / 12
    x = np.where(t < 300, np.sin(phase), np.where(t < 600, np.sign(np.sin(phase)), 2 * ((t / 12) % 1) - 1))[:, None]
    x = x + 0.3 * np.random.default_rng(seed).standard_normal((900, 1))
    cps, z = graph_cut_change_points(x, window=12, min_size=50, step=3)
    assert len(cps) == 2
    assert abs(int(cps[0]) - 300) <= 12 and abs(int(cps[1]) - 600) <= 12
    assert np.all(z > 5)


def test_split_statistic_is_the_scan_statistic_at_that_split() -> None:
    t = np.arange(600)
    phase = np.cumsum(2 * np.pi * np.where(t < 350, 1 / 12, 1 / 7))
    x = np.sin(phase)[:, None] + 0.3 * np.random.default_rng(3).standard_normal((600, 1))
    cps, z = graph_cut_change_points(x, window=12, min_size=50, step=3)
    assert split_statistic(x, window=12, split=int(cps[0]), step=3) == pytest.approx(z[0])
    assert split_statistic(x, window=12, split=150, step=3) < 3  # inside one regime
    # a stretch of the recording: the same windows, a graph of its own
    assert split_statistic(x, window=12, split=int(cps[0]), lo=200, hi=500, step=3) > 3
    assert split_statistic(x, window=12, split=15, lo=0, hi=30, step=3) == -np.inf  # too short for a graph
    with pytest.raises(ValidationError, match="split"):
        split_statistic(x, window=12, split=0)


def test_inflation_is_the_autocorrelation_time_of_the_windows_within_the_parts() -> None:
    t = np.arange(600)
    phase = np.cumsum(2 * np.pi * np.where(t < 350, 1 / 12, 1 / 7))
    x = np.sin(phase)[:, None] + 0.3 * np.random.default_rng(4).standard_normal((600, 1))
    profile = cut_profile(x, window=12, step=3, n_points=12)
    row = int(np.argmin(np.abs(profile["splits"] - 351)))
    windows = brute_windows(x, 12, profile["splits"])
    a, b = windows[:row], windows[row:]
    tau = integrated_autocorrelation_time(np.concatenate([a - a.mean(0), b - b.mean(0)]))
    got = split_statistic(x, window=12, split=int(profile["splits"][row]), step=3, n_points=12)
    assert got == pytest.approx(profile["z"][row] / np.sqrt(tau))


def test_threshold_and_minimum_size() -> None:
    t = np.arange(600)
    phase = np.cumsum(2 * np.pi * np.where(t < 350, 1 / 12, 1 / 7))
    x = np.sin(phase)[:, None] + 0.3 * np.random.default_rng(5).standard_normal((600, 1))
    _, z = graph_cut_change_points(x, window=12, min_size=50, step=3)
    assert graph_cut_change_points(x, window=12, min_size=50, step=3, threshold=float(z.max()) + 1e-9)[0].size == 0
    cps, _ = graph_cut_change_points(x, window=12, min_size=280, step=3)
    assert np.all((cps >= 280) & (cps <= 320))  # both parts keep min_size steps


def test_long_signals_are_linked_to_a_thinned_database() -> None:
    t = np.arange(4000)
    phase = np.cumsum(2 * np.pi * np.where(t < 2500, 1 / 30, 1 / 17))
    x = np.sin(phase)[:, None] + 0.3 * np.random.default_rng(6).standard_normal((4000, 1))
    cps, _ = graph_cut_change_points(x, window=30, min_size=300, step=10, database_step=4)
    assert cps.size == 1 and abs(int(cps[0]) - 2500) <= 15


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"window": 12, "min_size": 0}, "min_size"),
        ({"window": 1, "min_size": 5}, "window"),
        ({"window": 12, "min_size": 5, "step": 0}, "step"),
        ({"window": 12, "min_size": 5, "n_neighbors": 0}, "n_neighbors"),
        ({"window": 12, "min_size": 5, "database_step": 0}, "database_step"),
        ({"window": 12, "min_size": 5, "threshold": float("nan")}, "threshold"),
    ],
)
def test_bad_parameters(kwargs: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        graph_cut_change_points(np.zeros((100, 2)), **kwargs)


def test_bad_signals() -> None:
    with pytest.raises(ValidationError, match="signal"):
        cut_profile(np.array([[0.0], [np.inf], [1.0]]), window=2)
    with pytest.raises(ValidationError, match="too short"):
        cut_profile(np.zeros((20, 1)), window=12)


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8])
def test_integrated_autocorrelation_time_of_ar1(phi: float) -> None:
    """AR(1) with coefficient φ: τ = (1 + φ) / (1 - φ)."""
    rng = np.random.default_rng(5)
    x = np.zeros((20_000, 2))
    noise = rng.standard_normal(x.shape)
    for t in range(1, x.shape[0]):
        x[t] = phi * x[t - 1] + noise[t]
    assert integrated_autocorrelation_time(x) == pytest.approx((1 + phi) / (1 - phi), rel=0.15)


def test_repeated_rows_have_the_autocorrelation_time_of_their_repetition() -> None:
    """Every row repeated 4 times (like overlapping windows): τ ≈ 4."""
    rows = np.repeat(np.random.default_rng(7).standard_normal((500, 2)), 4, axis=0)
    assert 3.0 < integrated_autocorrelation_time(rows) < 5.0
