"""Subcritical speed sweeps of the model: runs from a small disturbance, their modes, the trend.

A sweep runs the roll-yaw model at each speed (the compiled batch, all speeds at once,
or one task per speed on dask), identifies each run's modes (:mod:`identify`) and,
after each speed, the margin trend of the speeds so far (:mod:`trend`). The linear
truth, where the model has one, comes from :func:`slung_sim.physics.stability.modes.linearise`.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from functools import partial
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import (
    Identification,
    ModeEstimate,
    identify_modes,
    zero_amplitude,
)
from slung_sim.modal.trend import (
    MarginKind,
    MarginTrend,
    damping_trend,
    flutter_trend,
    static_trend,
)
from slung_sim.physics.batch.yaw import simulate_yaw_batch
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.stability.modes import Linearisation, linearise
from slung_sim.physics.yaw.dynamics import YawConfig

#: The channels a model run gives.
SWING, YAW = "swing", "yaw"
#: A mode is damped, and has a damping trend, when its damping ratio at the lowest speed
#: exceeds this and three standard errors [-] (an undamped mode has no such trend).
MIN_DAMPING_RATIO: float = 1e-4


def damped(mode: ModeEstimate) -> bool:
    """The damping ratio is significantly positive."""
    return mode.damping_ratio > max(MIN_DAMPING_RATIO, 3.0 * mode.damping_ratio_stderr)


class Disturbance(NamedTuple):
    """How each run starts and how long it lasts: swing and yaw at t = 0 [rad] from the
    narrow equilibrium (theta = psi = 0), run length and step [s]; with
    ``second_amplitude`` > 0, each speed is also run from that fraction of the
    disturbance, and the modes are extrapolated to zero amplitude (the linear limit)."""

    swing_rad: float = math.radians(2.0)
    yaw_rad: float = math.radians(2.0)
    duration_s: float = 30.0
    dt_s: float = 0.002
    second_amplitude: float = 0.5

    def scaled(self, factor: float) -> Disturbance:
        """The same runs from ``factor`` times the disturbance, no second amplitude."""
        return self._replace(swing_rad=factor * self.swing_rad, yaw_rad=factor * self.yaw_rad,
                             second_amplitude=0.0)


class SpeedRun(NamedTuple):
    """One run: its speed [m/s], time [s], swing and yaw [rad], and how it ended."""

    speed_m_s: float
    time_s: np.ndarray
    swing_angle_rad: np.ndarray
    yaw_angle_rad: np.ndarray
    status: StepStatus


class SpeedPoint(NamedTuple):
    """One speed's identified modes (``smaller``: from the second, smaller disturbance)."""

    speed_m_s: float
    identification: Identification
    smaller: Identification | None = None

    def mode_of(self, channel: str) -> ModeEstimate | None:
        """The mode largest on ``channel``, at zero amplitude when there are two runs."""
        mode = self.identification.mode_of(channel)
        if mode is None or self.smaller is None:
            return mode
        small = self.smaller.mode_of(channel)
        if small is None or abs(small.frequency_rad_s - mode.frequency_rad_s) \
                > 0.1 * mode.frequency_rad_s:
            return mode
        return zero_amplitude(mode, small, channel)


class SweepTask(NamedTuple):
    """One speed of a sweep (the unit of work on dask)."""

    config: ExperimentConfig
    yaw: YawConfig
    speed_m_s: float
    disturbance: Disturbance


def _run_configs(task: SweepTask) -> tuple[ExperimentConfig, YawConfig]:
    d = task.disturbance
    config = task.config.replace(freestream_speed_m_s=float(task.speed_m_s), forcing="none",
                                 initial_angle_rad=d.swing_rad, initial_rate_rad_s=0.0,
                                 duration_s=d.duration_s, dt_s=d.dt_s)
    return config, dataclasses.replace(task.yaw, initial_yaw_rad=d.yaw_rad,
                                       initial_yaw_rate_rad_s=0.0)


def run_speeds(tasks: Sequence[SweepTask]) -> list[SpeedRun]:
    """Every task's run, in one compiled batch (the tasks share dt and duration)."""
    pairs = [_run_configs(task) for task in tasks]
    batch = simulate_yaw_batch([c for c, _ in pairs], [y for _, y in pairs], keep_steps=True)
    assert batch.time_s is not None and batch.history is not None
    runs = []
    for i, task in enumerate(tasks):
        count = int(batch.stop_step[i]) + 1
        runs.append(SpeedRun(float(task.speed_m_s), batch.time_s[:count],
                             batch.history[0, :count, i], batch.history[2, :count, i],
                             StepStatus(int(batch.status[i]))))
    return runs


