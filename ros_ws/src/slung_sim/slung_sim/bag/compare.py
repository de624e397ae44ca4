"""Compare two traces of one quantity: sim against vision, vision against encoder.

The paper's Fig. 2 overlays the video-derived swing angle on the gimbal encoder's;
its frequency tables set simulated frequencies against measured ones. Here two traces
``a`` (the reference) and ``b`` are

1. resampled onto uniform grids (linear interpolation, NaN samples dropped first:
   a lost vision track leaves a gap that is bridged, not a hole);
2. aligned by the lag that maximises their cross-correlation, refined to a fraction
   of a sample by a parabola through the peak. ``lag_s > 0`` means ``b`` lags ``a``:
   ``b(t) ~ a(t - lag_s)``;
   The lag is also the offset between the two sources' clocks (a camera's and an
   encoder's): ``b``'s clock reads ``lag_s`` more than ``a``'s at one instant
   (:attr:`Comparison.clock_offset_s`), and it is removed before comparing;
3. compared on one time base, ``a``'s, over the interval both cover once aligned:
   RMS and maximum of ``b - a``, amplitude ratio (RMS of ``b`` about its mean over
   RMS of ``a`` about its mean), each trace's dominant frequency (from
   ``slung_sim.physics.analysis.dominant_frequency_rad_s``, the project's one
   estimator) and the phase by which ``b`` lags ``a`` at ``a``'s dominant frequency,
   ``omega_a lag_s`` wrapped into (-pi, pi].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

from slung_sim.errors import SlungSimError

#: Fewest finite samples a trace must have to be compared [-].
MIN_SAMPLES: int = 8


@dataclass(frozen=True)
class Trace:
    """A sampled quantity.

    Attributes
    ----------
    time_s
        Sample times, shape (N,), strictly increasing after NaN removal [s].
    value
        Samples, shape (N,); NaN = not measured [unit of the quantity].
    name
        Label for reports and plots, e.g. ``'vision /slung/tracked_angle'``.
    """

    time_s: np.ndarray
    value: np.ndarray
    name: str


@dataclass(frozen=True)
class Comparison:
    """The result of ``compare_traces``.

    Attributes
    ----------
    lag_s
        Cross-correlation lag of ``b`` behind ``a`` [s].
    time_s
        The common time base (``a``'s clock), shape (M,) [s].
    a_value, b_value
        Both traces on ``time_s``; ``b`` shifted by ``lag_s``, shape (M,).
    rms_error, max_error
        RMS and maximum absolute value of ``b - a`` on ``time_s`` [unit].
    amplitude_ratio
        RMS of ``b`` about its mean over that of ``a`` [-].
    frequency_a_rad_s, frequency_b_rad_s
        Dominant frequency of each trace (whole resampled trace) [rad/s].
    phase_lag_rad
        Phase of ``b`` behind ``a`` at ``frequency_a_rad_s``, in (-pi, pi] [rad].
    a_name, b_name
        The traces' labels.
    """

    lag_s: float
    time_s: np.ndarray
    a_value: np.ndarray
    b_value: np.ndarray
    rms_error: float
    max_error: float
    amplitude_ratio: float
    frequency_a_rad_s: float
    frequency_b_rad_s: float
    phase_lag_rad: float
    a_name: str
    b_name: str

    @property
    def clock_offset_s(self) -> float:
        """How much ``b``'s clock reads ahead of ``a``'s at one instant: ``lag_s`` (an
        event ``a`` stamps at t, ``b`` stamps at t + lag_s) [s]."""
        return self.lag_s

    def summary(self) -> dict[str, float | str]:
        """The scalar results, for a report or JSON."""
        return {
            'a': self.a_name, 'b': self.b_name, 'lag_s': self.lag_s,
            'clock_offset_s': self.clock_offset_s,
            'rms_error': self.rms_error, 'max_error': self.max_error,
            'amplitude_ratio': self.amplitude_ratio,
            'frequency_a_rad_s': self.frequency_a_rad_s,
            'frequency_b_rad_s': self.frequency_b_rad_s,
            'phase_lag_rad': self.phase_lag_rad,
            'samples': int(self.time_s.size),
        }


def clean_trace(trace: Trace) -> Trace:
    """Drop NaN samples and check the rest.

    Raises
    ------
    SlungSimError
        When shapes differ, times are not finite or not strictly increasing, or fewer
        than ``MIN_SAMPLES`` finite samples remain.
    """
    time_s = np.asarray(trace.time_s, dtype=np.float64)
    value = np.asarray(trace.value, dtype=np.float64)
    if time_s.ndim != 1 or time_s.shape != value.shape:
        raise SlungSimError(f'trace {trace.name!r}: time shape {time_s.shape} and value shape '
                            f'{value.shape} must be equal and 1-D')
    if not np.all(np.isfinite(time_s)):
        raise SlungSimError(f'trace {trace.name!r}: {np.count_nonzero(~np.isfinite(time_s))} '
                            'sample times are not finite')
    keep = np.isfinite(value)
    time_s, value = time_s[keep], value[keep]
    if time_s.size < MIN_SAMPLES:
        raise SlungSimError(f'trace {trace.name!r}: {time_s.size} finite samples; at least '
                            f'{MIN_SAMPLES} are needed')
    steps = np.diff(time_s)
    if np.any(steps <= 0.0):
        index = int(np.argmax(steps <= 0.0))
        raise SlungSimError(f'trace {trace.name!r}: sample times must increase strictly; '
                            f'time[{index + 1}] = {time_s[index + 1]!r} s follows '
                            f'{time_s[index]!r} s')
    return Trace(time_s, value, trace.name)


def resample_uniform(trace: Trace, step_s: float, start_s: float | None = None,
                     stop_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Linearly interpolate a clean trace onto ``start + k step`` within ``[start, stop]``.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Grid times and values, shape (K,).
    """
    start = trace.time_s[0] if start_s is None else start_s
    stop = trace.time_s[-1] if stop_s is None else stop_s
    count = math.floor((stop - start) / step_s + 1e-9) + 1
    grid = start + step_s * np.arange(count)
    return grid, np.interp(grid, trace.time_s, trace.value)


def cross_correlation_lag_s(a: np.ndarray, b: np.ndarray, step_s: float,
                            max_lag_s: float | None = None) -> float:
    """Lag of ``b`` behind ``a`` that maximises their cross-correlation [s].

    Parameters
    ----------
    a, b
        Uniformly sampled traces with the same step, shapes (Na,) and (Nb,), whose
        first samples are at the same time.
    step_s
        Their sample step [s].
    max_lag_s
        Search only ``|lag| <= max_lag_s``; None = as far as the traces overlap by at
        least half the shorter one.

    Returns
    -------
    float
        The lag, refined between samples by a parabola through the peak [s].
    """
    a0 = a - a.mean()
    b0 = b - b.mean()
    if not np.any(a0) or not np.any(b0):
        raise SlungSimError('cross-correlation: a trace is constant, so no lag is defined')
    # The Pearson coefficient over the overlap at each lag: the plain (biased) sum
    # shrinks with the overlap, which pulls its peak toward zero lag by about
    # 1 / (T omega^2) for a sine of frequency omega over a record of length T, and
    # the overlap's own means and spreads change with the lag too.
    def slide(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        correlated: np.ndarray = signal.correlate(x, y, mode='full', method='auto')
        return correlated

    ones_a, ones_b = np.ones(a0.size), np.ones(b0.size)
    count = np.maximum(np.rint(slide(ones_b, ones_a)), 1.0)
    sum_a, sum_b = slide(ones_b, a0), slide(b0, ones_a)
    covariance = slide(b0, a0) - sum_a * sum_b / count
    spread_a = slide(ones_b, a0 * a0) - sum_a ** 2 / count
    spread_b = slide(b0 * b0, ones_a) - sum_b ** 2 / count
    denominator = np.sqrt(np.clip(spread_a * spread_b, 0.0, None))
    correlation = np.where(denominator > 0.0, covariance / np.where(
        denominator > 0.0, denominator, 1.0), -np.inf)
    lags = signal.correlation_lags(b0.size, a0.size, mode='full')
    if max_lag_s is None:
        # Traces of different lengths (a 20 s video inside a 60 s encoder log) may be
        # offset by more than half the shorter: every lag with enough overlap counts.
        window = count >= max(min(a0.size, b0.size) // 2, 3)
    else:
        window = (np.abs(lags) <= math.floor(max_lag_s / step_s)) & (count >= 3)
    correlation, lags = correlation[window], lags[window]
    peak = int(np.argmax(correlation))
    shift = 0.0
    if 0 < peak < correlation.size - 1:
        left, centre, right = correlation[peak - 1:peak + 2]
        curvature = left - 2.0 * centre + right
        if curvature < 0.0:
            shift = 0.5 * (left - right) / curvature
    return float((lags[peak] + shift) * step_s)


def compare_traces(a: Trace, b: Trace, step_s: float | None = None,
                   max_lag_s: float | None = None) -> Comparison:
    """Align ``b`` on ``a`` by cross-correlation and compare them on one time base.

    Parameters
    ----------
    a
        The reference trace (e.g. the encoder).
    b
        The trace compared with it (e.g. vision).
    step_s
        Step of the uniform grid the lag is searched on [s]; default: the smaller median
        sample step of the two. The errors are evaluated at the coarser trace's own
        sample times, with the finer trace interpolated there.
    max_lag_s
        Largest lag searched [s] (see ``cross_correlation_lag_s``). For periodic
        traces, bound it below half a period to avoid a lag one period off.

    Returns
    -------
    Comparison
    """
    from slung_sim.physics.analysis import dominant_frequency_rad_s

    a, b = clean_trace(a), clean_trace(b)
    if step_s is None:
        step_s = float(min(np.median(np.diff(a.time_s)), np.median(np.diff(b.time_s))))
    if not math.isfinite(step_s) or step_s <= 0.0:
        raise SlungSimError(f'step_s: {step_s!r} must be finite and > 0')
    if max_lag_s is not None and (not math.isfinite(max_lag_s) or max_lag_s < 0.0):
        raise SlungSimError(f'max_lag_s: {max_lag_s!r} must be finite and >= 0')

    # Both grids start at their own first sample; the correlation lag is then
    # relative to that offset, which is added back.
    grid_a, uniform_a = resample_uniform(a, step_s)
    grid_b, uniform_b = resample_uniform(b, step_s)
    lag_s = (cross_correlation_lag_s(uniform_a, uniform_b, step_s, max_lag_s)
             + (grid_b[0] - grid_a[0]))

    start = max(a.time_s[0], b.time_s[0] - lag_s)
    stop = min(a.time_s[-1], b.time_s[-1] - lag_s)
    if stop - start < MIN_SAMPLES * step_s:
        raise SlungSimError(
            f'traces {a.name!r} and {b.name!r}: after alignment by {lag_s:.6g} s they '
            f'overlap for {max(stop - start, 0.0):.6g} s, less than {MIN_SAMPLES} samples')
    # The errors are taken where the coarser trace was sampled, the finer one
    # interpolated there: interpolating between a sparse trace's samples (30 fps video
    # against a 1 kHz simulation) would otherwise count as measurement error.
    if np.median(np.diff(b.time_s)) > np.median(np.diff(a.time_s)):
        inside = (b.time_s - lag_s >= start) & (b.time_s - lag_s <= stop)
        time_s = b.time_s[inside] - lag_s
        a_value, b_value = np.interp(time_s, a.time_s, a.value), b.value[inside]
    else:
        inside = (a.time_s >= start) & (a.time_s <= stop)
        time_s, a_value = a.time_s[inside], a.value[inside]
        b_value = np.interp(time_s + lag_s, b.time_s, b.value)
    error = b_value - a_value
    a_spread = float(np.sqrt(np.mean((a_value - a_value.mean()) ** 2)))
    b_spread = float(np.sqrt(np.mean((b_value - b_value.mean()) ** 2)))
    frequency_a = float(dominant_frequency_rad_s(grid_a, uniform_a))
    frequency_b = float(dominant_frequency_rad_s(grid_b, uniform_b))
    phase = math.remainder(frequency_a * lag_s, 2.0 * math.pi) if math.isfinite(
        frequency_a) else math.nan
    if phase == -math.pi:
        phase = math.pi
    return Comparison(
        lag_s=float(lag_s), time_s=time_s, a_value=a_value, b_value=b_value,
        rms_error=float(np.sqrt(np.mean(error ** 2))),
        max_error=float(np.max(np.abs(error))),
        amplitude_ratio=b_spread / a_spread if a_spread > 0.0 else math.nan,
        frequency_a_rad_s=frequency_a, frequency_b_rad_s=frequency_b,
        phase_lag_rad=phase, a_name=a.name, b_name=b.name)


def trace_from_bag(path: Path | str, topic: str, field: str,
                   time_field: str = 'stamp_s') -> Trace:
    """Read one field of one topic of a bag as a trace.

    Parameters
    ----------
    path
        Bag directory or file.
    topic
        Topic, e.g. ``/slung/load_state``.
    field
        Flattened field (see ``reader.read_topic_arrays``), e.g. ``swing_angle_rad``.
    time_field
        ``'stamp_s'`` (header stamp: the source's own time) or ``'log_s'`` (receive time).
    """
    from slung_sim.bag.reader import read_topic_arrays

    arrays = read_topic_arrays(path, topic)
    if field not in arrays:
        numeric = sorted(k for k, v in arrays.items() if v.dtype.kind in 'fiu')
        raise SlungSimError(f'field {field!r}: not in {topic!r} of {str(path)!r}; numeric '
                            f'fields are {numeric}')
    if time_field == 'log_s':
        time_s = arrays['log_time_ns'] * 1e-9
    elif time_field == 'stamp_s':
        if 'header.stamp' not in arrays:
            raise SlungSimError(f'time_field: {topic!r} has no header stamp; use log_s')
        time_s = arrays['stamp_s']
    else:
        raise SlungSimError(f"time_field: {time_field!r} is not 'stamp_s' or 'log_s'")
    if arrays[field].dtype.kind not in 'fiu':
        raise SlungSimError(f'field {field!r} of {topic!r} is not numeric')
    return Trace(np.asarray(time_s, dtype=np.float64),
                 np.asarray(arrays[field], dtype=np.float64), f'{topic} {field}')


def trace_from_csv(path: Path | str, counts_per_revolution: float | None = None,
                   sign: int = 1, zero_offset_counts: float = 0.0,
                   time_column: str = 'auto', value_column: str = 'auto',
                   time_unit: str = 'auto', value_unit: str = 'auto') -> Trace:
    """Read a CSV of angles as a trace [rad]: an encoder log (time and angle, or time
    and counts with ``counts_per_revolution``), a ``slung-track`` CSV or a
    ``slung-render`` truth CSV (columns as ``slung_sim.encoder.csv_log`` finds them)."""
    from slung_sim.encoder.csv_log import read_encoder_log
    from slung_sim.encoder.geometry import EncoderGeometry

    log = read_encoder_log(path, time_column, time_unit, value_column, value_unit)
    geometry = None
    if counts_per_revolution is not None:
        geometry = EncoderGeometry(counts_per_revolution, sign, zero_offset_counts)
    unit = '' if log.value_unit == 'rad' else ' as rad'
    return Trace(log.time_s, log.angle_rad(geometry),
                 f'{Path(path).name} {log.value_column}{unit}')
