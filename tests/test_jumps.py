"""Tests of the jump scan (segmentation/jumps.py): its formula, its null, its detections, its model check."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import digamma
from scipy.stats import chi2

from segpromp.datasets import paper_trajectory
from segpromp.exceptions import ValidationError
from segpromp.segmentation.jumps import jump_scan, jump_statistic
from segpromp.segmentation.metrics import covering


def brute_statistic(x: np.ndarray, c: int, r: int, degree: int) -> float:
    """G(c) from np.polyfit residuals, one channel at a time, over its exact null mean per
    degree of freedom (the mean of log χ² is log 2 + digamma(ν / 2))."""

    def variance(part: np.ndarray) -> float:
        t = np.arange(part.size, dtype=float)
        fit = np.polyval(np.polyfit(t, part, degree), t)
        return float(np.mean((part - fit) ** 2))

    q = degree + 1
    bartlett = 2 * r * (digamma((2 * r - q) / 2) - digamma((r - q) / 2) - np.log(2)) / (q + 1)
    return sum(
        2 * r * np.log(variance(col[c - r : c + r])) - r * np.log(variance(col[c - r : c])) - r * np.log(variance(col[c : c + r]))
        for col in x.T
    ) / bartlett


def smooth_noisy(n: int, d: int, seed: int, noise: float = 0.1) -> np.ndarray:
    """Slow sinusoids (a quadratic fits them over a few dozen steps) plus white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None]
    return np.sin(2 * np.pi * t / 400 + rng.uniform(0, 2 * np.pi, d)) + noise * rng.standard_normal((n, d))


