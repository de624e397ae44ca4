"""The pitch about its trailing angle, and the conical amplitude, for the monitor.

The paper's 42-inch runs end in "an approximately conical oscillation": the swing
(roll) and the pitch oscillate together, out of phase, so that the box's centre seen
from above runs round an ellipse instead of along a line. Two things are watched here,
from each LoadState's swing and pitch:

- the pitch about its running mean (:class:`RunningMean`): the pitch oscillates about the
  trailing angle atan(D / W), not about 0, and the envelope of a divergence detector is
  taken about 0; the pitch monitor (``watched_angle: pitch``) judges ``pitch - mean``.
- the conical amplitude (:class:`ConicalWatch`): the minor semi-axis of the orbit of
  ``(swing, pitch - mean)``. Over the last two swing periods the pair's covariance has
  eigenvalues ``a^2/2`` and ``b^2/2`` for an ellipse of semi-axes ``a >= b`` (whatever
  its tilt), so ``sqrt(2 l_min)`` is ``b`` exactly; 0 for a planar swing (a line, in any
  direction), and it grows when the orbit opens up. A log-linear fit of the amplitudes
  over the window gives its growth rate, judged with the divergence detector's
  thresholds (:class:`~slung_sim.monitor.divergence.DetectorConfig`).

Nothing here imports rclpy.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from slung_sim.monitor.divergence import (
    STATE_DIVERGED,
    STATE_GROWING,
    STATE_INSUFFICIENT_DATA,
    STATE_STABLE,
    DetectorConfig,
    growth_rate_standard_error_per_s,
)
from slung_sim.physics import analysis

#: Swing periods the conical amplitude is taken over (a whole number: exact for an ellipse).
ORBIT_PERIODS: int = 2


class RunningMean:
    """The mean of a signal over its last ``window_s`` seconds of samples.

    Finite samples enter (decimated to one per ``min_sample_interval_s``); NaN ones are
    skipped; a sample earlier than the last one by more than ``time_jump_s`` (a restart)
    empties the window. ``mean`` is NaN while empty.
    """

    def __init__(self, window_s: float, min_sample_interval_s: float = 0.0,
                 time_jump_s: float = 1e-6) -> None:
        self.window_s = float(window_s)
        self.min_sample_interval_s = float(min_sample_interval_s)
        self.time_jump_s = float(time_jump_s)
        self.clear()

    def clear(self) -> None:
        self._samples: deque[tuple[float, float]] = deque()
        self._sum = 0.0
        self._last_s = -math.inf

    @property
    def mean(self) -> float:
        return self._sum / len(self._samples) if self._samples else math.nan

    def update(self, t_s: float, value: float) -> float:
        """Take a sample; the mean after it."""
        if t_s < self._last_s - self.time_jump_s:
            self.clear()
        if math.isfinite(value) and t_s - self._last_s >= self.min_sample_interval_s \
                * (1.0 - 1e-9):
            self._samples.append((t_s, value))
            self._sum += value
            self._last_s = t_s
            start = t_s - self.window_s
            while self._samples and self._samples[0][0] < start:
                self._sum -= self._samples.popleft()[1]
            if len(self._samples) % 4096 == 0:    # no drift of the running sum
                self._sum = math.fsum(v for _, v in self._samples)
        return self.mean


class OrbitAxes(NamedTuple):
    """The semi-axes of the (swing, pitch) orbit: ``sqrt(2 l)`` of their covariance's
    eigenvalues [rad] (exact for an ellipse sampled evenly over whole periods)."""

    major_rad: float
    minor_rad: float


def orbit_semi_axes_rad(swing_rad: npt.ArrayLike, pitch_rad: npt.ArrayLike) -> OrbitAxes:
    """The orbit's major and minor semi-axes; NaN with fewer than 3 samples."""
    x = np.asarray(swing_rad, dtype=float)
    y = np.asarray(pitch_rad, dtype=float)
    if x.size < 3:
        return OrbitAxes(math.nan, math.nan)
    x = x - x.mean()
    y = y - y.mean()
    sxx, syy, sxy = float(np.mean(x * x)), float(np.mean(y * y)), float(np.mean(x * y))
    half_trace = 0.5 * (sxx + syy)
    radius = math.hypot(0.5 * (sxx - syy), sxy)
    return OrbitAxes(math.sqrt(2.0 * max(half_trace + radius, 0.0)),
                     math.sqrt(2.0 * max(half_trace - radius, 0.0)))


