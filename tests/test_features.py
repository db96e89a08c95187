"""Tests of the window descriptors shared by the segmenters."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp.exceptions import ValidationError
from segpromp.segmentation.features import (
    MIN_WINDOW,
    Windows,
    dominant_period,
    fundamental_period,
    local_descriptors,
    log_energy,
    log_speeds,
    motion_scale,
    noise_level,
    reliability,
    speed_lengths,
    standardised_block,
)


@settings(max_examples=25, deadline=None)
@given(st.integers(10, 120), st.integers(0, 1000))
def test_dominant_period_of_a_noisy_sine(period: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = np.arange(4000)
    x = np.sin(2 * np.pi * t / period + rng.uniform(0, 6))[:, None] + 0.3 * rng.standard_normal((4000, 1))
    # resolved to within the smoothing band: 2 smoothing + 1 bins of 1 / T cycles per step
    assert abs(1.0 / dominant_period([x]) - 1.0 / period) <= 2.5 / 4000


def test_no_period_in_noise_or_a_smooth_motion() -> None:
    rng = np.random.default_rng(0)
    assert dominant_period([rng.standard_normal((3000, 3))]) is None
    walk = np.cumsum(rng.standard_normal((3000, 2)), axis=0)  # red noise: the null itself
    assert dominant_period([walk]) is None
    assert dominant_period([np.zeros((500, 2))]) is None


def test_no_period_in_one_smooth_reach_beyond_the_false_alarm_level() -> None:
    """A minimum-jerk reach with 1 mm of sensor noise has no period; the test may still fire, at its level
    ``alpha = 0.01``, on the noise, never at the reach's time scale.

    The Fourier transform joins the reach's end to its start with a jump; untapered, that jump's
    leakage (and the reach's own low-frequency power) passed for a period at the reach's time scale
    in 9 of 10 draws. Fixed draws, so the check is the same on every run.
    """
    from segpromp.segmentation.features import MIN_WINDOW

    found = []
    for seed in range(300):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(300, 3000))
        s = np.linspace(0.0, 1.0, n)[:, None]
        a, b = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        y = a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5) + rng.normal(0, 1e-3, (n, 3))
        period = dominant_period([y])
        if period is not None:
            found.append(period)
    assert len(found) <= 2 * 0.01 * 300  # twice the family-wise level (a binomial mean of 3)
    assert all(p < MIN_WINDOW for p in found)  # noise near the Nyquist frequency, not the reach


@pytest.mark.parametrize("n_steps, n_segments, n_dims", [(1_000, 8, 5), (10_000, 8, 5), (30_000, 30, 26)])
@pytest.mark.parametrize("seed", range(3))
def test_moves_between_holds_are_not_a_period(n_steps: int, n_segments: int, n_dims: int, seed: int) -> None:
    """Minimum-jerk moves between holds (a pick-and-place recording): their spectrum falls off faster
    than red noise's, so its ratio to red noise is highest at the lowest frequencies tested, where the
    spectrum still rises towards lower frequencies; that is no spectral line. Without the peak
    requirement, a period of a quarter of the recording in 4 of these 9; with a peak compared with the
    bins below the frequencies tested (the taper's main lobe), still in 1."""
    import segpromp as sp

    y, _ = sp.datasets.synthetic_task(n_steps, n_segments, n_dims=n_dims, noise_level=0.01, period_range=(2.0, 50.0), kinds=("hold", "reach"), random_state=seed)
    period = dominant_period([y])
    assert period is None or period < MIN_WINDOW


@pytest.mark.parametrize("seed", range(6))
def test_levels_held_between_jumps_are_not_a_period(seed: int) -> None:
    """A few jumps between held levels (set points): the red-noise null fitted by the lag-one
    correlation underestimates the steps' lowest frequencies, and before the peak requirement a period
    of a quarter of the recording came out of them in 2 of these 6 (seeds 0 and 1: 500 steps)."""
    rng = np.random.default_rng(seed)
    n = 2_000
    jumps = np.sort(rng.choice(np.arange(n // 5, n - n // 5), 4, replace=False))
    y = rng.normal(0.0, 3.0, (5, 3))[np.searchsorted(jumps, np.arange(n), side="right")] + 0.01 * rng.standard_normal((n, 3))
    period = dominant_period([y])
    assert period is None or period < MIN_WINDOW


def test_the_strokes_of_short_demonstrations_are_not_a_period() -> None:
    import segpromp as sp

    # reach (110-129 steps), a 3 cm grating of period 38-42, retreat: the strokes' scale (~150) is no period
    for demo in sp.datasets.grating_task(random_state=0).demos:
        period = dominant_period([demo])
        assert period is None or 34 <= period <= 46


def test_dominant_period_does_not_depend_on_the_recording_length() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(40000)
    x = (np.sin(2 * np.pi * t / 37) + 0.5 * rng.standard_normal(t.size))[:, None]
    assert dominant_period([x[:4000]]) == pytest.approx(dominant_period([x]), rel=0.03)


def test_dominant_period_bad_input() -> None:
    with pytest.raises(ValidationError, match="alpha"):
        dominant_period([np.zeros((100, 1))], alpha=0.0)
    with pytest.raises(ValidationError, match="recordings"):
        dominant_period([np.array([1.0, np.nan, 2.0])])


@settings(max_examples=20, deadline=None)
@given(st.integers(30, 150), st.integers(2, 4), st.integers(0, 1000))
def test_fundamental_period_of_a_pattern_whose_strongest_harmonic_is_not_its_first(length: int, harmonic: int, seed: int) -> None:
    """A weaker first harmonic, half to 0.7 of the strong one's amplitude: over a stretch of eight
    fundamentals its share of the autocorrelation must clear two standard errors, ``2 / sqrt(8 L)``."""
    rng = np.random.default_rng(seed)
    n = 40 * length
    t = np.arange(n)
    weak, strong = rng.uniform(0.5, 0.7), rng.uniform(0.9, 1.1)
    x = weak * np.sin(2 * np.pi * t / length + rng.uniform(0, 6)) + strong * np.sin(2 * np.pi * harmonic * t / length + rng.uniform(0, 6))
    x = x[:, None] + 0.3 * rng.standard_normal((n, 1))
    period = dominant_period([x])
    assert abs(1.0 / period - harmonic / length) <= 2.5 / n  # the spectral peak is the strong harmonic
    fundamental = fundamental_period([x])
    assert fundamental == pytest.approx(harmonic * period)  # the multiple at which it repeats
    assert abs(1.0 / fundamental - 1.0 / length) <= 2.5 / (harmonic * n)


def test_fundamental_period_of_a_sine_is_its_period_and_none_without_one() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(4000)
    x = np.sin(2 * np.pi * t / 37)[:, None] + 0.3 * rng.standard_normal((4000, 1))
    assert fundamental_period([x]) == dominant_period([x])
    assert fundamental_period([rng.standard_normal((3000, 2))]) is None


def test_fundamental_period_of_a_mixture_is_read_where_its_oscillation_dominates() -> None:
    """Activities of periods 20 and 30 alternate: the whole recording repeats every 60 steps, each
    activity at its own period; on stretches of eight fundamentals, those where the dominant (20-step)
    oscillation is the strongest repeat every 20 steps."""
    rng = np.random.default_rng(0)
    t = np.arange(2400)
    x = np.concatenate([np.sin(2 * np.pi * t / (20 if i % 2 == 0 else 30) + rng.uniform(0, 6)) for i in range(10)])
    x = x[:, None] + 0.2 * rng.standard_normal((x.size, 1))
    period = dominant_period([x])
    assert period == pytest.approx(20.0, abs=0.1)
    assert fundamental_period([x], stretch=None) == pytest.approx(3 * period)
    assert fundamental_period([x]) == period


def test_fundamental_period_bad_input() -> None:
    x = np.sin(np.arange(1000) / 3.0)[:, None]
    with pytest.raises(ValidationError, match="stretch"):
        fundamental_period([x], stretch=0)
    with pytest.raises(ValidationError, match="most"):
        fundamental_period([x], most=0)
    with pytest.raises(ValidationError):
        fundamental_period([np.full((10, 1), np.nan)])


def test_local_descriptors_one_row_per_step_and_amplitude_phase_invariant() -> None:
    t = np.arange(1000)
    amp = np.where(t < 500, 1.0, 0.3)
    x = (amp * np.sin(2 * np.pi * t / 100))[:, None]
    (f,) = local_descriptors([x], 10, median_sizes=(41,), scales=(20,))
    assert f.shape == (1000, 4)  # amplitude + level, slope, spread of one channel
    amplitude = f[:, 0]
    assert np.ptp(amplitude[100:400]) < 0.25 * amplitude[100:400].mean()
    assert amplitude[100:400].mean() > 2.0 * amplitude[600:900].mean()


def test_local_descriptors_without_levels_are_the_same_columns_less_the_levels() -> None:
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.standard_normal((600, 3)), axis=0)
    args = dict(w0=5, median_sizes=(21,), scales=(10, 20), log_amplitudes=True)
    (full,) = local_descriptors([x], **args)
    (free,) = local_descriptors([x], **args, levels=False)
    d = 3  # columns: the amplitude median, then per scale level, slope and spread
    kept = [*range(d)] + [d + 3 * d * s + j for s in range(2) for j in range(d, 3 * d)]
    assert free.shape == (600, d + 2 * 2 * d)
    np.testing.assert_array_equal(free, full[:, kept])


def test_noise_level_is_the_deviation_of_white_noise_pooled_over_recordings() -> None:
    rng = np.random.default_rng(0)
    recordings = [0.3 * rng.standard_normal((10_000, 2)) * [1.0, 2.0] + [5.0, -1.0] for _ in range(2)]
    np.testing.assert_allclose(noise_level(recordings), [0.3, 0.6], rtol=0.03)


def test_log_amplitudes_are_the_log_of_amplitude_plus_noise_the_rest_unchanged() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(3000)
    x = np.column_stack([np.where(t < 1500, 0.2, 2.0) * np.sin(2 * np.pi * t / 50), np.cos(2 * np.pi * t / 80)])
    recordings = [x + 0.01 * rng.standard_normal(x.shape), x[::-1] + 0.01 * rng.standard_normal(x.shape)]
    args = dict(w0=10, median_sizes=(41, 81), scales=(20, 40))
    linear = np.concatenate(local_descriptors(recordings, **args))
    logged = np.concatenate(local_descriptors(recordings, **args, log_amplitudes=True))
    d = 2  # columns: two amplitude medians, then per scale level, slope and spread
    amplitudes = np.r_[0 : 2 * d, 2 * d + 2 * d : 2 * d + 3 * d, 5 * d + 2 * d : 5 * d + 3 * d]
    others = np.setdiff1d(np.arange(linear.shape[1]), amplitudes)
    nu = np.maximum(noise_level(recordings), 1e-3)
    np.testing.assert_allclose(logged[:, amplitudes], np.log(linear[:, amplitudes] + np.tile(nu, 4)), rtol=1e-12)
    np.testing.assert_array_equal(logged[:, others], linear[:, others])


def _quiet_then_loud(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(3000)
    x = np.where(t < 1500, 0.2, 2.0) * np.sin(2 * np.pi * t / 50)
    return x + 0.01 * rng.standard_normal(3000)


def test_log_energy_of_one_channel_is_its_log_amplitudes() -> None:
    recordings = [_quiet_then_loud(0)[:, None], _quiet_then_loud(1)[::-1, None]]
    args = dict(w0=10, median_sizes=(41, 81), scales=(20, 40))
    logged = np.concatenate(local_descriptors(recordings, **args, log_amplitudes=True))
    energy = np.concatenate(log_energy(recordings, **args))
    assert energy.shape == (6000, 4)  # two medians, one spread per scale
    np.testing.assert_allclose(energy, logged[:, [0, 1, 4, 7]], rtol=1e-12)


@settings(max_examples=10, deadline=None)
@given(st.floats(0.2, 100.0), st.floats(0.0, 2 * np.pi))  # above the floor of 0.001 on the noise
def test_log_energy_is_shifted_by_the_log_of_a_scale_and_blind_to_the_direction(scale: float, angle: float) -> None:
    # the motion along one channel, or along any direction of two (the same recording, rotated)
    x = _quiet_then_loud(2)
    args = dict(w0=10, median_sizes=(41,), scales=(20,))
    (one,) = log_energy([x[:, None]], **args)
    (turned,) = log_energy([scale * np.column_stack([np.cos(angle) * x, np.sin(angle) * x])], **args)
    np.testing.assert_allclose(turned, one + np.log(scale), atol=1e-9)
    quiet, loud = one[200:1300].mean(axis=0), one[1700:2800].mean(axis=0)
    assert np.all(loud - quiet > 1.0)  # ten times the amplitude, well above the noise


def test_raw_amplitude_has_no_spike_at_a_jump() -> None:
    # the paper's obstacle: a slow sine scaled by 0.3 over 100 steps jumps at both ends; the
    # local slope of every window straddling a jump is huge, the amplitude must not follow it
    t = np.arange(1000)
    x = np.sin(2 * np.pi * t / 500) + 0.02 * np.random.RandomState(0).standard_normal(1000)
    x[400:500] *= 0.3
    (f,) = local_descriptors([x[:, None]], 10, median_sizes=(41,), scales=(20,))
    amplitude = f[::10, 0]
    plateau = np.median(np.r_[amplitude[5:35], amplitude[55:95]])
    assert plateau == pytest.approx(1.0, abs=0.1)
    assert amplitude[35:56].max() < 1.2 * plateau
    assert np.median(amplitude[42:48]) == pytest.approx(0.3, abs=0.05)


def test_windows_of_one_oscillation_are_closer_to_each_other_than_to_another() -> None:
    t = np.arange(2000)
    slow, fast = np.sin(2 * np.pi * t / 40)[:, None], 0.5 * np.sin(2 * np.pi * t / 10)[:, None]
    a = Windows(slow, window=40, stride=1).get(np.arange(100, 140))  # every phase of one cycle
    b = Windows(fast, window=40, stride=1).get(np.arange(100, 140))
    assert a.shape == (40, 2 + 12)  # level, slope, then the magnitude spectrum of 24 points
    a, b = a[:, 2:], b[:, 2:]  # the spectra: level and slope depend on the phase in the cycle
    within = np.linalg.norm(a[:, None] - a[None], axis=-1).mean()
    between = np.linalg.norm(a[:, None] - b[None], axis=-1).mean()
    assert within < 0.5 * between


def test_standardised_block_has_unit_total_variance() -> None:
    x = np.random.default_rng(0).normal(5.0, [1.0, 10.0, 100.0], (500, 3))
    assert standardised_block(x).var(axis=0).sum() == pytest.approx(1.0)


@pytest.mark.parametrize("level", [0.3, np.pi, -7.1])
def test_a_channel_held_exactly_still_does_not_change_the_period(level: float) -> None:
    """A channel that never moves (a closed gripper, noise-free data) at a level whose std is a rounding error
    (1e-16, not 0) is constant, as one held at 0: it neither hides the other channels' period nor warns."""
    rng = np.random.default_rng(3)
    t = np.arange(3000)
    moving = np.c_[np.sin(2 * np.pi * t / 40), np.sin(2 * np.pi * t / 120)] + 0.1 * rng.standard_normal((t.size, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert dominant_period([np.c_[moving, np.full(t.size, level)]]) == dominant_period([np.c_[moving, np.zeros(t.size)]]) == dominant_period([moving])
        assert fundamental_period([np.c_[moving, np.full(t.size, level)]]) == fundamental_period([moving])


@settings(max_examples=25, deadline=None)
@given(st.floats(5.0, 200.0), st.floats(0.01, 1.0), st.integers(1, 6), st.integers(0, 1000))
def test_motion_scale_of_a_ramp_is_where_its_change_equals_the_noise(expected: float, sigma: float, channels: int, seed: int) -> None:
    """A ramp of ``v`` per step in white noise ``σ``: ``γ(L) = v² L² + 2 σ²`` per channel reaches ``4 σ²``
    at ``L = √2 σ / v``."""
    rng = np.random.default_rng(seed)
    speed = np.sqrt(2) * sigma / expected
    n = int(max(40 * expected, 5_000))
    x = speed * np.arange(n)[:, None] * np.ones(channels) + sigma * rng.standard_normal((n, channels))
    assert motion_scale([x]) == pytest.approx(np.ceil(expected), rel=0.1, abs=1.0)  # the smallest integer lag, within 10 % and a step


@settings(max_examples=20, deadline=None)
@given(st.floats(1e-3, 1e3), st.integers(0, 1000))
def test_motion_scale_does_not_depend_on_the_units_and_follows_the_time_scale(scale: float, seed: int) -> None:
    """Moves between holds: in other units the same steps; played twice as slowly, twice as many."""
    import segpromp as sp

    y, _ = sp.datasets.synthetic_task(3_000, 6, n_dims=3, noise_level=0.0, period_range=(2.0, 50.0), kinds=("hold", "reach"), random_state=seed)
    noise = np.random.default_rng(seed).standard_normal((2 * y.shape[0], 3)) * 0.01
    own = motion_scale([y + noise[: y.shape[0]]])
    assert motion_scale([scale * (y + noise[: y.shape[0]])]) == own
    slow = np.repeat(y, 2, axis=0) + noise  # each pose held for two steps: the same noise per step, half the speed
    assert motion_scale([slow]) == pytest.approx(2 * own, rel=0.25, abs=2)


def test_motion_scale_of_noise_alone_is_none_and_bad_input() -> None:
    rng = np.random.default_rng(0)
    assert motion_scale([rng.standard_normal((5_000, 3))]) is None
    assert motion_scale([np.ones((3, 2))]) is None  # no lag within half of it
    with pytest.raises(ValidationError):
        motion_scale([np.array([[0.0], [np.nan], [1.0]])])


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(-0.05, 0.05).filter(lambda v: abs(v) > 1e-3), min_size=1, max_size=4), st.integers(8, 40))
def test_log_speeds_of_a_ramp_are_its_change_over_each_length(velocity: list[float], window: int) -> None:
    v = np.array(velocity)
    x = np.arange(2000.0)[:, None] * v
    (speeds,) = log_speeds([x], window)
    lengths = speed_lengths(window, 2000)
    assert lengths == [n for n in (window, 4 * window, 16 * window) if n == window or n <= 1000] and speeds.shape == (2000, len(lengths))
    sigma2 = np.sum(noise_level([x]) ** 2)  # median |Δx| / (0.6745 √2) of each channel
    for k, n in enumerate(lengths):
        inside = speeds[n : 2000 - n, k]
        floor = max(np.sqrt(12 * sigma2 / n), 1e-3)
        np.testing.assert_allclose(inside, np.log(np.linalg.norm(v) * n + floor), rtol=1e-6)  # moving sums round off


def test_log_speeds_do_not_smear_a_change_point() -> None:
    # a hold, then a ramp: over 4 w = 160 steps, a centred window that straddles the change reads part of the
    # ramp; the window that lies on one side does not
    rng = np.random.default_rng(0)
    t = np.arange(3000)
    x = (np.maximum(t - 1500, 0) * 0.01)[:, None] + 0.01 * rng.standard_normal((3000, 1))
    (speeds,) = log_speeds([x], 40)
    far_hold, far_ramp = np.median(speeds[500:1000, 1]), np.median(speeds[2000:2500, 1])
    middle = 0.5 * (far_hold + far_ramp)
    assert far_ramp - far_hold > 3.0
    assert np.all(speeds[1500 - 70 : 1495, 1] < middle) and np.all(speeds[1505 : 1500 + 70, 1] > middle)


def test_reliability_of_noise_and_of_phases() -> None:
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((4000, 1))
    phases = np.repeat(rng.standard_normal(8), 500)[:, None] + 0.1 * rng.standard_normal((4000, 1))
    weights = reliability([np.hstack([noise, phases])[:2000], np.hstack([noise, phases])[2000:]], [10, 10])
    assert weights[0] < 0.1 and weights[1] > 0.9
    assert reliability([phases[:5]], [10])[0] == 1.0  # no two rows that far apart: nothing to tell noise from
    with pytest.raises(ValidationError, match="lags"):
        reliability([phases], [0])
