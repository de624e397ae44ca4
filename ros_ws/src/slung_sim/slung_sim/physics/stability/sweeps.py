"""Stability and time-domain sweeps of the roll-yaw model, serial or on dask.distributed.

One task is one variant of the base configuration (speed, tunnel width, box width, sling
stiffness or airload map changed); tasks are pure functions of their inputs, so a dask
run (an embedded LocalCluster by default, or an existing scheduler by address) returns
exactly what a serial run does, in the order given.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple, TypeVar

import numpy as np
from scipy.signal import find_peaks

from slung_sim.errors import SlungSimError
from slung_sim.physics import analysis
from slung_sim.physics.batch.yaw import simulate_yaw_batch
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.stability.modes import analyse, linearise
from slung_sim.physics.yaw.airload_map import AirloadMap, load_airload_map
from slung_sim.physics.yaw.dynamics import YawConfig, simulate_coupled

#: What a sweep may change.
SWEEP_PARAMETERS: tuple[str, ...] = ("freestream_speed_m_s", "tunnel_width_m", "box_width_m",
                                     "sling_yaw_stiffness_n_m_per_rad", "airload_map")
#: A run whose yaw moved farther than this from its start has turned [rad].
TURNED_YAW_RAD: float = math.radians(45.0)

Task = TypeVar("Task")
Result = TypeVar("Result")


class SweepTask(NamedTuple):
    """One variant: the swept value's label, the model, and the stability speed grid."""

    parameter: str
    value_label: str
    config: ExperimentConfig
    yaw: YawConfig
    speeds_m_s: tuple[float, ...]


class StabilityPoint(NamedTuple):
    """A variant's stability: onsets [m/s] (NaN: none in the grid), the first oscillatory
    mode, and the largest growth rates at the variant's own speed [1/s]."""

    parameter: str
    value_label: str
    divergence_speed_m_s: float
    oscillatory_speed_m_s: float
    oscillatory_frequency_rad_s: float
    yaw_per_roll: float
    phase_deg: float
    narrow_growth_rate_per_s: float
    broadside_growth_rate_per_s: float


class TimeDomainPoint(NamedTuple):
    """A variant's nonlinear run from its initial state: how it ended, the largest swing
    [rad], the largest yaw change from the start [rad], whether that passed 45 deg (the
    box turned); over the last 80% of the run, the dominant roll and yaw frequencies
    [rad/s] (NaN: none, e.g. a spinning box) and the mean |theta| at the yaw extremes as
    a fraction of the largest |theta| [-] (near 1: yaw extremes at the swing extremes)."""

    parameter: str
    value_label: str
    status: str
    end_time_s: float
    max_abs_swing_rad: float
    max_yaw_change_rad: float
    turned: bool
    roll_frequency_rad_s: float
    yaw_frequency_rad_s: float
    swing_at_yaw_extremes: float


def sweep_tasks(config: ExperimentConfig, yaw: YawConfig, parameter: str,
                values: Sequence[float | str | Path],
                speeds_m_s: Sequence[float] | np.ndarray) -> list[SweepTask]:
    """The variants of ``config``/``yaw`` with ``parameter`` set to each value.

    ``airload_map`` values are CSV paths, or ``none`` for potential flow alone.

    Raises
    ------
    SlungSimError
        An unknown parameter, or a value the configuration refuses.
    """
    if parameter not in SWEEP_PARAMETERS:
        raise SlungSimError(f"sweep parameter {parameter!r} is not one of "
                            f"{'|'.join(SWEEP_PARAMETERS)}")
    speeds = tuple(float(s) for s in speeds_m_s)
    tasks = []
    for value in values:
        variant_config, variant_yaw = config, yaw
        if parameter == "airload_map":
            label = str(value)
            airload: AirloadMap | None = None if label == "none" else load_airload_map(label)
            variant_yaw = dataclasses.replace(yaw, airload_map=airload)
        else:
            number = float(value)  # type: ignore[arg-type]
            label = f"{number:g}"
            if parameter == "sling_yaw_stiffness_n_m_per_rad":
                variant_yaw = dataclasses.replace(yaw, sling_yaw_stiffness_n_m_per_rad=number)
            else:
                variant_config = config.replace(**{parameter: number})
        tasks.append(SweepTask(parameter, label, variant_config, variant_yaw, speeds))
    return tasks


def _largest_growth(task: SweepTask, yaw_guess: float) -> float:
    point = linearise(task.config, task.yaw, task.config.freestream_speed_m_s, (0.0, yaw_guess))
    if point is None:
        return math.nan
    return max(m.growth_rate_per_s for m in point.modes)