def conical_amplitude_rad(swing_rad: npt.ArrayLike, pitch_rad: npt.ArrayLike) -> float:
    """The minor semi-axis of the (swing, pitch) orbit [rad] (0 for a planar swing; NaN
    with fewer than 3 samples): :func:`orbit_semi_axes_rad`'s ``minor_rad``."""
    return orbit_semi_axes_rad(swing_rad, pitch_rad).minor_rad


@dataclass(frozen=True)
class ConicalVerdict:
    """The conical watch after one sample.

    Attributes
    ----------
    state : int
        STATE_* of the conical amplitude (DIVERGED by amplitude, latched; GROWING by
        growth rate; STABLE; INSUFFICIENT_DATA).
    amplitude_rad : float
        Conical amplitude at the newest evaluation [rad]; NaN when not estimated.
    growth_rate_per_s : float
        Its exponential growth rate over the window [1/s]; NaN when not estimated.
    mean_pitch_rad : float
        The pitch's running mean over the window (the trailing angle) [rad].
    """

    state: int = STATE_INSUFFICIENT_DATA
    amplitude_rad: float = math.nan
    growth_rate_per_s: float = math.nan
    mean_pitch_rad: float = math.nan


class ConicalWatch:
    """Sliding-window conical amplitude and its verdict, from (t, swing, pitch) samples.

    The window, decimation, evaluation period and thresholds are the detector's
    (``config``). At each evaluation the swing's dominant frequency gives the period;
    the conical amplitude is taken over the last :data:`ORBIT_PERIODS` periods of
    ``(swing, pitch - running mean)``; the evaluations within the window give the growth
    rate (least squares of ``ln(amplitude)``, with its standard error). Verdict:
    DIVERGED when the amplitude reaches ``amplitude_threshold_rad`` (latched with
    ``latch_diverged``); STABLE below ``min_amplitude_rad`` once the evaluations span
    ``min_cycles`` swing periods (a planar swing's 0 too); INSUFFICIENT_DATA before
    that, or with no growth rate; GROWING when the growth rate
    reaches ``growth_rate_threshold_per_s`` and ``growth_significance`` standard errors
    (cleared below ``growth_rate_clear_per_s``); else STABLE.
    """

    def __init__(self, config: DetectorConfig) -> None:
        self.config = config
        self.clear()

    def clear(self) -> None:
        config = self.config
        self._mean = RunningMean(config.window_s, config.min_sample_interval_s,
                                 config.time_jump_s)
        self._times: deque[float] = deque()
        self._swings: deque[float] = deque()
        self._pitches: deque[float] = deque()
        self._history: deque[tuple[float, float]] = deque()
        self._last_s = -math.inf
        self._next_evaluation_s = -math.inf
        self._frequency = math.nan
        self._verdict = ConicalVerdict()

    def reconfigure(self, config: DetectorConfig) -> None:
        """New thresholds from the next sample on (the window is kept)."""
        self.config = config
        self._mean.window_s = config.window_s
        self._next_evaluation_s = -math.inf

    @property
    def verdict(self) -> ConicalVerdict:
        return self._verdict

    def update(self, t_s: float, swing_rad: float, pitch_rad: float,
               swing_frequency_rad_s: float = math.nan) -> ConicalVerdict:
        """Take one sample; the verdict after it (NaN samples are skipped).

        ``swing_frequency_rad_s``: the swing's dominant frequency when the caller has it
        (the swing monitor's detector estimates it over the same window); NaN: it is
        estimated here.
        """
        config = self.config
        if t_s < self._last_s - config.time_jump_s:
            self.clear()
        mean = self._mean.update(t_s, pitch_rad)
        if not (math.isfinite(swing_rad) and math.isfinite(pitch_rad)) or t_s <= self._last_s:
            return self._verdict
        if t_s - self._last_s >= config.min_sample_interval_s * (1.0 - 1e-9):
            self._times.append(t_s)
            self._swings.append(swing_rad)
            self._pitches.append(pitch_rad)
            self._last_s = t_s
            start = t_s - config.window_s
            while self._times and self._times[0] < start:
                self._times.popleft()
                self._swings.popleft()
                self._pitches.popleft()
            while self._history and self._history[0][0] < start:
                self._history.popleft()
        if t_s >= self._next_evaluation_s:
            self._next_evaluation_s = t_s + config.evaluation_period_s
            self._evaluate(t_s, mean, swing_frequency_rad_s)
        return self._verdict

    def _evaluate(self, t_s: float, mean: float, frequency: float) -> None:
        config = self.config
        t = np.fromiter(self._times, dtype=float, count=len(self._times))
        swing = np.fromiter(self._swings, dtype=float, count=len(self._swings))
        if not math.isfinite(frequency):
            frequency = (analysis.dominant_frequency_rad_s(t, swing) if t.size >= 16
                         else math.nan)
        amplitude = math.nan
        if math.isfinite(frequency) and frequency > 0.0:
            self._frequency = frequency
            span_s = ORBIT_PERIODS * 2.0 * math.pi / frequency
            if t[-1] - t[0] >= span_s:
                first = int(np.searchsorted(t, t[-1] - span_s))
                pitch = np.fromiter(self._pitches, dtype=float, count=len(self._pitches))
                amplitude = conical_amplitude_rad(swing[first:], pitch[first:] - mean)
        if math.isfinite(amplitude):
            self._history.append((t_s, amplitude))
        growth, error = self._growth()
        previous = self._verdict.state
        latest = amplitude if math.isfinite(amplitude) else self._verdict.amplitude_rad
        cycles = ((self._history[-1][0] - self._history[0][0]) * self._frequency
                  / (2.0 * math.pi)) if len(self._history) >= 2 else 0.0
        if (math.isfinite(latest) and latest >= config.amplitude_threshold_rad) or (
                config.latch_diverged and previous == STATE_DIVERGED):
            state = STATE_DIVERGED
        elif cycles >= config.min_cycles and latest < config.min_amplitude_rad:
            state = STATE_STABLE      # a planar swing's 0 included (no growth to fit)
        elif not (cycles >= config.min_cycles and math.isfinite(growth)):
            state = STATE_INSUFFICIENT_DATA
        elif (growth >= config.growth_rate_threshold_per_s
              and growth >= config.growth_significance * error) or (
                previous == STATE_GROWING and growth >= config.growth_rate_clear_per_s):
            state = STATE_GROWING
        else:
            state = STATE_STABLE
        self._verdict = ConicalVerdict(state, latest, growth, mean)

    def _growth(self) -> tuple[float, float]:
        """Growth rate of the amplitudes in the window and its standard error [1/s]."""
        if len(self._history) < 3:
            return math.nan, math.nan
        times = np.array([h[0] for h in self._history])
        amplitudes = np.array([h[1] for h in self._history])
        if np.any(amplitudes <= 0.0):
            return math.nan, math.nan
        centred = times - times.mean()
        sxx = float(np.dot(centred, centred))
        if sxx <= 0.0:
            return math.nan, math.nan
        logs = np.log(amplitudes)
        slope = float(np.dot(centred, logs - logs.mean())) / sxx
        return slope, growth_rate_standard_error_per_s(times, amplitudes)
