"""Analysis of a swing-angle time series: frequency, envelope, growth, damping.

Shared by ``slung-cases`` and the divergence monitor (which calls these on a sliding
window). Every function takes ``t`` [s] and ``x`` (the swing angle [rad], or any
oscillating signal) as 1-D arrays of one length, and keeps one contract:

* malformed input raises :class:`SlungSimError`: arrays of different lengths or not
  1-D, non-finite values (a monitor drops NaN samples before calling), or times that
  do not strictly increase;
* a well-formed window with too little in it returns NaN (empty arrays for
  :func:`peak_envelope`): fewer than 16 samples or fewer than two cycles for the
  frequency, fewer than three envelope peaks for the growth, a signal that never
  leaves zero. This matches DivergenceStatus.msg's "NaN = not estimated".
"""
from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import scipy.optimize

from slung_sim.errors import SlungSimError

#: Fewest samples :func:`dominant_frequency_rad_s` works with.
MIN_FREQUENCY_SAMPLES: int = 16
#: Fewest cycles in the window for a frequency.
MIN_FREQUENCY_CYCLES: float = 2.0
#: Fewest envelope peaks for a growth rate.
MIN_GROWTH_PEAKS: int = 3
#: Default hysteresis band, as a fraction of the window's largest |x|.
DEFAULT_HYSTERESIS_FRACTION: float = 0.05
#: Relative spread of the sampling interval still treated as uniform.
UNIFORM_TOLERANCE: float = 1e-3


class GrowthRate(NamedTuple):
    """Envelope growth, fitted as ``A(t) = A_0 exp(growth_rate_per_s t)``.

    Attributes
    ----------
    growth_factor_per_cycle : float
        ``A(t + T) / A(t) = exp(growth_rate_per_s T)``, T the mean period [-].
    growth_rate_per_s : float
        Exponential rate [1/s]; negative when decaying.
    """

    growth_factor_per_cycle: float
    growth_rate_per_s: float


