"""The encoder chain: device lines (or log samples) in, checked states out.

:class:`EncoderStream` parses each line (``lines``), undoes the device-time and counter
wraps, checks the sample, maps device time to host time (``timebase``), differentiates
(``differentiator``) and converts counts to angles (``geometry``). Bad input is counted
in :class:`StreamCounters` and never stops the stream:

- a line that does not parse is ``garbage``;
- a sample whose device time is not after the last accepted one is ``time_backwards``;
- a sample whose angle moved more than ``max_step_rad`` from the last accepted one
  (within ``max_gap_s``) is a ``count_jump``;
- ``restart_after_samples`` such rejections in a row that agree with one another are a
  new segment (a device that restarted, a counter that was reset): ``device_restarts``;
  the clock fit and the differentiator start again, from the first sample of the run
  (so those samples are counted as rejected, but not lost);
- a sample more than ``max_gap_s`` after the last starts a new differentiator window
  (``gaps``): a rate is never taken across a hole.

Every accepted sample is given out exactly once, in order, with ``sample_index`` its
number among the accepted ones (``samples - 1`` for the latest).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

from slung_sim.encoder.differentiator import (
    DifferentiatedSample,
    LocalPolynomialDifferentiator,
)
from slung_sim.encoder.geometry import CounterUnwrap, EncoderGeometry
from slung_sim.encoder.lines import LineFormat, RawSample
from slung_sim.encoder.timebase import DeviceClockFit
from slung_sim.errors import SlungSimError


@dataclass(frozen=True)
class EncoderStreamConfig:
    """Settings of the chain (the node's parameters of the same names).

    Attributes
    ----------
    counts_per_revolution : float
        Swing channel counts per shaft turn [counts/rev].
    sign : int
        +1 or -1, so that the angle is positive toward +y [-].
    zero_offset_counts : float
        Swing channel counts at the zero angle [counts].
    counts_wrap : int
        The counter's modulus (65536 for 16 bits); 0 = it does not wrap [counts].
    yaw_counts_per_revolution : float
        Second (yaw) channel counts per turn; 0 = no yaw channel, yaw fields NaN.
    yaw_sign : int
        +1 or -1 for the yaw channel [-].
    yaw_zero_offset_counts : float
        Yaw channel counts at zero yaw [counts].
    time_wrap_ticks : int
        Modulus of the device's integer time (4294967296 for a 32-bit micros()); 0 =
        none [ticks].
    max_step_rad : float
        Largest angle change between consecutive samples taken as real (0.1 rad in
        1 ms is 100 rad/s, far beyond any sling load); 0 = no bound [rad].
    max_gap_s : float
        Device-time gap after which a rate window starts afresh [s].
    restart_after_samples : int
        Consecutive rejected samples, consistent with one another, taken as a new
        segment (device restart or counter reset) [-].
    rate_window_samples : int
        Odd number of samples of the rate fit; its delay is half of one less [-].
    rate_polynomial_order : int
        Degree of the local polynomial of the rate fit [-].
    clock_block_s : float
        Device-time block of the clock fit's lower envelope [s].
    clock_window_s : float
        Device-time span of the clock fit [s].
    transport_latency_s : float
        Known minimum transport delay, subtracted from the stamps [s].
    """

    counts_per_revolution: float = 4096.0
    sign: int = 1
    zero_offset_counts: float = 0.0
    counts_wrap: int = 0
    yaw_counts_per_revolution: float = 0.0
    yaw_sign: int = 1
    yaw_zero_offset_counts: float = 0.0
    time_wrap_ticks: int = 0
    max_step_rad: float = 0.1
    max_gap_s: float = 0.05
    restart_after_samples: int = 5
    rate_window_samples: int = 11
    rate_polynomial_order: int = 2
    clock_block_s: float = 0.5
    clock_window_s: float = 30.0
    transport_latency_s: float = 0.0

    def __post_init__(self) -> None:
        if self.rate_window_samples < 3 or self.rate_window_samples % 2 == 0:
            raise SlungSimError(f'rate_window_samples={self.rate_window_samples!r} must be '
                                'odd and >= 3')
        if not (math.isfinite(self.max_gap_s) and self.max_gap_s > 0.0):
            raise SlungSimError(f'max_gap_s={self.max_gap_s!r} must be finite and > 0')
        if not (math.isfinite(self.max_step_rad) and self.max_step_rad >= 0.0):
            raise SlungSimError(f'max_step_rad={self.max_step_rad!r} must be >= 0')
        if self.restart_after_samples < 1:
            raise SlungSimError(f'restart_after_samples={self.restart_after_samples!r} '
                                'must be >= 1')
        if self.time_wrap_ticks < 0:
            raise SlungSimError(f'time_wrap_ticks={self.time_wrap_ticks!r} must be >= 0')
        if not (math.isfinite(self.yaw_counts_per_revolution)
                and self.yaw_counts_per_revolution >= 0.0):
            raise SlungSimError(f'yaw_counts_per_revolution='
                                f'{self.yaw_counts_per_revolution!r} must be >= 0 (0: none)')
        self.geometry()   # checks the swing channel
        self.yaw_geometry()

    def geometry(self) -> EncoderGeometry:
        """The swing channel's geometry."""
        return EncoderGeometry(self.counts_per_revolution, self.sign,
                               self.zero_offset_counts)

    def yaw_geometry(self) -> EncoderGeometry | None:
        """The yaw channel's geometry, or None without one."""
        if self.yaw_counts_per_revolution == 0.0:
            return None
        return EncoderGeometry(self.yaw_counts_per_revolution, self.yaw_sign,
                               self.yaw_zero_offset_counts)

    @property
    def rate_delay_samples(self) -> int:
        """Samples between a sample and the one that completes its rate window [-]."""
        return (self.rate_window_samples - 1) // 2


class EncoderState(NamedTuple):
    """One state given out by the stream.

    Attributes
    ----------
    sample_index : int
        The accepted sample's index since the start [-].
    stamp_s : float
        Host (ROS) time of the sampling instant [s].
    device_time_s : float
        The device's own time of the sample (wraps undone) [s].
    swing_angle_rad, swing_rate_rad_s : float
        theta [rad] and theta' [rad/s] (NaN rate from a one-sample window).
    yaw_angle_rad, yaw_rate_rad_s : float
        Yaw and its rate; NaN without a yaw channel.
    """

    sample_index: int
    stamp_s: float
    device_time_s: float
    swing_angle_rad: float
    swing_rate_rad_s: float
    yaw_angle_rad: float
    yaw_rate_rad_s: float


@dataclass
class StreamCounters:
    """What the stream has seen (all since the start) [-]."""

    lines: int = 0
    samples: int = 0
    published: int = 0
    garbage: int = 0
    time_backwards: int = 0
    count_jumps: int = 0
    gaps: int = 0
    device_restarts: int = 0
    last_problem: str = ''
    problems: int = field(default=0)

    def as_dict(self) -> dict[str, int | str]:
        return dict(self.__dict__)


class DeviceClock(Protocol):
    """What the stream needs of a time base (DeviceClockFit, FixedOffsetClock)."""

    @property
    def slope(self) -> float: ...

    def reset(self) -> None: ...

    def add(self, device_time_s: float, host_time_s: float) -> None: ...

    def host_time_s(self, device_time_s: float) -> float: ...


class FixedOffsetClock:
    """Host time = device time + ``offset_s``: a log replayed on a chosen time base."""

    slope = 1.0

    def __init__(self, offset_s: float) -> None:
        self.offset_s = float(offset_s)

    def reset(self) -> None:
        """Nothing to forget."""

    def add(self, device_time_s: float, host_time_s: float) -> None:
        """Arrivals do not move a fixed offset."""

    def host_time_s(self, device_time_s: float) -> float:
        return device_time_s + self.offset_s


class _Rejection(NamedTuple):
    kind: str
    device_time_s: float
    counts: float
    sample: RawSample
    host_time_s: float


class EncoderStream:
    """Lines or samples in, :class:`EncoderState` out; see the module docstring.

    Parameters
    ----------
    config : EncoderStreamConfig
    clock : DeviceClockFit or FixedOffsetClock, optional
        Default: a DeviceClockFit with the config's block, window and latency.
    line_format : LineFormat, optional
        For :meth:`push_line`; default ``<time_us>,<counts>``.
    """

    def __init__(self, config: EncoderStreamConfig, clock: DeviceClock | None = None,
                 line_format: LineFormat | None = None) -> None:
        self.config = config
        self.geometry = config.geometry()
        self.yaw_geometry = config.yaw_geometry()
        self.line_format = line_format or LineFormat()
        if self.yaw_geometry is not None and not self.line_format.has_yaw:
            raise SlungSimError(
                f'yaw_counts_per_revolution={config.yaw_counts_per_revolution!r} needs a '
                f'line_format with a (?P<yaw_counts>...) group; {self.line_format.text!r} '
                'has none')
        self.clock: DeviceClock = clock if clock is not None else DeviceClockFit(
            config.clock_block_s, config.clock_window_s, config.transport_latency_s)
        self.counters = StreamCounters()
        self._max_step_counts = config.max_step_rad / self.geometry.resolution_rad
        half = config.rate_delay_samples
        self._swing = LocalPolynomialDifferentiator(half, config.rate_polynomial_order)
        self._yaw = LocalPolynomialDifferentiator(half, config.rate_polynomial_order)
        self._time_unwrap = CounterUnwrap(config.time_wrap_ticks)
        self._counts_unwrap = CounterUnwrap(config.counts_wrap)
        self._last: tuple[float, float] | None = None   # accepted (device time, counts)
        self._rejections: list[_Rejection] = []
        self._last_stamp_s = -math.inf
        self._recent: deque[tuple[float, float]] = deque()   # (device time, counts)

    # -- input -------------------------------------------------------------------
    def push_line(self, line: str, host_time_s: float) -> list[EncoderState]:
        """Take one device line that arrived at ``host_time_s``."""
        self.counters.lines += 1
        parsed = self.line_format.parse(line)
        if isinstance(parsed, str):
            self._problem('garbage', parsed)
            return []
        return self.push_sample(parsed, host_time_s)

    def push_sample(self, sample: RawSample, host_time_s: float) -> list[EncoderState]:
        """Take one parsed sample that arrived at ``host_time_s``."""
        device_time = sample.device_time_s
        if sample.device_time_ticks is not None and self.config.time_wrap_ticks:
            ticks = self._time_unwrap.peek(sample.device_time_ticks)
            device_time = ticks * (self.line_format.tick_s or 1.0)
        counts = float(self._counts_unwrap.peek(sample.counts))
        out: list[EncoderState] = []
        if self._last is not None:
            last_time, last_counts = self._last
            step_s = device_time - last_time
            kind = ''
            if step_s <= 0.0:
                kind = 'time_backwards'
                reason = (f'device time {device_time!r} s is not after the last sample\'s '
                          f'{last_time!r} s')
            elif (self._max_step_counts and step_s <= self.config.max_gap_s
                  and abs(counts - last_counts) > self._max_step_counts):
                kind = 'count_jumps'
                reason = (f'counter moved {counts - last_counts:+.0f} counts in '
                          f'{step_s * 1e3:.3f} ms (bound {self._max_step_counts:.6g}, '
                          f'max_step_rad={self.config.max_step_rad!r})')
            if kind:
                self._problem(kind, reason)
                if not self._new_segment(_Rejection(kind, device_time, counts, sample,
                                                    host_time_s)):
                    return []
                # A new segment: the run of rejected samples that showed it is its
                # start, so none of them is lost.
                run = self._rejections[:-1]
                out.extend(self._restart())
                self.counters.device_restarts += 1
                for earlier in run:
                    out.extend(self.push_sample(earlier.sample, earlier.host_time_s))
                return out + self.push_sample(sample, host_time_s)
            elif step_s > self.config.max_gap_s:
                self.counters.gaps += 1
                self._note(f'gap of {step_s * 1e3:.1f} ms in device time before '
                           f'{device_time!r} s')
                out.extend(self._emit(self._swing.flush(), self._yaw.flush()))
        self._rejections.clear()
        # Accepted.
        if sample.device_time_ticks is not None and self.config.time_wrap_ticks:
            self._time_unwrap(sample.device_time_ticks)
        self._counts_unwrap(sample.counts)
        self._last = (device_time, counts)
        self.counters.samples += 1
        self.clock.add(device_time, host_time_s)
        self._recent.append((device_time, counts))
        while self._recent and self._recent[0][0] < device_time - 1.0:
            self._recent.popleft()
        yaw = []
        if self.yaw_geometry is not None:
            yaw_counts = float(sample.yaw_counts) if sample.yaw_counts is not None \
                else math.nan
            yaw = self._yaw.push(device_time, yaw_counts)
        out.extend(self._emit(self._swing.push(device_time, counts), yaw))
        return out

    def flush(self) -> list[EncoderState]:
        """Give out the samples still waiting for their rate windows (at the end)."""
        return self._emit(self._swing.flush(), self._yaw.flush())

    # -- zeroing -----------------------------------------------------------------
    def zero_here(self, window_s: float, rest_tolerance_rad: float) -> tuple[bool, str]:
        """Take the mean counts of the last ``window_s`` as the zero, if at rest.

        At rest means the counts spanned at most ``rest_tolerance_rad`` over the window.
        Returns ``(done, message)``.
        """
        if not self._recent:
            return False, 'no samples yet: nothing to zero on'
        newest = self._recent[-1][0]
        window = [c for t, c in self._recent if t >= newest - window_s]
        span_rad = (max(window) - min(window)) * self.geometry.resolution_rad
        if span_rad > rest_tolerance_rad:
            return False, (f'not at rest: the angle spanned {math.degrees(span_rad):.3f} deg '
                           f'over the last {window_s:g} s (at most '
                           f'{math.degrees(rest_tolerance_rad):.3f} deg)')
        zero = sum(window) / len(window)
        self.set_zero_offset_counts(zero)
        return True, (f'zero_offset_counts = {zero:.3f} (mean of {len(window)} samples '
                      f'over {window_s:g} s)')

    def set_zero_offset_counts(self, zero_offset_counts: float) -> None:
        """Use a new zero for the swing channel from the next state given out on."""
        self.geometry = EncoderGeometry(self.geometry.counts_per_revolution,
                                        self.geometry.sign, float(zero_offset_counts))

    # -- internals ---------------------------------------------------------------
    def _new_segment(self, rejection: _Rejection) -> bool:
        """Whether this rejection completes a run that starts a new segment."""
        previous = self._rejections[-1] if self._rejections else None
        consistent = previous is not None and previous.kind == rejection.kind and \
            0.0 < rejection.device_time_s - previous.device_time_s <= self.config.max_gap_s \
            and (not self._max_step_counts
                 or abs(rejection.counts - previous.counts) <= self._max_step_counts)
        if not consistent:
            self._rejections = []
        self._rejections.append(rejection)
        return len(self._rejections) >= self.config.restart_after_samples

    def _restart(self) -> list[EncoderState]:
        out = self._emit(self._swing.flush(), self._yaw.flush())
        self.clock.reset()
        self._time_unwrap.reset()
        self._counts_unwrap.reset()
        self._recent.clear()
        self._last = None
        self._rejections.clear()
        self._note('new segment: the device restarted or its counter was reset')
        return out

    def _emit(self, swing: list[DifferentiatedSample],
              yaw: list[DifferentiatedSample]) -> list[EncoderState]:
        out = []
        slope = self.clock.slope
        for index, sample in enumerate(swing):
            stamp = self.clock.host_time_s(sample.time_s)
            # A refreshed fit must never make a stamp go back.
            stamp = max(stamp, self._last_stamp_s + 1e-9)
            self._last_stamp_s = stamp
            if self.yaw_geometry is not None:
                yaw_angle = self.yaw_geometry.angle_rad(yaw[index].value)
                yaw_rate = self.yaw_geometry.rate_rad_s(yaw[index].rate) / slope
            else:
                yaw_angle = yaw_rate = math.nan
            out.append(EncoderState(
                sample_index=sample.sample_index, stamp_s=stamp, device_time_s=sample.time_s,
                swing_angle_rad=self.geometry.angle_rad(sample.value),
                # Rates per device second, made per host second.
                swing_rate_rad_s=self.geometry.rate_rad_s(sample.rate) / slope,
                yaw_angle_rad=yaw_angle, yaw_rate_rad_s=yaw_rate))
        self.counters.published += len(out)
        return out

    def _problem(self, kind: str, reason: str) -> None:
        setattr(self.counters, kind, getattr(self.counters, kind) + 1)
        self.counters.problems += 1
        self._note(f'{kind}: {reason}')

    def _note(self, text: str) -> None:
        self.counters.last_problem = text
