"""The margin trend of a run whose tunnel speed is stepped: a schedule, and a tracker.

:class:`SpeedSchedule` is ``--speed-schedule A:B:N --dwell-s D``: N speeds from A to B,
D seconds each. :class:`MarginTracker` takes a stream of samples (time, the tunnel speed
then, swing and yaw), cuts it where the speed changes, identifies each finished dwell
(after ``settle_s``, the transient of the step) and keeps the per-speed estimates and the
margin trend of all of them: the predicted zero-margin speed, its band, and the margin
at the current speed. The monitor would call it; it knows nothing of ROS.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import identify_modes
from slung_sim.modal.report import StepPrediction, step_predictions
from slung_sim.modal.sweep import SWING, YAW, SpeedPoint

#: Speeds closer than this are one dwell [m/s].
SAME_SPEED_M_S: float = 1e-6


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
                                   and 0.0 < low < high and count >= 2):
            raise SlungSimError(f"--speed-schedule {text!r} needs 0 < A < B and N >= 2")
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
        values = {name: np.array(v) for name, v in self._values.items()
                  if v and np.mean(np.isfinite(v)) > 0.5}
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
