"""The margin trend of a run whose tunnel speed is stepped: a schedule, and a tracker.

:class:`SpeedSchedule` is ``--speed-schedule A:B:N --dwell-s D``: N speeds from A to B,
D seconds each. :class:`MarginTracker` takes a stream of samples (time, the tunnel speed
then, swing and yaw), cuts it where the speed changes, identifies each finished dwell
(after ``settle_s``, the transient of the step) and keeps the per-speed estimates and the
margin trend of all of them: the predicted zero-margin speed, its band, and the margin
at the current speed. :class:`LiveMargin` is what the monitor holds: the tracker fed
with samples tagged by the tunnel speed in force at their own time (the speeds'
stamps), and what the monitor publishes of it. None of it knows ROS.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import identify_modes
from slung_sim.modal.report import StepPrediction, step_predictions
from slung_sim.modal.sweep import SWING, YAW, SpeedPoint
from slung_sim.tunnel_speed import SpeedHistory

#: Speeds closer than this are one dwell [m/s].
SAME_SPEED_M_S: float = 1e-6
#: Most speeds in a schedule: it is published whole before the run starts, and the speed
#: topic keeps that many (``qos.TUNNEL_SPEED_QOS``) [-].
MAX_SCHEDULE_SPEEDS: int = 100


class SpeedSchedule(NamedTuple):
    """Speeds [m/s] held ``dwell_s`` [s] each, from t = 0."""

    speeds_m_s: tuple[float, ...]
    dwell_s: float

    @classmethod
    def parse(cls, text: str, dwell_s: float) -> SpeedSchedule:
        """``A:B:N`` and a dwell [s]; SlungSimError with the reason otherwise."""
        parts = text.split(":")
        try:
            low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
        except (ValueError, IndexError):
            raise SlungSimError(f"--speed-schedule {text!r} must be A:B:N (N speeds from A "
                                f"to B m/s)") from None
        if len(parts) != 3 or not (math.isfinite(low) and math.isfinite(high)
                                   and 0.0 < low < high and 2 <= count <= MAX_SCHEDULE_SPEEDS):
            raise SlungSimError(f"--speed-schedule {text!r} needs 0 < A < B and "
                                f"2 <= N <= {MAX_SCHEDULE_SPEEDS}")
        if not (math.isfinite(dwell_s) and dwell_s > 0.0):
            raise SlungSimError(f"--dwell-s {dwell_s!r} must be > 0 s")
        return cls(tuple(float(s) for s in np.linspace(low, high, count)), float(dwell_s))

    def speed_at(self, time_s: float) -> float:
        """The speed at ``time_s`` [s] (the last one after the schedule ends)."""
        index = min(int(max(time_s, 0.0) // self.dwell_s), len(self.speeds_m_s) - 1)
        return self.speeds_m_s[index]

    @property
    def duration_s(self) -> float:
        """The whole schedule [s]."""
        return self.dwell_s * len(self.speeds_m_s)


class MarginTracker:
    """Per-speed modal estimates of a stepped run, and their margin trend.

    Parameters
    ----------
    settle_s : float
        Left out at the start of each dwell (the response to the step) [s].
    min_samples : int
        A dwell with fewer samples after ``settle_s`` is not identified.
    channels : sequence of str
        The channels fed to :meth:`add` (``swing``, ``yaw``).
    """

    def __init__(self, settle_s: float = 2.0, min_samples: int = 200,
                 channels: Sequence[str] = (SWING, YAW)) -> None:
        if not (math.isfinite(settle_s) and settle_s >= 0.0):
            raise SlungSimError(f"settle_s={settle_s!r} must be >= 0")
        self.settle_s = float(settle_s)
        self.min_samples = int(min_samples)
        self.channels = tuple(channels)
        self.points: list[SpeedPoint] = []
        self.failures: list[str] = []
        self._speed = math.nan
        self._start = math.nan
        self._time: list[float] = []
        self._values: dict[str, list[float]] = {name: [] for name in self.channels}

    @property
    def current_speed_m_s(self) -> float:
        """The speed of the dwell being collected [m/s] (NaN before the first sample)."""
        return self._speed

    def add(self, time_s: float, speed_m_s: float, angles: dict[str, float]) -> bool:
        """One sample; True when it closed a dwell (and so the estimates may have changed)."""
        closed = False
        if not math.isnan(self._speed) and abs(speed_m_s - self._speed) > SAME_SPEED_M_S:
            closed = self.close_dwell()
        if math.isnan(self._speed) or closed:
            self._speed, self._start = float(speed_m_s), float(time_s)
        if time_s - self._start >= self.settle_s:
            self._time.append(float(time_s))
            for name in self.channels:
                self._values[name].append(float(angles.get(name, math.nan)))
        return closed

    def close_dwell(self) -> bool:
        """Identify the dwell collected so far and start afresh; True if it gave a point."""
        time = np.array(self._time)
        # A channel mostly NaN (not measured) or constant (a locked yaw) has no mode.
        values = {name: np.array(v) for name, v in self._values.items()
                  if v and np.mean(np.isfinite(v)) > 0.5 and np.nanmax(v) > np.nanmin(v)}
        speed = self._speed
        self._time = []
        self._values = {name: [] for name in self.channels}
        self._speed = math.nan
        if time.size < self.min_samples or not values or speed <= 0.0:
            return False
        try:
            identification = identify_modes(time, values)
        except SlungSimError as error:
            self.failures.append(f"{speed:.4g} m/s: {error}")
            return False
        self.points = sorted([p for p in self.points if abs(p.speed_m_s - speed)
                              > SAME_SPEED_M_S] + [SpeedPoint(speed, identification)],
                             key=lambda p: p.speed_m_s)
        return True

    def prediction(self) -> StepPrediction | None:
        """The trend of every dwell so far, the margin at the highest speed identified
        (None before the first)."""
        if not self.points:
            return None
        channels = [name for name in self.channels
                    if all(name in p.identification.residual_rms for p in self.points)]
        static = YAW if YAW in channels else SWING
        return step_predictions(self.points, static, channels)[-1]


#: Source time a sample waits before it is tagged with the speed in force at its time,
#: unless a newer speed already covers it [s]: a speed reaches the monitor a little
#: after the samples of its first steps (another topic, another writer), and a sample
#: tagged before its speed came would end the previous dwell with the new speed's data.
HOLD_S: float = 1.0


class MarginStatus(NamedTuple):
    """What the monitor publishes of the trend (DivergenceStatus' last fields).

    Speeds [m/s]; NaN / 0 / empty when not estimated.
    """

    tunnel_speed_m_s: float
    predicted_m_s: float
    low_m_s: float
    high_m_s: float
    margin: float
    speeds_identified: int
    trend_speeds_m_s: tuple[float, ...]
    trend_values: tuple[float, ...]


class LiveMargin:
    """A :class:`MarginTracker` fed live: samples, the tunnel speeds, the end of a run.

    Each sample is tagged with the speed in force at its own time (:class:`SpeedHistory`,
    from the speeds' stamps), once that is sure: the newest speed's stamp is not before
    it (a later speed cannot start before a stamp already heard), or it
    is ``hold_s`` of source time old, or the source's run ended after it. A NaN speed
    (unknown) ends the dwell and its samples are not used. So the same samples and
    speeds give the same estimates however they were interleaved on the way in.

    Parameters
    ----------
    settle_s, min_samples, channels
        As :class:`MarginTracker`'s.
    hold_s : float
        See :data:`HOLD_S` [s].
    """

    def __init__(self, settle_s: float = 2.0, min_samples: int = 200,
                 channels: Sequence[str] = (SWING, YAW), hold_s: float = HOLD_S) -> None:
        self._arguments = (settle_s, min_samples, tuple(channels))
        self.tracker = MarginTracker(settle_s, min_samples, channels)
        self.speeds = SpeedHistory()
        self.hold_s = float(hold_s)
        self.latest: StepPrediction | None = None
        #: Speeds whose stamp was before a sample already tagged (applied from there on).
        self.late_speeds = 0
        self._pending: deque[tuple[float, Mapping[str, float]]] = deque()
        self._fed_s = -math.inf
        self._newest_s = -math.inf
        self._end_s = math.inf

    @property
    def active(self) -> bool:
        """Whether any tunnel speed was heard (without one, nothing is tracked)."""
        return len(self.speeds) > 0

    def speed(self, stamp_s: float, speed_m_s: float) -> bool:
        """A tunnel speed from ``stamp_s`` [s] on; True if the estimates changed."""
        if stamp_s < self._fed_s:
            self.late_speeds += 1
        self.speeds.add(stamp_s, speed_m_s)
        return self._feed()

    def sample(self, time_s: float, angles: Mapping[str, float]) -> bool:
        """One sample (time [s], angles [rad] by channel); True if the estimates changed."""
        if not self.active:
            return False
        self._pending.append((float(time_s), angles))
        self._newest_s = max(self._newest_s, float(time_s))
        return self._feed()

    def end_at(self, time_s: float) -> bool:
        """The source's run ended at ``time_s`` [s]: its last dwell is identified once
        the samples up to it are in; True if the estimates changed."""
        if not self.active:
            return False
        self._end_s = float(time_s)
        return self._feed()

    def reset(self) -> None:
        """The source's time went back: start afresh, the tunnel speed kept."""
        settle_s, min_samples, channels = self._arguments
        self.tracker = MarginTracker(settle_s, min_samples, channels)
        self.speeds.keep_latest()
        self.latest = None
        self._pending.clear()
        self._fed_s = self._newest_s = -math.inf
        self._end_s = math.inf

    def _feed(self) -> bool:
        changed = False
        sure_s = max(self._newest_s - self.hold_s, self.speeds.latest_stamp_s,
                     self._end_s if math.isfinite(self._end_s) else -math.inf)
        tracker = self.tracker
        while self._pending and self._pending[0][0] <= sure_s:
            time_s, angles = self._pending.popleft()
            self._fed_s = time_s
            speed = self.speeds.at(time_s)
            if math.isnan(speed):
                if not math.isnan(tracker.current_speed_m_s):
                    changed |= tracker.close_dwell()
                continue
            changed |= tracker.add(time_s, speed, dict(angles))
        if self._fed_s >= self._end_s and not math.isnan(tracker.current_speed_m_s):
            changed |= tracker.close_dwell()
            self._end_s = math.inf
        if changed:
            self.latest = tracker.prediction()
        return changed

    def status(self) -> MarginStatus:
        """The trend as published, with the margin at the speed in force at the newest
        sample."""
        speed = self.speeds.at(self._newest_s) if self.active else math.nan
        latest = self.latest
        points = self.tracker.points
        predicted = latest.predicted if latest is not None else None
        if predicted is None:
            channel = YAW if points and all(YAW in p.identification.residual_rms
                                             for p in points) else SWING
            modes = [(p.speed_m_s, p.mode_of(channel)) for p in points]
            trend = tuple((u, m.natural_frequency_sq_rad2_s2) for u, m in modes
                          if m is not None)
            return MarginStatus(speed, math.nan, math.nan, math.nan, math.nan, len(points),
                                tuple(u for u, _ in trend), tuple(v for _, v in trend))
        low, high = predicted.band_m_s
        return MarginStatus(speed, predicted.zero_speed_m_s, low, high,
                            predicted.margin_at(speed) if math.isfinite(speed) else math.nan,
                            len(points), tuple(float(u) for u in predicted.speeds_m_s),
                            tuple(float(v) for v in predicted.values))