@pytest.mark.parametrize("degree", [1, 2])
def test_statistic_matches_the_likelihood_ratio_formula(degree: int) -> None:
    x = smooth_noisy(300, 2, seed=1)
    x[150:, 0] += 0.5
    positions, statistic, dof = jump_statistic(x, radius=20, degree=degree)
    assert positions[0] == 20 and positions[-1] == 280 and dof == (degree + 2) * 2
    for c in (20, 97, 150, 280):
        assert statistic[c - 20] == pytest.approx(brute_statistic(x, c, 20, degree), rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("radius", [6, 25])
def test_statistic_follows_its_chi2_null_without_jumps(radius: int) -> None:
    # Bartlett's correction makes the null mean exact even with few steps per side (the
    # uncorrected mean is 1.98 and 1.13 times the degrees of freedom at radius 6 and 25)
    stats = np.concatenate([jump_statistic(smooth_noisy(2000, 1, seed), radius=radius)[1] for seed in range(10)])
    dof = 4
    assert np.mean(stats) == pytest.approx(dof, rel=0.05)
    assert np.median(stats) / chi2.median(dof) == pytest.approx(1.0, abs=0.15)
    assert np.mean(stats > chi2.ppf(0.95, dof)) == pytest.approx(0.05, abs=0.03)


def test_family_wise_level_holds_with_few_steps_per_side() -> None:
    alarms = [jump_scan(smooth_noisy(1000, 1, seed), radius=8, alpha=0.1).change_points.size > 0 for seed in range(40)]
    assert sum(alarms) <= 9  # at most 0.1 expected (Bonferroni is conservative): 4 of 40, with room


def test_no_jump_is_found_in_a_smooth_noisy_signal() -> None:
    found = [jump_scan(smooth_noisy(1000, 2, seed), radius=25, alpha=0.05).change_points.size for seed in range(20)]
    assert sum(f > 0 for f in found) <= 3  # family-wise level 0.05 over 20 signals: about 1 expected
    assert all(jump_scan(smooth_noisy(1000, 2, seed), radius=25).model_fits for seed in range(3))


@pytest.mark.parametrize("kind", ["level", "slope", "variance"])
def test_a_single_jump_is_found_where_it_is(kind: str) -> None:
    x = smooth_noisy(800, 1, seed=3)
    t = np.arange(800)
    if kind == "level":
        x[430:] += 0.6
    elif kind == "slope":
        x[430:] += 0.06 * (t[430:] - 430)[:, None]
    else:
        x[430:] = np.sin(2 * np.pi * t[430:, None] / 400) + 0.4 * np.random.default_rng(9).standard_normal((370, 1))
    scan = jump_scan(x, radius=25)
    assert scan.change_points.size == 1
    assert abs(int(scan.change_points[0]) - 430) <= {"level": 3, "slope": 12, "variance": 15}[kind]
    assert scan.model_fits


def test_finds_the_paper_obstacles_and_its_model_fits_the_paper_trajectory() -> None:
    _, y, truth = paper_trajectory(random_state=8)
    scan = jump_scan(y, radius=25)
    assert scan.model_fits and scan.null_ratio < 1.5
    hits = [np.min(np.abs(truth.change_points - c)) <= 8 for c in scan.change_points]
    assert scan.change_points.size >= 7 and all(hits)


def test_a_second_scale_finds_weaker_jumps_and_follows_inflections() -> None:
    data = [paper_trajectory(random_state=seed) for seed in range(20)]

    def mean_covering(n_scales: int) -> float:
        return float(np.mean([
            covering(truth.change_points, jump_scan(y, radius=25, alpha=0.05, min_size=50, n_scales=n_scales).change_points, y.size)
            for _, y, truth in data
        ]))

    one, two = mean_covering(1), mean_covering(2)
    assert one > 0.84 and two > one + 0.01  # the paper's obstacles with factors near 1 show over 50 steps
    # a noisy sine whose period drops from 500 to 200 steps at 500: over 100 steps it turns, which
    # two quadratics would call a jump at every inflection; the second scale's cubic follows it
    t = np.arange(1000)
    for seed in range(3):
        phase = 2 * np.pi * np.cumsum(np.where(t < 500, 1 / 500, 1 / 200))
        x = np.sin(phase) + 0.1 * np.random.default_rng(seed).standard_normal(1000)
        scan = jump_scan(x, radius=25, alpha=0.05, n_scales=2)
        assert scan.radii == (25, 50) and scan.model_fits
        assert all(abs(int(c) - 500) <= 20 for c in scan.change_points)


def test_model_does_not_fit_a_periodic_texture() -> None:
    t = np.arange(2000)
    # a sawtooth is piecewise smooth: every tooth is found, and is a piece of the model ...
    x = (t % 37) / 37.0 + 0.02 * np.random.default_rng(0).standard_normal(2000)
    scan = jump_scan(x, radius=15)
    np.testing.assert_array_equal(scan.change_points, np.arange(37, 2000 - 15, 37))
    assert scan.model_fits and scan.short_fraction < 0.05
    # ... unless the phases looked for are longer than a tooth
    assert not jump_scan(x, radius=15, min_size=100).model_fits
    # a period shorter than the tested stretch: no quadratic fits, G is large everywhere
    fast = np.sin(2 * np.pi * t / 8.0) + 0.05 * np.random.default_rng(2).standard_normal(2000)
    scan = jump_scan(fast, radius=10)
    assert scan.null_ratio > 2 and not scan.model_fits
    # ... nor after a quiet half: the jump between them is found, and the oscillation does not fit
    half = np.where(t < 1000, 0.05 * np.random.default_rng(3).standard_normal(2000), 3 + fast)
    scan = jump_scan(half, radius=8)
    assert scan.change_points.tolist() == [1000]
    assert scan.lack_of_fit > 2 and not scan.model_fits
    # nor a smooth motion whose curvature changes within the stretch (no noise to speak of)
    smooth = np.sin(2 * np.pi * t / 60.0) + 1e-3 * np.random.default_rng(1).standard_normal(2000)
    assert not jump_scan(smooth, radius=25).model_fits


@settings(max_examples=25, deadline=None)
@given(
    scale=st.floats(0.01, 100.0) | st.floats(-100.0, -0.01),
    shift=st.floats(-1e3, 1e3),
    seed=st.integers(0, 2**16),
)
def test_statistic_is_invariant_to_units_and_to_time_reversal(scale: float, shift: float, seed: int) -> None:
    x = smooth_noisy(240, 2, seed)
    x[120:, 1] *= 0.3
    _, g, _ = jump_statistic(x, radius=12)
    _, g_units, _ = jump_statistic(scale * x + shift, radius=12)
    _, g_reversed, _ = jump_statistic(x[::-1], radius=12)
    np.testing.assert_allclose(g_units, g, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(g_reversed[::-1], g, rtol=1e-6, atol=1e-6)


def test_a_constant_channel_adds_nothing() -> None:
    x = smooth_noisy(400, 1, seed=5)
    _, g, _ = jump_statistic(x, radius=20)
    _, g2, _ = jump_statistic(np.column_stack([x, np.full(400, 3.0)]), radius=20)
    np.testing.assert_allclose(g2, g, atol=1e-9)


def test_bad_input_gets_a_clear_error() -> None:
    with pytest.raises(ValidationError, match="at most half"):
        jump_scan(np.zeros(30), radius=20)
    with pytest.raises(ValidationError, match="radius"):
        jump_scan(np.zeros(100), radius=3)
    with pytest.raises(ValidationError, match="alpha"):
        jump_scan(np.zeros(100), radius=10, alpha=1.5)
    with pytest.raises(ValidationError):
        jump_scan(np.array([0.0, np.nan] * 50), radius=10)


def test_jump_scan_plot(tmp_path) -> None:
    pytest.importorskip("matplotlib", reason="matplotlib (extra segpromp[plot]) is not installed")
    from segpromp.plotting import plot_jump_scan, save_figure

    _, y, truth = paper_trajectory(random_state=8)
    fig = plot_jump_scan(y, radius=25, true_change_points=truth.change_points)
    top, bottom = fig.axes
    scan = jump_scan(y, radius=25)
    assert len([line for line in top.lines if line.get_color() == "k"]) == scan.change_points.size
    assert "the model fits" in bottom.get_title()
    assert save_figure(fig, tmp_path / "jumps.png").stat().st_size > 0
