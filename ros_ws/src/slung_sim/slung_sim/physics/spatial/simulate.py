"""Runs of roll, pitch and yaw: every step, its loads, and how the run ended.

``pitch_mode: locked`` is :func:`~slung_sim.physics.yaw.dynamics.simulate_coupled`'s run
exactly (pitch columns 0, vertical and drag forces NaN: not modelled). Pitch free
integrates :class:`~slung_sim.physics.spatial.dynamics.SpatialModel` with RK4, the loads
at every stage (``Scheme.STAGED``) or held from the step's start (``Scheme.HELD``, the
nodes' scheme: the lockstep graph equals it bit for bit).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.dynamics import (
    SpatialLoads,
    SpatialModel,
    SpatialState,
    held_spatial_step,
    held_values,
    rk4,
)
from slung_sim.physics.spatial.parameters import PitchConfig
from slung_sim.physics.walls.spatial import SpatialWallModel
from slung_sim.physics.yaw.dynamics import Scheme, YawConfig, simulate_coupled


class SpatialTrajectory(NamedTuple):
    """One run, every step; loads are NaN at a stopped run's last state."""

    time_s: np.ndarray
    swing_angle_rad: np.ndarray
    swing_rate_rad_s: np.ndarray
    pitch_angle_rad: np.ndarray
    pitch_rate_rad_s: np.ndarray
    yaw_angle_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray
    lateral_force_n: np.ndarray
    vertical_force_n: np.ndarray
    drag_force_n: np.ndarray
    yaw_moment_n_m: np.ndarray
    status: StepStatus
    message: str


def spatial_step_end(new: SpatialState, steps_taken: int, dt: float,
                     model: SpatialModel) -> tuple[StepStatus, str]:
    """How a step that reached ``new`` ends: OK, BLEW_UP (not finite) or WALL_CONTACT (the
    wall model's contact margin <= 0)."""
    if not all(math.isfinite(value.real) and value.imag == 0.0 for value in new):
        return (StepStatus.BLEW_UP,
                f"the state became non-finite at step {steps_taken}: the run blew up")
    if model.contact_margin_m(new) <= 0.0:
        return StepStatus.WALL_CONTACT, f"wall contact at t = {steps_taken * dt:.6g} s"
    return StepStatus.OK, ""


def _locked(config: ExperimentConfig, yaw: YawConfig, scheme: Scheme) -> SpatialTrajectory:
    run = simulate_coupled(config, yaw, scheme)
    zeros, nans = np.zeros_like(run.time_s), np.full_like(run.time_s, np.nan)
    return SpatialTrajectory(run.time_s, run.swing_angle_rad, run.swing_rate_rad_s, zeros,
                             zeros.copy(), run.yaw_angle_rad, run.yaw_rate_rad_s,
                             run.lateral_force_n, nans, nans.copy(), run.yaw_moment_n_m,
                             run.status, run.message)


def simulate_spatial(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                     scheme: Scheme = Scheme.STAGED,
                     walls: SpatialWallModel | None = None) -> SpatialTrajectory:
    """Run roll, pitch and yaw for ``config.step_count`` steps of ``dt_s``.

    ``walls`` (pitch free only) replaces the config's wall model, e.g. the closed
    section's 3-D box with its side walls alone (``make_closed_section(...,
    floor_and_ceiling=False)``).

    Returns
    -------
    SpatialTrajectory
        A wall contact or a non-finite state ends it early.
    """
    if pitch.locked:
        if walls is not None:
            raise SlungSimError("simulate_spatial: walls= is for a free pitch; with pitch "
                                "locked the config's wall model runs (simulate_coupled)")
        return _locked(config, yaw, scheme)
    model = SpatialModel(config, yaw, pitch, walls)
    dt = float(config.dt_s)
    count = config.step_count + 1
    columns = np.full((10, count), np.nan)
    state = model.initial_state()

    def staged(s: SpatialState) -> SpatialState:
        return SpatialState(*(float(value.real) for value in model.derivative(s)))

    def record(index: int, loads: SpatialLoads) -> None:
        columns[6:, index] = (loads.lateral_force_n, loads.vertical_force_n,
                              loads.drag_force_n, loads.yaw_moment_n_m)

    status, message, last = StepStatus.OK, "", 0
    columns[:6, 0] = state
    for index in range(config.step_count):
        loads = held_values(model.loads(state))
        record(index, loads)
        if scheme is Scheme.HELD:
            new = held_spatial_step(model, state, dt, loads)
        else:
            new = rk4(state, dt, staged)
        status, message = spatial_step_end(new, index + 1, dt, model)
        if status is StepStatus.BLEW_UP:
            break
        state = new
        last = index + 1
        columns[:6, last] = state
        if status is StepStatus.WALL_CONTACT:
            break
    if status is StepStatus.OK:
        record(last, held_values(model.loads(state)))
    n = last + 1
    c = [columns[i, :n].copy() for i in range(10)]
    return SpatialTrajectory(np.arange(n) * dt, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7],
                             c[8], c[9], status, message)