def _series(t: npt.ArrayLike, x: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.ndim != 1 or t.shape != x.shape:
        raise SlungSimError(f"t and x must be 1-D arrays of one length, got shapes "
                            f"{t.shape} and {x.shape}")
    for name, values in (("t", t), ("x", x)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise SlungSimError(f"{name} has {bad.size} non-finite value(s), first at index "
                                f"{bad[0]} ({values[bad[0]]!r}); drop them before analysis")
    if t.size > 1 and not np.all(np.diff(t) > 0.0):
        index = int(np.flatnonzero(np.diff(t) <= 0.0)[0])
        raise SlungSimError(f"t must strictly increase; t[{index}]={t[index]!r} >= "
                            f"t[{index + 1}]={t[index + 1]!r}")
    return t, x


def uniform_samples(t: npt.ArrayLike, x: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, float]:
    """``(t, x, dt)`` on a uniform grid: the input if uniform, else interpolated.

    Uniform means every interval is within :data:`UNIFORM_TOLERANCE` of the median.
    """
    t, x = _series(t, x)
    if t.size < 2:
        return t, x, math.nan
    steps = np.diff(t)
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) <= UNIFORM_TOLERANCE * dt:
        return t, x, dt
    grid = t[0] + dt * np.arange(math.floor((t[-1] - t[0]) / dt) + 1)
    return grid, np.interp(grid, t, x), dt


def dominant_frequency_rad_s(t: npt.ArrayLike, x: npt.ArrayLike) -> float:
    """Dominant angular frequency by FFT, refined beyond the bin width [rad/s].

    The mean is removed and a Hann window applied; the largest peak of an 8x
    zero-padded FFT is then refined by maximizing the windowed discrete-time Fourier
    transform's magnitude within one padded bin, so the estimate is not limited to the
    bin width ``2 pi / T_window``. The FFT needs uniform sampling: it is checked (every
    interval within 0.1% of the median), and a non-uniform window is first interpolated
    linearly onto a uniform grid at the median interval (:func:`uniform_samples`).

    Returns
    -------
    float
        NaN if the window has fewer than 16 samples, fewer than two cycles of its
        dominant component, or no variation.
    """
    t, x, dt = uniform_samples(t, x)
    if t.size < MIN_FREQUENCY_SAMPLES:
        return math.nan
    signal = x - np.mean(x)
    if not np.any(signal):
        return math.nan
    weighted = signal * np.hanning(signal.size)
    padded = 1 << math.ceil(math.log2(8 * signal.size))
    spectrum = np.abs(np.fft.rfft(weighted, padded))
    spectrum[0] = 0.0
    peak = int(np.argmax(spectrum))
    bin_width = 2.0 * math.pi / (padded * dt)
    coarse = peak * bin_width
    window_s = signal.size * dt
    if coarse * window_s < MIN_FREQUENCY_CYCLES * 2.0 * math.pi:
        return math.nan
    relative_t = t - t[0]

    def negative_magnitude(omega: float) -> float:
        return -float(abs(np.dot(weighted, np.exp(-1j * omega * relative_t))))

    refined = scipy.optimize.minimize_scalar(
        negative_magnitude, bounds=(coarse - bin_width, coarse + bin_width), method="bounded",
        options={"xatol": 1e-10 * coarse})
    return float(refined.x)


def zero_crossing_times(t: npt.ArrayLike, x: npt.ArrayLike, hysteresis_fraction: float = 0.0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Times of the zero crossings, linearly interpolated, and their directions (+1 up).

    With a hysteresis band, a crossing is counted once the signal has gone from beyond
    one edge of the band to beyond the other; its time is that of the last sign change
    in between.
    """
    t, x = _series(t, x)
    if t.size < 2:
        return np.empty(0), np.empty(0, dtype=int)
    band = hysteresis_fraction * float(np.max(np.abs(x)))
    state = np.where(x > band, 1, np.where(x < -band, -1, 0))
    known = np.flatnonzero(state)
    if known.size < 2:
        return np.empty(0), np.empty(0, dtype=int)
    flips = known[1:][np.diff(state[known]) != 0]
    previous = known[:-1][np.diff(state[known]) != 0]
    times = np.empty(flips.size)
    for k, (start, stop) in enumerate(zip(previous, flips, strict=True)):
        # The last sign change between the two band exits.
        segment = x[start:stop + 1]
        changes = np.flatnonzero(np.sign(segment[:-1]) != np.sign(segment[1:]))
        i = start + (changes[-1] if changes.size else 0)
        x0, x1 = x[i], x[i + 1]
        fraction = x0 / (x0 - x1) if x0 != x1 else 0.0
        times[k] = t[i] + fraction * (t[i + 1] - t[i])
    return times, state[flips].astype(int)


def mean_period_s(t: npt.ArrayLike, x: npt.ArrayLike) -> float:
    """Mean period from the first to the last upward zero crossing [s]; NaN if < 2."""
    times, directions = zero_crossing_times(t, x)
    upward = times[directions > 0]
    if upward.size < 2:
        return math.nan
    return float((upward[-1] - upward[0]) / (upward.size - 1))


def peak_envelope(t: npt.ArrayLike, x: npt.ArrayLike,
                  hysteresis_fraction: float = DEFAULT_HYSTERESIS_FRACTION
                  ) -> tuple[np.ndarray, np.ndarray]:
    """One peak per complete half-cycle, on any sampling.

    The signal is cut into half-cycles at its zero crossings, with a hysteresis band of
    ``hysteresis_fraction`` times the window's largest |x| so that noise near zero
    (video data) does not make spurious crossings. Each complete half-cycle (bounded by
    crossings on both sides) gives one peak: its largest |x|, refined by the parabola
    through the sample and its two neighbours. The first and last, incomplete,
    half-cycles are not used.

    Returns
    -------
    t_peaks : ndarray, shape (n_peaks,)
        Peak times [s].
    amplitudes : ndarray, shape (n_peaks,)
        Peak |x| (same unit as x).
    """
    t, x = _series(t, x)
    if t.size < 3 or not np.any(x):
        return np.empty(0), np.empty(0)
    band = hysteresis_fraction * float(np.max(np.abs(x)))
    state = np.where(x > band, 1, np.where(x < -band, -1, 0))
    known = np.flatnonzero(state)
    if known.size < 2:
        return np.empty(0), np.empty(0)
    boundaries = known[1:][np.diff(state[known]) != 0]
    peak_times, amplitudes = [], []
    for start, stop in itertools.pairwise(boundaries):
        sign = state[start]
        i = start + int(np.argmax(sign * x[start:stop]))
        time, value = t[i], abs(x[i])
        if 0 < i < t.size - 1:
            y0, y1, y2 = abs(x[i - 1]), abs(x[i]), abs(x[i + 1])
            curvature = y0 - 2.0 * y1 + y2
            left, right = t[i] - t[i - 1], t[i + 1] - t[i]
            if curvature < 0.0 and abs(left - right) <= UNIFORM_TOLERANCE * left:
                offset = 0.5 * (y0 - y2) / curvature
                if abs(offset) <= 1.0:
                    value = y1 - 0.25 * (y0 - y2) * offset
                    time = t[i] + offset * left
        peak_times.append(time)
        amplitudes.append(value)
    return np.array(peak_times), np.array(amplitudes)


def amplitude_at(t: npt.ArrayLike, x: npt.ArrayLike, t_query: float,
                 hysteresis_fraction: float = DEFAULT_HYSTERESIS_FRACTION) -> float:
    """Amplitude at ``t_query``: the latest envelope peak at or before it.

    Returns NaN if no complete half-cycle ends by then.
    """
    peak_times, amplitudes = peak_envelope(t, x, hysteresis_fraction)
    before = np.flatnonzero(peak_times <= t_query)
    return float(amplitudes[before[-1]]) if before.size else math.nan


def growth_rate(t: npt.ArrayLike, x: npt.ArrayLike,
                hysteresis_fraction: float = DEFAULT_HYSTERESIS_FRACTION) -> GrowthRate:
    """Exponential envelope growth, fitted by least squares to ln(peak amplitude).

    Returns
    -------
    GrowthRate
        ``(growth_factor_per_cycle, growth_rate_per_s)``; both NaN with fewer than
        three peaks. The cycle is twice the mean half-cycle spacing of the peaks.
    """
    peak_times, amplitudes = peak_envelope(t, x, hysteresis_fraction)
    if peak_times.size < MIN_GROWTH_PEAKS or np.any(amplitudes <= 0.0):
        return GrowthRate(math.nan, math.nan)
    rate = float(np.polyfit(peak_times - peak_times[0], np.log(amplitudes), 1)[0])
    period = 2.0 * float(np.mean(np.diff(peak_times)))
    return GrowthRate(math.exp(rate * period), rate)


def logarithmic_decrement(t: npt.ArrayLike, x: npt.ArrayLike,
                          hysteresis_fraction: float = DEFAULT_HYSTERESIS_FRACTION
                          ) -> float:
    """``delta = ln(A(t) / A(t + T)) = -ln(growth_factor_per_cycle)`` [-]; NaN as growth_rate."""
    factor = growth_rate(t, x, hysteresis_fraction).growth_factor_per_cycle
    return -math.log(factor) if math.isfinite(factor) else math.nan


def damping_ratio(t: npt.ArrayLike, x: npt.ArrayLike,
                  hysteresis_fraction: float = DEFAULT_HYSTERESIS_FRACTION) -> float:
    """``zeta = delta / sqrt(4 pi^2 + delta^2)`` [-]; negative when growing, NaN as above."""
    delta = logarithmic_decrement(t, x, hysteresis_fraction)
    return delta / math.sqrt(4.0 * math.pi ** 2 + delta ** 2) if math.isfinite(delta) else math.nan
