"""The divergence detector: a sliding window of one angle and a verdict.

:class:`DivergenceDetector` takes samples one at a time, ``update(t_s, angle_rad)``,
from any angle source (the simulator, vision, an encoder, a bag) and keeps the verdict
that the monitor node publishes as DivergenceStatus. The angle is the swing, or the yaw
of the box (``monitor.watched_angle`` says which, with its reduction and defaults).
:func:`detect_over_trace` runs it over a whole recorded trace, so an offline verdict can
be compared with a live one.
Nothing here imports rclpy; the estimates are ``slung_sim.physics.analysis``'s.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.signal

from slung_sim.errors import SlungSimError
from slung_sim.physics import analysis

#: The verdicts; the same values as DivergenceStatus.msg's STATE_* constants.
STATE_INSUFFICIENT_DATA: int = 0
STATE_STABLE: int = 1
STATE_GROWING: int = 2
STATE_DIVERGED: int = 3
STATE_NAMES: dict[int, str] = {STATE_INSUFFICIENT_DATA: 'INSUFFICIENT_DATA',
                               STATE_STABLE: 'STABLE', STATE_GROWING: 'GROWING',
                               STATE_DIVERGED: 'DIVERGED'}

#: The triggers; DivergenceStatus.msg's TRIGGER_* values.
TRIGGER_NONE: int = 0
TRIGGER_AMPLITUDE: int = 1
TRIGGER_GROWTH_RATE: int = 2
TRIGGER_NAMES: dict[int, str] = {TRIGGER_NONE: 'none', TRIGGER_AMPLITUDE: 'amplitude',
                                 TRIGGER_GROWTH_RATE: 'growth_rate'}


@dataclass(frozen=True)
class DetectorConfig:
    """Thresholds and window of the detector; flat names with units (the monitor
    node's parameters).

    Attributes
    ----------
    window_s : float
        Length of the sliding window [s].
    evaluation_period_s : float
        Source time between two analyses of the window [s].
    min_sample_interval_s : float
        Decimation: samples closer than this to the last kept one are not kept [s]
        (0 keeps every sample).
    amplitude_threshold_rad : float
        Hard amplitude threshold: DIVERGED [rad].
    amplitude_confirm_samples : int
        Consecutive raw samples with |angle| >= the threshold that also give DIVERGED
        (before the envelope has the peak) [-].
    growth_rate_threshold_per_s : float
        Envelope growth rate that sets GROWING [1/s].
    growth_rate_clear_per_s : float
        Growth rate below which GROWING clears to STABLE (<= the threshold) [1/s].
    min_cycles : float
        Cycles the window must hold before any growth verdict [-].
    min_amplitude_rad : float
        Amplitude below which no growth verdict is given (noise floor) [rad].
    growth_significance : float
        GROWING also needs the growth rate to be this many standard errors above 0,
        the standard error of the envelope's log-linear fit; it keeps the scatter of a
        noisy envelope from passing for growth [-].
    hysteresis_fraction : float
        Zero-crossing band of the envelope, as a fraction of the window's largest
        |angle| (``analysis.peak_envelope``) [-].
    smoothing_cutoff_ratio : float
        Before the envelope, the window is low-passed (zero-phase Butterworth) at this
        multiple of its dominant frequency; 0 = no smoothing [-].
    time_jump_s : float
        A sample this much earlier than the previous one clears the window [s].
    latch_diverged : bool
        DIVERGED stays until the window is cleared (a reset of the source).
    """

    window_s: float = 20.0
    evaluation_period_s: float = 0.25
    min_sample_interval_s: float = 0.005
    amplitude_threshold_rad: float = 0.7
    amplitude_confirm_samples: int = 3
    growth_rate_threshold_per_s: float = 0.004
    growth_rate_clear_per_s: float = 0.002
    min_cycles: float = 5.0
    min_amplitude_rad: float = 0.05
    growth_significance: float = 3.0
    hysteresis_fraction: float = analysis.DEFAULT_HYSTERESIS_FRACTION
    smoothing_cutoff_ratio: float = 2.5
    time_jump_s: float = 1e-6
    latch_diverged: bool = True

    def __post_init__(self) -> None:
        def number(name: str) -> float:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise SlungSimError(f'{name}={value!r} must be a finite number')
            return float(value)

        for name in ('window_s', 'evaluation_period_s', 'amplitude_threshold_rad',
                     'time_jump_s'):
            if number(name) <= 0.0:
                raise SlungSimError(f'{name}={getattr(self, name)!r} must be > 0')
        for name in ('min_sample_interval_s', 'min_cycles', 'min_amplitude_rad',
                     'hysteresis_fraction', 'smoothing_cutoff_ratio',
                     'growth_significance'):
            if number(name) < 0.0:
                raise SlungSimError(f'{name}={getattr(self, name)!r} must be >= 0')
        number('growth_rate_threshold_per_s')
        number('growth_rate_clear_per_s')
        if self.growth_rate_threshold_per_s <= 0.0:
            raise SlungSimError(
                f'growth_rate_threshold_per_s={self.growth_rate_threshold_per_s!r} must be '
                f'> 0 (a stable swing has a growth rate <= 0)')
        if self.growth_rate_clear_per_s > self.growth_rate_threshold_per_s:
            raise SlungSimError(
                f'growth_rate_clear_per_s={self.growth_rate_clear_per_s!r} must not exceed '
                f'growth_rate_threshold_per_s={self.growth_rate_threshold_per_s!r} '
                f'(the hysteresis clears below the threshold)')
        if self.hysteresis_fraction >= 1.0:
            raise SlungSimError(f'hysteresis_fraction={self.hysteresis_fraction!r} must '
                                f'be < 1')
        if self.min_amplitude_rad >= self.amplitude_threshold_rad:
            raise SlungSimError(
                f'min_amplitude_rad={self.min_amplitude_rad!r} must be below '
                f'amplitude_threshold_rad={self.amplitude_threshold_rad!r}')
        if self.min_sample_interval_s * 16 > self.window_s:
            raise SlungSimError(
                f'min_sample_interval_s={self.min_sample_interval_s!r} leaves fewer than 16 '
                f'samples in window_s={self.window_s!r}')
        count = self.amplitude_confirm_samples
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise SlungSimError(f'amplitude_confirm_samples={count!r} must be an integer '
                                f'>= 1')
        if not isinstance(self.latch_diverged, bool):
            raise SlungSimError(f'latch_diverged={self.latch_diverged!r} must be a bool')

    @classmethod
    def from_parameters(cls, params: Mapping[str, Any]) -> DetectorConfig:
        """Validate flat parameters (missing ones take the defaults).

        Raises
        ------
        SlungSimError
            For an unknown name or a bad value, naming it.
        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise SlungSimError(f'unknown detector parameter(s) {unknown}; known: '
                                f'{sorted(names)}')
        values = dict(params)
        for f in fields(cls):
            if f.type in ('float', float) and isinstance(values.get(f.name), int) \
                    and not isinstance(values.get(f.name), bool):
                values[f.name] = float(values[f.name])
        return cls(**values)

    def to_parameters(self) -> dict[str, Any]:
        """The flat parameter dict."""
        return asdict(self)


@dataclass(frozen=True)
class DivergenceVerdict:
    """The detector's state after one sample; mirrors DivergenceStatus.msg.

    Floats are NaN when not estimated; ``time_to_threshold_s`` is +inf when the
    amplitude is not growing.
    """

    state: int = STATE_INSUFFICIENT_DATA
    trigger: int = TRIGGER_NONE
    time_s: float = math.nan
    amplitude_rad: float = math.nan
    growth_rate_per_s: float = math.nan
    growth_factor_per_cycle: float = math.nan
    damping_ratio: float = math.nan
    frequency_rad_s: float = math.nan
    time_to_threshold_s: float = math.inf
    cycles_in_window: float = 0.0
    window_sample_count: int = 0
    nan_sample_count: int = 0
    changed: bool = False

    @property
    def state_name(self) -> str:
        """``INSUFFICIENT_DATA``, ``STABLE``, ``GROWING`` or ``DIVERGED``."""
        return STATE_NAMES[self.state]

    @property
    def trigger_name(self) -> str:
        """``none``, ``amplitude`` or ``growth_rate``."""
        return TRIGGER_NAMES[self.trigger]

    def describe(self) -> str:
        """One line for a log: state, trigger and the estimates."""
        return (f'{self.state_name} (trigger {self.trigger_name}) at t={self.time_s:.6g} s: '
                f'amplitude {self.amplitude_rad:.4g} rad, frequency '
                f'{self.frequency_rad_s:.4g} rad/s, growth {self.growth_rate_per_s:.4g} 1/s '
                f'({self.growth_factor_per_cycle:.4g} per cycle), damping ratio '
                f'{self.damping_ratio:.4g}, time to threshold '
                f'{self.time_to_threshold_s:.4g} s, {self.cycles_in_window:.3g} cycles, '
                f'{self.nan_sample_count} NaN samples')


class DivergenceDetector:
    """Sliding-window divergence detection.

    Window and estimates
    --------------------
    Finite samples enter a window of the last ``window_s`` seconds, decimated to at most
    one sample per ``min_sample_interval_s`` (a 1 kHz simulator is far denser than a swing
    of a few rad/s needs, and the estimate is re-run on the whole window). NaN samples
    (vision lost the load) are skipped and counted. A sample no later than the previous
    one is a repeat (a lockstep simulator re-sending a state after a timeout) and is
    ignored; a sample more than ``time_jump_s`` before the previous one means the source
    restarted (a simulator reset, a bag looping) and clears the window.

    Every ``evaluation_period_s`` of source time the window is analysed:

    - amplitude: the latest peak of ``analysis.peak_envelope`` [rad];
    - frequency: ``analysis.dominant_frequency_rad_s`` [rad/s];
    - growth: ``analysis.growth_rate`` (per second and per cycle), and
      ``analysis.damping_ratio``;
    - cycles in the window: half the number of envelope peak spacings;
    - time to the threshold: ``ln(threshold / amplitude) / growth_rate`` when growing,
      0 above it, +inf otherwise.

    Verdict (DivergenceStatus.STATE_*)
    ----------------------------------
    - DIVERGED (trigger AMPLITUDE): the envelope amplitude, or ``amplitude_confirm_samples``
      consecutive raw samples, reach ``amplitude_threshold_rad``. Checked on every sample,
      not only at evaluations. It latches (``latch_diverged``) until the window is cleared.
    - GROWING (trigger GROWTH_RATE): the growth rate reaches
      ``growth_rate_threshold_per_s`` with at least ``min_cycles`` cycles in the window and
      an amplitude of at least ``min_amplitude_rad`` (below that, a measurement's noise
      floor makes the envelope, and so its growth, meaningless).
    - STABLE: growth estimated, below the threshold; GROWING clears back to STABLE only
      when the growth rate falls below ``growth_rate_clear_per_s`` (hysteresis).
    - INSUFFICIENT_DATA: fewer than ``min_cycles`` cycles (or no estimate yet).

    Parameters
    ----------
    config : DetectorConfig
    """

    def __init__(self, config: DetectorConfig) -> None:
        self.config = config
        self.nan_sample_count = 0
        self.repeated_sample_count = 0
        self.window_reset_count = 0
        self.clear()

    def clear(self) -> None:
        """Empty the window and forget the verdict (NaN and reset counts are kept)."""
        self._times: deque[float] = deque()
        self._angles: deque[float] = deque()
        self._last_time_s = -math.inf
        self._last_kept_s = -math.inf
        self._next_evaluation_s = -math.inf
        self._over_threshold_run = 0
        self._estimates: dict[str, float] = {}
        self._verdict = DivergenceVerdict(nan_sample_count=self.nan_sample_count)

    def reconfigure(self, config: DetectorConfig) -> None:
        """New thresholds from the next sample on; the window is kept."""
        self.config = config
        self._next_evaluation_s = -math.inf

    @property
    def verdict(self) -> DivergenceVerdict:
        """The latest verdict."""
        return self._verdict

    def update(self, t_s: float, angle_rad: float) -> DivergenceVerdict:
        """Take one sample and return the verdict after it.

        Parameters
        ----------
        t_s : float
            Sample time in the source's time base [s].
        angle_rad : float
            The watched angle (the swing, or the reduced yaw) [rad]; NaN means not
            measured (skipped and counted).

        Returns
        -------
        DivergenceVerdict
            ``changed`` is True when the state changed at this sample.
        """
        config = self.config
        t_s = float(t_s)
        angle_rad = float(angle_rad)
        if not math.isfinite(t_s):
            raise SlungSimError(f't_s={t_s!r} must be a finite time')
        if t_s < self._last_time_s - config.time_jump_s:
            self.window_reset_count += 1
            self.clear()
        if not math.isfinite(angle_rad):
            self.nan_sample_count += 1
            self._verdict = replace(self._verdict, nan_sample_count=self.nan_sample_count,
                                    changed=False)
            return self._verdict
        if t_s <= self._last_time_s:
            self.repeated_sample_count += 1
            self._verdict = replace(self._verdict, changed=False)
            return self._verdict
        self._last_time_s = t_s
        if t_s - self._last_kept_s >= config.min_sample_interval_s * (1.0 - 1e-9):
            self._times.append(t_s)
            self._angles.append(angle_rad)
            self._last_kept_s = t_s
            start = t_s - config.window_s
            while self._times and self._times[0] < start:
                self._times.popleft()
                self._angles.popleft()
        if abs(angle_rad) >= config.amplitude_threshold_rad:
            self._over_threshold_run += 1
        else:
            self._over_threshold_run = 0
        if t_s >= self._next_evaluation_s:
            self._estimates = self._estimate()
            self._next_evaluation_s = t_s + config.evaluation_period_s
        return self._decide(t_s)

    # -- internals ---------------------------------------------------------------------
    def _estimate(self) -> dict[str, float]:
        """Envelope, frequency, growth and damping of the window (NaN if not found)."""
        t = np.fromiter(self._times, dtype=float, count=len(self._times))
        x = np.fromiter(self._angles, dtype=float, count=len(self._angles))
        fraction = self.config.hysteresis_fraction
        frequency = analysis.dominant_frequency_rad_s(t, x)
        if not math.isfinite(frequency):
            # Fewer than two cycles: no frequency, so no smoothing and no trustworthy
            # envelope (noise near zero would make spurious half-cycles).
            return {}
        t, x = smoothed_window(t, x, frequency, self.config.smoothing_cutoff_ratio)
        peak_times, amplitudes = analysis.peak_envelope(t, x, fraction)
        # Cycles the envelope spans, never more than the window's length holds at the
        # dominant frequency (extra "peaks" would be noise).
        cycles = min(0.5 * max(peak_times.size - 1, 0),
                     (t[-1] - t[0]) * frequency / (2.0 * math.pi))
        estimates = {'amplitude_rad': float(amplitudes[-1]) if amplitudes.size else math.nan,
                     'cycles_in_window': cycles, 'frequency_rad_s': frequency}
        growth = analysis.growth_rate(t, x, fraction)
        estimates['growth_rate_standard_error_per_s'] = growth_rate_standard_error_per_s(
            peak_times, amplitudes)
        estimates['growth_rate_per_s'] = growth.growth_rate_per_s
        estimates['growth_factor_per_cycle'] = growth.growth_factor_per_cycle
        estimates['damping_ratio'] = analysis.damping_ratio(t, x, fraction)
        return estimates

    def _decide(self, t_s: float) -> DivergenceVerdict:
        config = self.config
        previous = self._verdict
        e = self._estimates
        amplitude = e.get('amplitude_rad', math.nan)
        growth = e.get('growth_rate_per_s', math.nan)
        cycles = e.get('cycles_in_window', 0.0)
        enough = cycles >= config.min_cycles and math.isfinite(growth)
        over = (amplitude >= config.amplitude_threshold_rad
                or self._over_threshold_run >= config.amplitude_confirm_samples)
        if over or (config.latch_diverged and previous.state == STATE_DIVERGED):
            state, trigger = STATE_DIVERGED, TRIGGER_AMPLITUDE
        elif not enough:
            state, trigger = STATE_INSUFFICIENT_DATA, TRIGGER_NONE
        elif amplitude < config.min_amplitude_rad:
            state, trigger = STATE_STABLE, TRIGGER_NONE
        elif (growth >= config.growth_rate_threshold_per_s and growth >= config.growth_significance
              * e.get('growth_rate_standard_error_per_s', math.nan)) or (
                previous.state == STATE_GROWING and growth >= config.growth_rate_clear_per_s):
            state, trigger = STATE_GROWING, TRIGGER_GROWTH_RATE
        else:
            state, trigger = STATE_STABLE, TRIGGER_NONE
        if state == STATE_DIVERGED and previous.state == STATE_DIVERGED:
            trigger = previous.trigger
        self._verdict = DivergenceVerdict(
            state=state, trigger=trigger, time_s=t_s, amplitude_rad=amplitude,
            growth_rate_per_s=growth,
            growth_factor_per_cycle=e.get('growth_factor_per_cycle', math.nan),
            damping_ratio=e.get('damping_ratio', math.nan),
            frequency_rad_s=e.get('frequency_rad_s', math.nan),
            time_to_threshold_s=time_to_threshold_s(
                amplitude, growth, config.amplitude_threshold_rad),
            cycles_in_window=cycles, window_sample_count=len(self._times),
            nan_sample_count=self.nan_sample_count, changed=state != previous.state)
        return self._verdict


def smoothed_window(t: np.ndarray, x: np.ndarray, frequency_rad_s: float,
                    cutoff_ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """The window low-passed at ``cutoff_ratio`` times its dominant frequency.

    Why: with measurement noise (0.5 deg on a video track) the envelope's peaks pick
    the largest noise sample near each crest, and their scatter makes the growth rate
    wander by as much as a real instability's. A zero-phase 4th-order Butterworth
    (``scipy.signal.sosfiltfilt``) at a few times the swing frequency removes almost
    all the noise and leaves the swing (attenuated by < 0.1% at ratio 2.5), so the
    envelope sees the swing. Non-uniform windows are first put on a uniform grid
    (``analysis.uniform_samples``).

    Parameters
    ----------
    t, x : ndarray, shape (n,)
        Window times [s] and angles [rad].
    frequency_rad_s : float
        Dominant frequency [rad/s]; NaN leaves the window as it is.
    cutoff_ratio : float
        Cutoff over the dominant frequency [-]; 0 leaves the window as it is.

    Returns
    -------
    t, x : ndarray
        The (possibly resampled) times and the smoothed angles.
    """
    if cutoff_ratio <= 0.0 or not math.isfinite(frequency_rad_s) or t.size < 16:
        return t, x
    t, x, dt = analysis.uniform_samples(t, x)
    nyquist_hz = 0.5 / dt
    cutoff_hz = cutoff_ratio * frequency_rad_s / (2.0 * math.pi)
    if cutoff_hz >= 0.9 * nyquist_hz:
        return t, x
    sos = scipy.signal.butter(4, cutoff_hz / nyquist_hz, output='sos')
    if x.size <= 3 * (2 * len(sos) + 1):
        return t, x
    return t, scipy.signal.sosfiltfilt(sos, x)


def growth_rate_standard_error_per_s(peak_times_s: np.ndarray, amplitudes: np.ndarray,
                                     ) -> float:
    """Standard error of the envelope's exponential growth rate [1/s].

    ``analysis.growth_rate`` fits ``ln(amplitude)`` against time by least squares; this
    is the textbook standard error of that slope, ``sqrt(SSR / (n - 2) / Sxx)``, from
    the same peaks. NaN with fewer than three peaks.

    Parameters
    ----------
    peak_times_s, amplitudes : ndarray, shape (n_peaks,)
        ``analysis.peak_envelope``'s output.
    """
    n = peak_times_s.size
    if n < 3 or np.any(amplitudes <= 0.0):
        return math.nan
    centred = peak_times_s - np.mean(peak_times_s)
    sxx = float(np.dot(centred, centred))
    if sxx <= 0.0:
        return math.nan
    logs = np.log(amplitudes)
    slope = float(np.dot(centred, logs - np.mean(logs))) / sxx
    residuals = logs - np.mean(logs) - slope * centred
    return math.sqrt(float(np.dot(residuals, residuals)) / (n - 2) / sxx)


def time_to_threshold_s(amplitude_rad: float, growth_rate_per_s: float,
                        threshold_rad: float) -> float:
    """Time for an envelope ``A exp(sigma t)`` to reach the threshold [s].

    0 at or above the threshold, +inf when not growing (sigma <= 0) and NaN when the
    amplitude or growth is not estimated.
    """
    if not (math.isfinite(amplitude_rad) and math.isfinite(growth_rate_per_s)):
        return math.nan if not math.isfinite(amplitude_rad) else math.inf
    if amplitude_rad >= threshold_rad:
        return 0.0
    if growth_rate_per_s <= 0.0 or amplitude_rad <= 0.0:
        return math.inf
    return math.log(threshold_rad / amplitude_rad) / growth_rate_per_s


@dataclass
class DivergenceTrace:
    """The detector run over a whole trace; arrays have one entry per input sample.

    Attributes
    ----------
    time_s : ndarray, shape (n,)
    state, trigger : ndarray of int, shape (n,)
        Verdict after each sample.
    amplitude_rad, growth_rate_per_s, frequency_rad_s, time_to_threshold_s : ndarray
        Estimates in force after each sample (NaN when not estimated).
    transitions : list of DivergenceVerdict
        The verdict at each change of state, in order.
    nan_sample_count : int
        NaN samples skipped.
    """

    time_s: np.ndarray
    state: np.ndarray
    trigger: np.ndarray
    amplitude_rad: np.ndarray
    growth_rate_per_s: np.ndarray
    frequency_rad_s: np.ndarray
    time_to_threshold_s: np.ndarray
    transitions: list[DivergenceVerdict] = field(default_factory=list)
    nan_sample_count: int = 0

    def first_time_in(self, *states: int) -> float:
        """Time of the first sample whose state is one of ``states`` [s]; NaN if none."""
        hits = np.flatnonzero(np.isin(self.state, states))
        return float(self.time_s[hits[0]]) if hits.size else math.nan

    @property
    def alert_time_s(self) -> float:
        """First time the verdict was GROWING or DIVERGED [s]; NaN if never."""
        return self.first_time_in(STATE_GROWING, STATE_DIVERGED)

    @property
    def final(self) -> DivergenceVerdict | None:
        """The last state change (None if the state never changed)."""
        return self.transitions[-1] if self.transitions else None


def detect_over_trace(time_s: npt.ArrayLike, swing_angle_rad: npt.ArrayLike,
                      config: DetectorConfig | None = None) -> DivergenceTrace:
    """Run a fresh detector over a recorded trace, sample by sample, as the monitor does.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times in the source's time base [s].
    swing_angle_rad : array_like, shape (n,)
        Swing angles [rad]; NaN samples are skipped and counted, as live.
    config : DetectorConfig, optional
        Default ``DetectorConfig()`` (the monitor's defaults).

    Returns
    -------
    DivergenceTrace

    Raises
    ------
    SlungSimError
        If the arrays are not 1-D of one length or a time is not finite.
    """
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(swing_angle_rad, dtype=float)
    if t.ndim != 1 or x.ndim != 1 or t.shape != x.shape:
        raise SlungSimError(f'time_s and swing_angle_rad must be 1-D arrays of one length, '
                            f'got shapes {t.shape} and {x.shape}')
    detector = DivergenceDetector(config if config is not None else DetectorConfig())
    n = t.size
    state = np.empty(n, dtype=np.int64)
    trigger = np.empty(n, dtype=np.int64)
    amplitude = np.empty(n)
    growth = np.empty(n)
    frequency = np.empty(n)
    to_threshold = np.empty(n)
    transitions: list[DivergenceVerdict] = []
    for i in range(n):
        verdict = detector.update(t[i], x[i])
        if verdict.changed:
            transitions.append(verdict)
        state[i], trigger[i] = verdict.state, verdict.trigger
        amplitude[i] = verdict.amplitude_rad
        growth[i] = verdict.growth_rate_per_s
        frequency[i] = verdict.frequency_rad_s
        to_threshold[i] = verdict.time_to_threshold_s
    return DivergenceTrace(t, state, trigger, amplitude, growth, frequency, to_threshold,
                           transitions, detector.nan_sample_count)
