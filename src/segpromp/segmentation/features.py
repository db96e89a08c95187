"""Window descriptors shared by the spectral and deep segmenters.

* :func:`dominant_period`: the period of the recordings' strongest oscillation, where a
  red-noise test finds one; :func:`fundamental_period`: the multiple of it at which the motion
  repeats (a pattern whose strongest harmonic is not its first); it sets the deep segmenter's window;
* :func:`window_features`, :func:`quadrature_amplitude` and :func:`local_descriptors`:
  per-step level, slope, spread and phase-invariant amplitude of every channel, the amplitudes
  optionally on a log scale above :func:`noise_level`; :func:`log_energy`: the same amplitudes
  over all channels together, how much the whole body moves (:func:`amplitude_norms` before the log);
* :class:`Windows`: the resampled, phase-invariant windows the autoencoder reads;
* :func:`standardised_block`: a feature block scaled to a total variance of 1.

Every length here is in steps and comes from the signal (its period, or a window the
caller derived from it); none is a fraction of the recording's length.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from scipy.ndimage import median_filter, uniform_filter1d
from scipy.stats import chi2

from .._validation import check_int, check_real, check_trajectory

__all__ = [
    "MIN_WINDOW",
    "dominant_period",
    "fundamental_period",
    "window_features",
    "quadrature_amplitude",
    "noise_level",
    "motion_scale",
    "local_descriptors",
    "log_energy",
    "amplitude_norms",
    "speed_lengths",
    "log_speeds",
    "reliability",
    "standardised_block",
    "Windows",
]

#: shortest window in steps: the fewest samples whose level, slope and spectrum mean something
MIN_WINDOW = 8
_RESAMPLED = 24  # points per channel and window fed to the autoencoder (at most)


def dominant_period(recordings: list[np.ndarray], alpha: float = 0.01, smoothing: int = 2) -> float | None:
    """Period (in steps) of the strongest oscillation that stands out from red noise, or None.

    Each channel of each recording (z-scored) is tapered with a Hann window, and its
    periodogram is smoothed over ``2 smoothing + 1`` frequency bins (a Daniell estimate) and
    divided by the spectrum of the AR(1) process with the channel's variance and lag-one
    autocorrelation ``ρ``, ``S0(f) = σ² (1 − ρ²) / (1 − 2ρ cos 2πf + ρ²)``: the red-noise null
    of Gilman, Fuglister and Mitchell (1963), as Torrence and Compo (1998) use it. The taper
    keeps the large low-frequency power of smooth strokes (and the jump between a recording's
    end and its start, which the Fourier transform joins) from leaking into the bins above
    it, where it would pass for a periodicity at the strokes' time scale. Averaged over the
    ``D`` channels the ratio follows ``χ²_ν / ν`` under the null, with
    ``ν = 2 (2 smoothing + 1) D / c`` and ``c`` the variance inflation of summing tapered
    ordinates, which correlate with their neighbours (Percival & Walden 1993, ch. 6).
    A frequency is a periodicity where the ratio clears the ``1 − alpha / F`` quantile
    (Bonferroni over the ``F`` frequencies tested: from ``smoothing + 2`` cycles per recording
    up, where the smoothing band stays clear of the zero frequency and of the taper's main
    lobe around it, into which a tapered recording's mean leaks) and the smoothed periodogram
    is a peak there, higher than one smoothing band (``2 smoothing + 1`` bins) below, among the
    frequencies tested: a spectrum that falls off faster than red noise's (smooth strokes between
    holds) has its largest ratio where it still rises towards lower frequencies, which is no line.
    The period is that of the largest such ratio, resolved to within the smoothing band (its frequency
    to within ``(smoothing + 0.5) / T``). With several recordings, the median of the
    periods found. A smooth motion without oscillation, or a slow one seen for fewer than
    ``3 smoothing + 3`` cycles (9), has none: None.

    Parameters
    ----------
    recordings : list of ndarray, each (T_i, D)
    alpha : float
        Family-wise false-alarm level of the test.
    smoothing : int
        Half-width of the Daniell smoothing, in frequency bins.

    Returns
    -------
    float or None
    """
    alpha = check_real(alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
    smoothing = check_int(smoothing, "smoothing", minimum=0)
    periods = [p for p in (_red_noise_period(check_trajectory(r, "recordings"), alpha, smoothing) for r in recordings) if p]
    return float(np.median(periods)) if periods else None


def fundamental_period(recordings: list[np.ndarray], stretch: int | None = 8, most: int = 10, smoothing: int = 2) -> float | None:
    """Period (in steps) at which the recordings' dominant oscillation repeats: a multiple of :func:`dominant_period`, or None.

    A pattern whose strongest harmonic is its ``k``-th has its spectral peak at a ``k``-th of its
    period ``k P`` (the octave error of pitch detection): features over a window of ``P`` steps then
    follow the pattern's phase instead of telling patterns apart. The multiple is read on the
    autocorrelation (unbiased estimate, averaged over the channels): of ``k = 1 .. most`` with
    ``k P`` at most a quarter of the stretch read, the smallest ``k`` whose autocorrelation at lag
    ``k P`` is within two white-noise standard errors (``2 / sqrt(n)``) of the highest.

    A period belongs to a stretch of motion, not to a recording: a mixture of activities of
    different periods repeats, as a whole, at a common multiple of them, where its autocorrelation
    may well be highest. Each recording is therefore cut into equal stretches of ``stretch`` times
    its own ``k P`` steps (at least one); the multiple is chosen again on each stretch whose own
    dominant period is ``P`` (within the smoothing band's resolution, ``(smoothing + 0.5) / n``
    cycles per step), i.e. where the oscillation that set ``P`` is the strongest, among ``1 .. k``,
    and the lower median over those stretches of all recordings is taken (``P`` where there are
    none). ``stretch=None`` reads each recording whole. The stretches resolve activities longer
    than about two stretches, and a fundamental whose share of the autocorrelation clears two
    standard errors over a stretch, ``2 / sqrt(stretch k P)``; a weaker one is read only whole.

    :class:`~segpromp.segmentation.deep.DeepSegmenter`'s default window (since 2026-12-24, the
    dominant period before): on the 40 TSSB series 0.622 to 0.652 over ``random_state`` 0-2 with at
    most ten states, 0.654 to 0.684 with as many as the graph holds. Read whole it gives 0.729
    there, but on mixtures of activities it can choose a common multiple of their periods, too long
    for the fast ones (synthetic_wide 0.761 to 0.749), where the stretches leave the window as it
    was (``benchmarks/segmentation_boundaries.py --seeds 0 1 2 --variants current dominant_window
    fundamental_window``).

    Parameters
    ----------
    recordings : list of ndarray, each (T_i, D)
        The recordings, raw or scaled: each channel's scale does not matter (the periodicity test
        and the autocorrelation are normalised per channel).
    stretch : int or None
        Length of the stretches, in fundamental periods.
    most : int
        Largest multiple of the dominant period tried.
    smoothing : int
        :func:`dominant_period`'s smoothing, also on the stretches.

    Returns
    -------
    float or None
        ``k P``; None where :func:`dominant_period` finds no period.
    """
    if stretch is not None:
        stretch = check_int(stretch, "stretch", minimum=1)
    most = check_int(most, "most", minimum=1)
    smoothing = check_int(smoothing, "smoothing", minimum=0)
    recordings = [check_trajectory(r, "recordings") for r in recordings]
    period = dominant_period(recordings, smoothing=smoothing)
    if period is None:
        return None
    chosen = []
    for x in recordings:
        k = _repetition_multiple(x, period, most)
        if stretch is None or k == 1:
            chosen.append(k)
            continue
        bounds = np.linspace(0, x.shape[0], max(1, int(x.shape[0] // (stretch * k * period))) + 1).astype(np.intp)
        for a, b in zip(bounds[:-1], bounds[1:]):
            own = _red_noise_period(x[a:b], 0.01, smoothing)
            if own is not None and abs(1.0 / own - 1.0 / period) <= (smoothing + 0.5) / (b - a):
                chosen.append(_repetition_multiple(x[a:b], period, k))
    return float(sorted(chosen)[(len(chosen) - 1) // 2] * period) if chosen else period


def _repetition_multiple(x: np.ndarray, period: float, most: int) -> int:
    """:func:`fundamental_period`'s ``k`` on one stretch ``(n, D)``, of ``1 .. most``."""
    n = x.shape[0]
    centred = x - x.mean(axis=0)
    spectrum = np.fft.rfft(centred, n=2 * n, axis=0)
    products = np.fft.irfft(np.abs(spectrum) ** 2, axis=0)[: n // 2 + 1]
    # unbiased: each lag's sum of products over its own number of pairs
    acf = (products / (n - np.arange(n // 2 + 1))[:, None] / np.maximum(products[0] / n, 1e-12)).mean(axis=1)
    multiples = [k for k in range(1, most + 1) if k * period <= n / 4] or [1]
    values = np.array([acf[min(int(round(k * period)), n // 2)] for k in multiples])
    return multiples[int(np.argmax(values >= values.max() - 2.0 / math.sqrt(n)))]


def _red_noise_period(x: np.ndarray, alpha: float, smoothing: int) -> float | None:
    test = _red_noise_ratio(x, smoothing)
    if test is None or not np.any(test.tested):
        return None
    ratio, threshold = _line_ratios(test, alpha, smoothing)
    best = int(np.argmax(ratio))
    return 1.0 / test.freqs[best] if ratio[best] > threshold else None


def _line_ratios(test: _RedNoiseRatio, alpha: float, smoothing: int) -> tuple[np.ndarray, float]:
    """``test.ratio`` where a frequency may be a line (tested, and a peak of the spectrum), 0 elsewhere; and the test's level."""
    threshold = chi2.isf(alpha / np.count_nonzero(test.tested), test.dof) / test.dof
    # a line is a peak of the spectrum, higher than one smoothing band below it, among the frequencies
    # tested: where the spectrum still rises towards lower frequencies, the ratio only measures how much
    # steeper than red noise it is (smooth strokes between holds)
    width = 2 * smoothing + 1
    below = np.arange(test.power.size) - width
    peak = np.zeros(test.power.size, dtype=bool)
    resolved = below >= np.argmax(test.tested)
    peak[resolved] = test.power[resolved] > test.power[below[resolved]]
    return np.where(test.tested & peak, test.ratio, 0.0), float(threshold)


class _RedNoiseRatio(NamedTuple):
    """The smoothed periodogram over the red-noise spectrum, channels averaged (see :func:`dominant_period`).

    Under the null, ``ratio`` follows ``χ²_dof / dof`` at every frequency of ``freqs`` (cycles per
    step); ``tested`` marks the frequencies clear of the zero frequency and of the taper's main lobe;
    ``power`` is the smoothed periodogram itself, channels averaged.
    """

    freqs: np.ndarray
    ratio: np.ndarray
    dof: float
    tested: np.ndarray
    power: np.ndarray


def _red_noise_ratio(x: np.ndarray, smoothing: int = 2) -> _RedNoiseRatio | None:
    """:func:`dominant_period`'s statistic for one recording ``(T, D)``; None without a varying channel."""
    n = x.shape[0]
    # a channel that takes one value is constant: its std can be a rounding error (1e-16), not 0
    varying = x[:, np.ptp(x, axis=0) > 0]
    z = (varying - varying.mean(axis=0)) / varying.std(axis=0)
    if z.shape[1] == 0 or n < 4:
        return None
    freqs = np.fft.rfftfreq(n)
    width = 2 * smoothing + 1
    taper = np.hanning(n)
    energy = np.sum(taper**2)
    spectrum = np.abs(np.fft.rfft(z * taper[:, None], axis=0)) ** 2 / energy
    power = uniform_filter1d(spectrum, width, axis=0, mode="nearest")
    rho = np.clip(np.sum(z[1:] * z[:-1], axis=0) / np.sum(z * z, axis=0), -0.999, 0.999)
    null = (1.0 - rho**2) / (1.0 - 2.0 * rho * np.cos(2.0 * np.pi * freqs[:, None]) + rho**2)
    # squared correlation of two tapered ordinates k bins apart, and what it does to a sum of `width`
    overlap = np.abs(np.fft.rfft(taper**2)[1:width]) ** 2 / energy**2
    inflation = 1.0 + 2.0 * np.sum((width - np.arange(1, overlap.size + 1)) * overlap) / width
    return _RedNoiseRatio(freqs, (power / null).mean(axis=1), 2 * width * z.shape[1] / inflation, freqs >= (smoothing + 2) / n, power.mean(axis=1))


def _moving_sums(x: np.ndarray, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Sums of ``x`` over centred windows of ``w`` steps, shrunk at the edges; also their sizes."""
    n = x.shape[0]
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    lo = np.clip(np.arange(n) - w // 2, 0, n)
    hi = np.clip(np.arange(n) - w // 2 + w, 0, n)
    return c[hi] - c[lo], (hi - lo)


def window_features(y: Any, scales: Any) -> np.ndarray:
    """Sliding-window statistics of every channel at every scale (centred windows).

    For each channel (already scaled by the caller) and window length ``w``: the local
    level (mean), the local slope times ``w`` (the change across the window), and the
    local amplitude (standard deviation about the local linear trend). All three are in
    the units of the channel, so no feature is amplified beyond the signal's own scale.

    Parameters
    ----------
    y : array-like of shape (T, D)
    scales : sequence of int
        Window lengths in steps.

    Returns
    -------
    ndarray of shape (T, 3 * D * len(scales))
    """
    x = check_trajectory(y, "y")
    n = x.shape[0]
    t = np.arange(n, dtype=np.float64)[:, None]
    out = []
    for w in scales:
        w = check_int(w, "scales", minimum=2)
        s0 = _moving_sums(np.ones((n, 1)), w)[0]
        st = _moving_sums(t, w)[0]
        stt = _moving_sums(t * t, w)[0]
        sy = _moving_sums(x, w)[0]
        sty = _moving_sums(t * x, w)[0]
        syy = _moving_sums(x * x, w)[0]
        mean_t = st / s0
        mean_y = sy / s0
        var_t = np.maximum(stt / s0 - mean_t**2, 1e-12)
        cov_ty = sty / s0 - mean_t * mean_y
        slope = cov_ty / var_t
        var_y = np.maximum(syy / s0 - mean_y**2, 0.0)
        resid = np.maximum(var_y - slope * cov_ty, 0.0)
        out += [mean_y, slope * w, np.sqrt(resid)]
    return np.concatenate(out, axis=1)


def running_median(a: np.ndarray, size: int) -> np.ndarray:
    """Centred running median of every column over ``size`` steps.

    Exact for ``size <= 65``; beyond, the median of block medians (blocks of
    ``size // 16`` steps), which keeps the cost ``O(T)`` for long windows.
    """
    if size <= 65:
        return median_filter(a, size=(size, 1), mode="nearest")
    block = size // 16
    n = a.shape[0]
    n_blocks = -(-n // block)
    padded = np.concatenate([a, np.repeat(a[-1:], n_blocks * block - n, axis=0)])
    medians = np.median(padded.reshape(n_blocks, block, a.shape[1]), axis=1)
    smoothed = median_filter(medians, size=(17, 1), mode="nearest")
    return np.repeat(smoothed, block, axis=0)[:n]


def quadrature_amplitude(level: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """Local amplitude ``A = sqrt(m² + (s / ω)²)`` of every channel from local level and slope.

    For an oscillation ``a · sin(ωt)`` the local level is ``m ≈ a sin(ωt)`` and the slope
    ``s ≈ a ω cos(ωt)``, so ``A ≈ |a|`` whatever the phase — a phase-invariant amplitude.
    ``ω`` is estimated per channel, scale-free and robust to jumps, as
    ``median|s| / median|m − median(m)|`` (the two medians agree for a sinusoid). For
    non-oscillating channels ``A`` is a position–velocity energy in the channel's units.
    """
    centred = level - np.median(level, axis=0)
    spread = np.median(np.abs(centred), axis=0)
    rate = np.median(np.abs(slope), axis=0)
    omega = np.where((spread > 0) & (rate > 0), rate / np.where(spread > 0, spread, 1.0), 1.0)
    return np.sqrt(centred**2 + (slope / omega) ** 2)


def noise_level(recordings: list[np.ndarray]) -> np.ndarray:
    """Each channel's white-noise deviation, pooled over the recordings: ``median|Δx| / (0.6745 √2)``.

    The first differences of white noise of deviation ``σ`` have a median absolute value of
    ``0.6745 √2 σ``; a motion's slope adds to them, so in a moving phase this is an upper bound.

    Returns
    -------
    ndarray of shape (D,)
    """
    steps = np.concatenate([np.abs(np.diff(x, axis=0)) for x in recordings])
    return np.median(steps, axis=0) / (0.6745 * math.sqrt(2.0))


def motion_scale(recordings: list[np.ndarray]) -> int | None:
    """Steps over which the motion moves farther than its noise, or None where it never does.

    The smallest lag ``L`` at which the mean squared change over ``L`` steps, summed over the
    channels and pooled over the recordings (the variogram ``γ(L)``), is twice what white noise alone
    gives, ``2 Σ_c σ_c²`` (``σ_c`` each channel's :func:`noise_level`): the change that the motion
    adds is then as large as the noise's. A window shorter than that sees the noise, not the motion:
    it is the time scale of a recording without a period, such as smooth moves between holds.
    ``γ`` is read at doubling lags, then bisected between the last two (it grows with the lag
    until the motion turns back, which a period would show).

    Parameters
    ----------
    recordings : list of ndarray, each (T_i, D)
        The recordings, scaled alike (the noise and the changes are compared channel by channel
        in the same units).

    Returns
    -------
    int or None
        ``L``, at most half the shortest recording; None where ``γ`` stays below that level.
    """
    recordings = [check_trajectory(r, "recordings") for r in recordings]
    noise = 2.0 * float(np.sum(noise_level(recordings) ** 2))
    longest = min(x.shape[0] for x in recordings) // 2

    def moves(lag: int) -> bool:
        sums = [(np.sum((x[lag:] - x[:-lag]) ** 2), x.shape[0] - lag) for x in recordings]
        change = sum(s for s, _ in sums) / sum(n for _, n in sums)
        return change > 0.0 and change >= 2.0 * noise

    if longest < 1:
        return None
    low, high = 0, 1  # not moves(low) (0: no lag), moves(high) once found
    while not moves(high):
        if high >= longest:
            return None
        low, high = high, min(2 * high, longest)
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (low, middle) if moves(middle) else (middle, high)
    return high


def local_descriptors(
    scaled: list[np.ndarray], w0: int, median_sizes: Any, scales: Any, log_amplitudes: bool = False, levels: bool = True
) -> list[np.ndarray]:
    """Per-step raw-signal descriptors of each (scaled) recording.

    The phase-invariant amplitude of :func:`quadrature_amplitude` (local level and slope
    over ``w0`` steps, its frequency pooled over the recordings, so that an amplitude means
    the same in each), running-median filtered over each of ``median_sizes`` steps (a jump
    puts a spike ``w0`` steps wide into the local slope; a median over several times that
    removes it, where a mean would smear it into a short false phase), then
    :func:`window_features` at ``scales``.

    With ``log_amplitudes``, both amplitudes, the quadrature amplitude and the spread about the
    local line, are ``log(a + ν)``, ``ν`` each channel's :func:`noise_level` (at least 0.001):
    two quiet motions then differ by their amplitudes' ratio as two loud ones do, and an
    amplitude within the noise is the noise.

    Without ``levels``, the local level at each scale is left out (level, slope and spread become
    slope and spread): for a caller that reads the position elsewhere.

    Returns
    -------
    list of ndarray, each (T_i, D (len(median_sizes) + 3 len(scales))), or (T_i, D (len(median_sizes) + 2 len(scales))) without ``levels``
    """
    d = scaled[0].shape[1]
    base = np.concatenate([window_features(x, [w0]) for x in scaled])
    amplitude = quadrature_amplitude(base[:, :d], base[:, d : 2 * d] / w0)
    splits = np.cumsum([x.shape[0] for x in scaled])[:-1]
    noise = np.maximum(noise_level(scaled), 1e-3) if log_amplitudes else None
    out = []
    for x, a in zip(scaled, np.split(amplitude, splits)):
        medians = [running_median(a, size) for size in median_sizes]
        stats = window_features(x, scales).reshape(x.shape[0], len(scales), 3, d)  # level, slope, spread
        if noise is not None:
            medians = [np.log(m + noise) for m in medians]
            stats[:, :, 2] = np.log(stats[:, :, 2] + noise)
        if not levels:
            stats = stats[:, :, 1:]
        out.append(np.concatenate([*medians, stats.reshape(x.shape[0], -1)], axis=1))
    return out


def log_energy(scaled: list[np.ndarray], w0: int, median_sizes: Any, scales: Any) -> list[np.ndarray]:
    """How much the whole body moves, per step: the amplitudes of :func:`local_descriptors` over all channels together.

    Each of the descriptors' amplitudes (the quadrature amplitude's running medians over each of
    ``median_sizes``, then the spread about the local line at each of ``scales``) is taken as the
    root of the channels' squares, which does not depend on the direction of the motion, and as
    ``log(a + ν)`` with ``ν`` the root of the channels' squared :func:`noise_level` (at least 0.001):
    a ratio scale, on which the motion within the noise is the noise.

    Returns
    -------
    list of ndarray, each (T_i, len(median_sizes) + len(scales))
    """
    nu = max(float(np.linalg.norm(noise_level(scaled))), 1e-3)
    return [np.log(norms + nu) for norms in amplitude_norms(scaled, w0, median_sizes, scales)]


def amplitude_norms(scaled: list[np.ndarray], w0: int, median_sizes: Any, scales: Any) -> list[np.ndarray]:
    """The amplitudes of :func:`local_descriptors` (linear), each the root of the channels' squares (:func:`log_energy` before its log).

    Returns
    -------
    list of ndarray, each (T_i, len(median_sizes) + len(scales))
    """
    d = scaled[0].shape[1]
    n_medians, n_scales = len(median_sizes), len(scales)
    # local_descriptors' blocks of d columns: the medians, then level, slope, spread at each scale
    amplitudes = [*range(n_medians), *(n_medians + 3 * s + 2 for s in range(n_scales))]
    return [np.linalg.norm(rows.reshape(rows.shape[0], -1, d)[:, amplitudes], axis=2) for rows in local_descriptors(scaled, w0, median_sizes, scales)]


def speed_lengths(window: int, shortest: int, n_scales: int = 3) -> list[int]:
    """The lengths :func:`log_speeds` reads: ``window · 4^k`` for ``k < n_scales``, each longer one at most ``shortest // 2``."""
    window = check_int(window, "window", minimum=2)
    n_scales = check_int(n_scales, "n_scales", minimum=1)
    return [window * 4**k for k in range(n_scales) if k == 0 or window * 4**k <= shortest // 2]


def log_speeds(scaled: list[np.ndarray], window: int, n_scales: int = 3) -> list[np.ndarray]:
    """How fast the whole body moves over ``window, 4 window, 16 window, ...`` steps, per step, on a log scale.

    At each length ``L`` of :func:`speed_lengths`: the norm over the channels of each one's least-squares
    change across ``L`` steps (:func:`window_features`' slope times ``L``), as ``log(v + ν_L)`` above what
    white noise alone gives, ``ν_L² = Σ_c 12 σ_c² / L`` (``σ_c`` each channel's :func:`noise_level`; at least
    0.001). A move slower than a window, a reach over many, leaves its noise only over several windows,
    where an oscillation comes back; a hold never does.

    A window that straddles a change point smears it over ``L`` steps: each step reads the change of
    whichever of the three windows of ``L`` steps that end at it, are centred on it or start at it fits
    its line best (least spread about it, summed over the channels: Kuwahara's edge-preserving choice),
    which lies within one phase wherever one does.

    Parameters
    ----------
    scaled : list of ndarray, each (T_i, D)
        The recordings, each channel scaled as the caller clusters them.
    window : int
        The shortest length, in steps (the segmenter's window).
    n_scales : int
        How many lengths, each four times the one before.

    Returns
    -------
    list of ndarray, each (T_i, len(speed_lengths(window, min T_i, n_scales)))
    """
    d = scaled[0].shape[1]
    lengths = speed_lengths(window, min(x.shape[0] for x in scaled), n_scales)
    sigma2 = float(np.sum(noise_level(scaled) ** 2))
    out = []
    for x in scaled:
        steps = np.arange(x.shape[0])
        columns = []
        for length in lengths:
            stats = window_features(x, [length])
            change, misfit = np.linalg.norm(stats[:, d : 2 * d], axis=1), np.sum(stats[:, 2 * d :] ** 2, axis=1)
            sides = np.clip(steps + np.array([[-(length // 2)], [0], [length // 2]]), 0, x.shape[0] - 1)
            chosen = sides[np.argmin(misfit[sides], axis=0), steps]
            columns.append(np.log(change[chosen] + max(math.sqrt(12.0 * sigma2 / length), 1e-3)))
        out.append(np.stack(columns, axis=1))
    return out


def reliability(rows: list[np.ndarray], lags: Any) -> np.ndarray:
    """Each column's share of variance that is not the noise of its estimate: ``1 − ½ mean(Δ²) / var``, in ``[0, 1]``.

    ``Δ`` are the column's differences ``lags[k]`` rows apart within each recording: where two estimates that
    share no sample differ as much as any two rows, the column only carries noise (0); where it changes only
    between phases, it is all signal (1).

    Parameters
    ----------
    rows : list of ndarray, each (n_i, C)
        The columns of each recording, rows in time order.
    lags : sequence of int
        For each column, how many rows apart its estimates share no sample.

    Returns
    -------
    ndarray of shape (C,)
    """
    stacked = np.concatenate(rows)
    variance = stacked.var(axis=0)
    out = np.ones(stacked.shape[1])
    for k, lag in enumerate(lags):
        lag = check_int(lag, "lags", minimum=1)
        steps = [r[lag:, k] - r[:-lag, k] for r in rows if r.shape[0] > lag]
        if steps:
            noise = 0.5 * float(np.mean(np.concatenate(steps) ** 2))
            out[k] = min(1.0, max(0.0, 1.0 - noise / max(float(variance[k]), 1e-12)))
    return out


def standardised_block(features: np.ndarray) -> np.ndarray:
    """Columns z-scored, then divided by ``sqrt(n_columns)``: the block's total variance is 1."""
    z = (features - features.mean(axis=0)) / (features.std(axis=0) + 1e-12)
    return z / math.sqrt(features.shape[1])


class Windows:
    """Low-pass filtered, resampled windows of one scaled recording, centred every ``stride`` steps.

    A window is described, per channel, by its mean level, its least-squares slope and the
    magnitude spectrum of what remains after removing that line. The spectrum depends little
    on where in its cycle a periodic motion is (level and slope do, over a cycle), so the
    windows of one periodic phase lie closer to each other than to another phase's. Each window is low-pass filtered (a box of ``w / L`` samples)
    and resampled to ``L = min(w, 24)`` points per channel, so the description's size does
    not grow with ``w``.
    """

    def __init__(self, x: np.ndarray, window: int, stride: int) -> None:
        self.n_points = min(window, _RESAMPLED)
        box = max(1, int(round(window / self.n_points)))
        self.smooth = uniform_filter1d(x, size=box, axis=0, mode="nearest") if box > 1 else x
        # the sample nearest the middle of each of L equal parts of the window: L distinct steps
        offsets = np.floor((np.arange(self.n_points) + 0.5) * (window / self.n_points)).astype(np.intp)
        self.offsets = offsets - window // 2
        self.centres = np.arange(0, x.shape[0], stride, dtype=np.intp)

    def __len__(self) -> int:
        return self.centres.size

    def parts(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Windows ``rows`` (indices into ``centres``) as their mean level and slope ``(n, D)`` and what
        remains after removing that line ``(n, L, D)``."""
        idx = np.clip(self.centres[rows][:, None] + self.offsets[None, :], 0, self.smooth.shape[0] - 1)
        win = self.smooth[idx]  # (n, L, D)
        level = win.mean(axis=1)
        ramp = np.linspace(-1.0, 1.0, win.shape[1])
        slope = np.einsum("l,nld->nd", ramp, win) / np.sum(ramp**2)
        return level, slope, win - level[:, None] - slope[:, None] * ramp[None, :, None]

    def get(self, rows: np.ndarray) -> np.ndarray:
        """Windows ``rows`` (indices into ``centres``) as an ``(len(rows), L·D)`` float32 array."""
        level, slope, detr = self.parts(rows)
        mag = np.abs(np.fft.rfft(detr, axis=1))[:, 1:] / detr.shape[1]
        return np.concatenate([level, slope, mag.reshape(len(rows), -1)], axis=1).astype(np.float32)