def identify_run(run: SpeedRun, max_modes: int = 4) -> SpeedPoint:
    """The modes of one run; SlungSimError if it stopped (a wall, a blow-up)."""
    if run.status is not StepStatus.OK:
        raise SlungSimError(f"the run at {run.speed_m_s:.4g} m/s stopped "
                            f"({run.status.label} at t = {run.time_s[-1]:.3g} s): it is not "
                            f"subcritical, or the disturbance is too large")
    return SpeedPoint(run.speed_m_s, identify_modes(
        run.time_s, {SWING: run.swing_angle_rad, YAW: run.yaw_angle_rad},
        max_modes=max_modes))


def expand(tasks: Sequence[SweepTask]) -> list[SweepTask]:
    """The runs of the tasks: each one, and its smaller twin where asked."""
    runs = []
    for task in tasks:
        runs.append(task._replace(disturbance=task.disturbance.scaled(1.0)))
        if task.disturbance.second_amplitude > 0.0:
            runs.append(task._replace(disturbance=task.disturbance.scaled(
                task.disturbance.second_amplitude)))
    return runs


def combine(tasks: Sequence[SweepTask], runs: Sequence[SpeedRun]) -> list[SpeedPoint]:
    """The SpeedPoints of ``tasks`` from the runs of ``expand(tasks)``."""
    points, index = [], 0
    for task in tasks:
        first = identify_run(runs[index])
        index += 1
        smaller = None
        if task.disturbance.second_amplitude > 0.0:
            smaller = identify_run(runs[index]).identification
            index += 1
        points.append(first._replace(smaller=smaller))
    return points


def sweep_points(tasks: Sequence[SweepTask]) -> list[SpeedPoint]:
    """Run every speed in one compiled batch and identify each."""
    return combine(tasks, run_speeds(expand(tasks)))


def speed_point(task: SweepTask) -> SpeedPoint:
    """Run and identify one speed (a pure function: a dask task)."""
    return sweep_points([task])[0]


class TrendSet(NamedTuple):
    """The trends of the points so far (None where there are too few points or the
    channel has no mode): static from ``static_channel``'s mode, damping of each
    channel's mode, and the flutter margin of the swing and yaw modes."""

    static: MarginTrend | None
    damping: dict[str, MarginTrend]
    flutter: MarginTrend | None

    def predicted(self) -> MarginTrend | None:
        """The trend with the lowest predicted zero speed (None: no prediction)."""
        trends = [t for t in (self.static, self.flutter, *self.damping.values())
                  if t is not None and math.isfinite(t.zero_speed_m_s)]
        return min(trends, key=lambda t: t.zero_speed_m_s, default=None)


def _modes_of(points: Sequence[SpeedPoint], channel: str) -> list[ModeEstimate] | None:
    found = [p.mode_of(channel) for p in points]
    return None if any(m is None for m in found) else [m for m in found if m is not None]


def _safe(fit: Callable[[], MarginTrend]) -> MarginTrend | None:
    try:
        return fit()
    except SlungSimError:
        return None


def trends(points: Sequence[SpeedPoint], static_channel: str = YAW,
           channels: Sequence[str] = (SWING, YAW)) -> TrendSet:
    """Every margin trend the points support."""
    speeds = [p.speed_m_s for p in points]
    static_modes = _modes_of(points, static_channel)
    static = None if static_modes is None else _safe(lambda: static_trend(speeds, static_modes))
    damping: dict[str, MarginTrend] = {}
    for channel in channels:
        modes = _modes_of(points, channel)
        if modes is not None and damped(modes[0]):
            fitted = _safe(partial(damping_trend, speeds, modes))
            if fitted is not None:
                damping[channel] = fitted
    flutter = None
    swing, yaw = _modes_of(points, SWING), _modes_of(points, YAW)
    if swing is not None and yaw is not None and all(a is not b for a, b in zip(swing, yaw)) \
            and damped(swing[0]) and damped(yaw[0]):
        pairs = list(zip(swing, yaw))
        flutter = _safe(lambda: flutter_trend(speeds, pairs))
    return TrendSet(static, damping, flutter)


class LinearTruth(NamedTuple):
    """The linear model at the sweep's speeds: each speed's narrow-branch linearisation
    (None where there is none)."""

    points: tuple[Linearisation | None, ...]


def linear_truth(config: ExperimentConfig, yaw: YawConfig,
                 speeds_m_s: Sequence[float]) -> LinearTruth:
    """``linearise`` at each speed about the narrow equilibrium."""
    found = []
    for speed in speeds_m_s:
        found.append(linearise(config, yaw, float(speed), (0.0, 0.0)))
    return LinearTruth(tuple(found))


KIND_LABELS: dict[MarginKind, str] = {MarginKind.STATIC: "static divergence",
                                      MarginKind.DAMPING: "oscillatory onset (damping)",
                                      MarginKind.FLUTTER: "flutter (ZW margin)"}