def stability_point(task: SweepTask) -> StabilityPoint:
    """Analyse one variant (a pure function: the unit of work of a sweep)."""
    report = analyse(task.config, task.yaw, np.array(task.speeds_m_s), task.value_label)
    divergence = report.branch("narrow").static_divergence
    onsets = [b.oscillatory_instability for b in report.branches
              if b.oscillatory_instability is not None]
    first = min(onsets, key=lambda onset: onset.speed_m_s) if onsets else None
    mode = first.mode if first is not None else None
    return StabilityPoint(
        task.parameter, task.value_label,
        divergence.speed_m_s if divergence is not None else math.nan,
        first.speed_m_s if first is not None else math.nan,
        mode.frequency_rad_s if mode is not None else math.nan,
        mode.yaw_per_roll if mode is not None else math.nan,
        mode.phase_deg if mode is not None else math.nan,
        _largest_growth(task, 0.0), _largest_growth(task, 0.5 * math.pi))


def time_domain_point(task: SweepTask) -> TimeDomainPoint:
    """Run one variant from its initial state (the config's and the YawConfig's)."""
    if task.yaw.locked:
        run = simulate_coupled(task.config, task.yaw)
        status, all_time = run.status.label, run.time_s
        all_swing, all_yaw = run.swing_angle_rad, run.yaw_angle_rad
    else:
        # The compiled batch of one, exact: simulate_coupled's trajectory step for step
        # (tests/physics/test_yaw_batch.py), tens of times faster.
        batch = simulate_yaw_batch([task.config], task.yaw, keep_steps=True, exact=True)
        count = int(batch.stop_step[0]) + 1
        status = StepStatus(int(batch.status[0])).label
        assert batch.time_s is not None and batch.history is not None
        all_time = batch.time_s[:count]
        all_swing, all_yaw = batch.history[0, :count, 0], batch.history[2, :count, 0]
    return trajectory_point(task, status, all_time, all_swing, all_yaw)


def trajectory_point(task: SweepTask, status: str, all_time: np.ndarray,
                     all_swing: np.ndarray, all_yaw: np.ndarray) -> TimeDomainPoint:
    """The TimeDomainPoint of one run: its end status label, time [s], theta and psi [rad]."""
    change = float(np.max(np.abs(all_yaw - all_yaw[0])))
    late = all_time >= 0.2 * all_time[-1]
    time, swing, yaw = all_time[late], all_swing[late], all_yaw[late]
    yaw_span = float(np.ptp(yaw)) if yaw.size else 0.0
    oscillating = 0.0 < yaw_span < math.pi  # a spinning box has no yaw frequency
    yaw_frequency = analysis.dominant_frequency_rad_s(time, yaw - np.mean(yaw)) \
        if oscillating and yaw.size > 16 else math.nan
    extremes = np.concatenate([find_peaks(yaw)[0], find_peaks(-yaw)[0]]) if oscillating \
        else np.empty(0, dtype=int)
    largest_swing = float(np.max(np.abs(swing))) if swing.size else 0.0
    at_extremes = float(np.mean(np.abs(swing[extremes])) / largest_swing) \
        if extremes.size and largest_swing > 0.0 else math.nan
    roll_frequency = analysis.dominant_frequency_rad_s(time, swing) if swing.size > 16 \
        else math.nan
    return TimeDomainPoint(task.parameter, task.value_label, status,
                           float(all_time[-1]), float(np.max(np.abs(all_swing))),
                           change, change > TURNED_YAW_RAD, float(roll_frequency),
                           float(yaw_frequency), at_extremes)


def run_tasks(function: Callable[[Task], Result], tasks: Sequence[Task], *,
              scheduler: str | None = None, serial: bool = False,
              progress: bool = True) -> list[Result]:
    """``[function(task) for task in tasks]``, serially or on dask.distributed.

    Parameters
    ----------
    scheduler : str, optional
        Address of an existing dask scheduler (``tcp://host:8786``); by default an
        embedded LocalCluster of one in-process worker with two threads (this machine
        has two cores).
    serial : bool
        Run in this thread, no dask.
    progress : bool
        A tqdm bar on stderr as tasks finish.
    """
    from tqdm import tqdm

    tasks = list(tasks)
    if serial:
        return [function(task) for task in tqdm(tasks, disable=not progress, unit="task")]
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                   dashboard_address=":0")
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError, ValueError) as error:
                raise SlungSimError(f"--scheduler {scheduler!r}: cannot connect ({error})") \
                    from None
        try:
            futures = client.map(function, tasks, pure=False)
            for _ in tqdm(as_completed(futures), total=len(futures), disable=not progress,
                          unit="task"):
                pass
            return list(client.gather(futures))
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
