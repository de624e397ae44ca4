"""Many roll-yaw runs at once: :func:`simulate_yaw_batch`, the batch form of
:func:`~slung_sim.physics.yaw.dynamics.simulate_coupled` (for sweeps).

Free yaw runs in the compiled loops of :mod:`slung_sim.physics.batch.yaw_kernel` (the
same equations and RK4 scheme, expression for expression; bit for bit with ``exact``)
or :mod:`slung_sim.physics.batch.yaw_vector` (SIMD, equal to rounding); locked yaw is today's
pendulum, and runs in :func:`~slung_sim.physics.batch.pendulum.simulate_batch` with forces
held over the step, as ``simulate_coupled`` holds them. Agreement with the scalar run
and the benchmark: docs/benchmarks.md, "Yaw batch".
"""
from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.batch.pendulum import simulate_batch
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.yaw.dynamics import CoupledModel, Scheme, YawConfig

#: The airload-map columns, in the kernel's table order (MAP_SIDE, MAP_MOMENT, MAP_DRAG).
_MAP_COLUMNS = ("C_Y", "C_N", "C_D")


class YawBatchResult(NamedTuple):
    """Many coupled runs.

    Attributes
    ----------
    status, stop_step : ndarray of int64, shape (n,)
        Each configuration's StepStatus, and the index of its last state reached.
    final_state : ndarray, shape (n, 4)
        The last (finite) state: theta [rad], theta' [rad/s], psi [rad], psi' [rad/s].
    max_abs_swing_rad : ndarray, shape (n,)
        Largest |theta| reached.
    max_yaw_change_rad : ndarray, shape (n,)
        Largest |psi - psi_0| reached (0 for locked yaw).
    time_s : ndarray, shape (steps + 1,) or None
        With ``keep_steps``.
    history : ndarray, shape (4, steps + 1, n) or None
        With ``keep_steps``: every step's state (rows after a stop repeat the last
        state). Locked rows come from simulate_batch, which keeps the angle only: their
        rates are NaN there (psi and psi' are 0).
    messages : list of str
        Why each stopped run stopped ("" for OK), as simulate_coupled words it.
    """

    status: np.ndarray
    stop_step: np.ndarray
    final_state: np.ndarray
    max_abs_swing_rad: np.ndarray
    max_yaw_change_rad: np.ndarray
    time_s: np.ndarray | None
    history: np.ndarray | None
    messages: list[str]


class KernelInputs(NamedTuple):
    """The free-yaw rows packed for :func:`yaw_batch_run.run_yaw_batch`."""

    parameters: np.ndarray
    breaks: np.ndarray
    counts: np.ndarray
    tables: np.ndarray


def _parameter_row(config: ExperimentConfig, yaw: YawConfig) -> np.ndarray:
    """One configuration's P_* columns, each constant computed as CoupledModel computes it."""
    from slung_sim.physics.batch import yaw_kernel as k
    model = CoupledModel(config, yaw)
    row = np.zeros(k.PARAMETER_COUNT)
    row[k.P_LENGTH] = model.length_m
    row[k.P_GRAVITY] = model.gravity_moment_n_m
    row[k.P_ROLL_DAMPING] = model.roll_damping
    row[k.P_ROLL_INERTIA] = model.roll_inertia_kg_m2
    row[k.P_INERTIA_GAIN] = model.roll_inertia_yaw_gain_kg_m2
    row[k.P_YAW_INERTIA] = model.yaw_inertia_kg_m2
    row[k.P_YAW_DAMPING] = yaw.yaw_damping_n_m_s_per_rad
    row[k.P_SLING_STIFFNESS] = yaw.sling_yaw_stiffness_n_m_per_rad
    legs = yaw.four_leg_sling
    if legs is not None:
        row[k.P_LEGS] = 1.0
        row[k.P_LEG_MOMENT] = -model.weight_n * legs.top_radius_m * legs.bottom_radius_m
        row[k.P_LEG_HEIGHT_SQ] = legs.vertical_height_m ** 2
        row[k.P_LEG_TWIST] = 2.0 * legs.top_radius_m * legs.bottom_radius_m
    width = model.tunnel_width_m
    row[k.P_WIDTH] = width
    if not math.isinf(width):
        alpha = 0.5 * math.pi / width
        row[k.P_ALPHA_SQ] = (0.5 * math.pi / width) ** 2
        row[k.P_FORCE_CONSTANT] = 4.0 * math.pi * model.rho * alpha ** 3
    added = model.added_mass
    scale = 1.0 / (2.0 * math.pi)
    row[k.P_SCALE] = scale
    row[k.P_ALONG] = added.along_m2
    row[k.P_ACROSS] = added.across_m2
    row[k.P_AREA] = added.area_m2
    row[k.P_CROSS] = scale * (added.along_m2 - added.across_m2)
    row[k.P_STREAM] = model.stream_m_s
    row[k.P_MOMENT_CONSTANT] = -2.0 * math.pi * model.rho
    row[k.P_SPAN] = model.span_m
    row[k.P_RHO] = model.rho
    airload = yaw.airload_map
    if airload is not None and model.stream_m_s != 0.0:
        row[k.P_MAP] = 1.0
        row[k.P_MAP_AREA] = airload.reference_area_m2
        row[k.P_MAP_LENGTH] = airload.reference_length_m
    row[k.P_CONTACT_HALF_WIDTH] = 0.5 * config.tunnel_width_m
    row[k.P_BOX_LENGTH] = config.box_length_m
    row[k.P_BOX_WIDTH] = config.box_width_m
    return row


def pack_kernel_inputs(configs: Sequence[ExperimentConfig],
                       yaws: Sequence[YawConfig]) -> KernelInputs:
    """The kernel's parameter table and (padded) airload-map splines for free-yaw rows."""
    n = len(configs)
    from slung_sim.physics.batch import yaw_kernel as k
    parameters = np.array([_parameter_row(c, y) for c, y in zip(configs, yaws)]).reshape(
        n, k.PARAMETER_COUNT)
    splines = []
    for yaw in yaws:
        airload = yaw.airload_map
        splines.append(None if airload is None else
                       [airload.spline_table(name) for name in _MAP_COLUMNS])
    # Every column of one map shares its breaks (the table's angles).
    size = max([2] + [s[0][0].size for s in splines if s is not None])
    breaks = np.zeros((n, size))
    breaks[:, 1] = 1.0
    counts = np.full(n, 2, dtype=np.int64)
    tables = np.zeros((n, 3, 4, size - 1))
    for i, spline in enumerate(splines):
        if spline is None:
            continue
        count = spline[0][0].size
        breaks[i, :count] = spline[0][0]
        counts[i] = count
        for column, (_, coefficients) in enumerate(spline):
            tables[i, column, :, :count - 1] = coefficients
    return KernelInputs(parameters, breaks, counts, tables)


def simulate_yaw_batch(configs: Sequence[ExperimentConfig], yaws: Sequence[YawConfig] | YawConfig,
                       scheme: Scheme = Scheme.STAGED, *, keep_steps: bool = False,
                       threads: int | None = None, exact: bool = False) -> YawBatchResult:
    """Run many roll-yaw configurations at once, each as :func:`simulate_coupled` would.

    Parameters
    ----------
    configs : sequence of ExperimentConfig
        All with the same ``dt_s`` and ``step_count``; free-yaw ones need ``forcing: none``.
    yaws : YawConfig or a sequence of them (one per configuration)
        Locked rows are today's pendulum (simulate_batch, forces held over the step).
    scheme : Scheme
        For free yaw: STAGED (loads at every RK4 stage, the default) or HELD.
    keep_steps : bool
        Keep every step's state (memory 4 x steps x n).
    threads : int, optional
        Chunks run in parallel; by default the cores this process may use. The result
        does not depend on it.
    exact : bool
        Free yaw: True runs the scalar loop with libm's sin, cos and tan, equal to
        simulate_coupled bit for bit (where numba's libm is numpy's); False (the
        default) the SIMD loop of :mod:`yaw_batch_vector`, several times faster, equal
        to simulate_coupled to rounding (docs/benchmarks.md, "Yaw batch"). Either way the
        result does not depend on ``threads`` or on the other configurations.

    Raises
    ------
    SlungSimError
        Empty, mismatched lengths, dt or step counts that differ, a stand-in with free
        yaw, or threads < 1.
    """
    configs = list(configs)
    if not configs:
        raise SlungSimError("simulate_yaw_batch needs at least one configuration")
    yaws = [yaws] * len(configs) if isinstance(yaws, YawConfig) else list(yaws)
    if len(yaws) != len(configs):
        raise SlungSimError(f"{len(configs)} configurations but {len(yaws)} YawConfigs: give "
                            f"one YawConfig, or one per configuration")
    dt = float(configs[0].dt_s)
    steps = configs[0].step_count
    for index, (config, yaw) in enumerate(zip(configs, yaws)):
        if config.dt_s != dt or config.step_count != steps:
            raise SlungSimError(f"configuration {index} has dt_s={config.dt_s!r}, "
                                f"{config.step_count} steps; the batch needs dt_s={dt!r}, "
                                f"{steps} steps for all")
        if not yaw.locked and config.forcing != "none":
            raise SlungSimError(f"configuration {index}: forcing={config.forcing!r} with free "
                                f"yaw: the yaw stand-ins are for a locked yaw; use forcing: none")
        if not yaw.locked and config.wall_model == "section":
            raise SlungSimError(f"configuration {index}: wall_model: section with free yaw is "
                                f"not in the compiled yaw batch; run simulate_coupled (locked "
                                f"yaw with section runs here)")
    threads = len(os.sched_getaffinity(0)) if threads is None else int(threads)
    if threads < 1:
        raise SlungSimError(f"threads={threads} must be at least 1")
    n = len(configs)
    status = np.zeros(n, dtype=np.int64)
    stop_step = np.full(n, steps, dtype=np.int64)
    final = np.zeros((n, 4))
    max_swing = np.zeros(n)
    max_turn = np.zeros(n)
    history = np.full((4, steps + 1, n), np.nan) if keep_steps else None
    locked = np.array([y.locked for y in yaws])
    free_rows = np.flatnonzero(~locked)
    locked_rows = np.flatnonzero(locked)
    if free_rows.size:
        from slung_sim.physics.batch import yaw_run as yaw_batch_run
        chosen_configs = [configs[i] for i in free_rows]
        chosen_yaws = [yaws[i] for i in free_rows]
        inputs = pack_kernel_inputs(chosen_configs, chosen_yaws)
        state = np.array([[c.initial_angle_rad, c.initial_rate_rad_s, y.initial_yaw_rad,
                           y.initial_yaw_rate_rad_s] for c, y in zip(chosen_configs, chosen_yaws)],
                         dtype=float)
        part_status = np.zeros(free_rows.size, dtype=np.int64)
        part_stop = np.zeros(free_rows.size, dtype=np.int64)
        part_swing = np.zeros(free_rows.size)
        part_turn = np.zeros(free_rows.size)
        part_history = np.empty((4, steps + 1 if keep_steps else 0, free_rows.size))
        if keep_steps:
            part_history[:, 0, :] = state.T
        yaw_batch_run.run_yaw_batch(
            scheme is Scheme.STAGED, steps, dt, min(threads, free_rows.size), inputs.parameters,
            inputs.breaks, inputs.counts, inputs.tables, state, part_status, part_stop,
            part_swing, part_turn, part_history, exact=exact)
        status[free_rows], stop_step[free_rows] = part_status, part_stop
        final[free_rows], max_swing[free_rows], max_turn[free_rows] = state, part_swing, part_turn
        if history is not None:
            history[:, :, free_rows] = part_history
    if locked_rows.size:
        batch = simulate_batch([configs[i] for i in locked_rows], keep_steps=keep_steps,
                               threads=threads)
        status[locked_rows], stop_step[locked_rows] = batch.status, batch.stop_step
        final[locked_rows, 0] = batch.final_angle_rad
        final[locked_rows, 1] = batch.final_rate_rad_s
        max_swing[locked_rows] = batch.max_abs_angle_rad
        if history is not None and batch.swing_angle_rad is not None:
            history[0][:, locked_rows] = batch.swing_angle_rad
            history[2][:, locked_rows] = 0.0
            history[3][:, locked_rows] = 0.0
    messages = [""] * n
    for i in np.flatnonzero(status == StepStatus.BLEW_UP):
        messages[i] = f"the state became non-finite at step {stop_step[i] + 1}: the run blew up"
    for i in np.flatnonzero(status == StepStatus.WALL_CONTACT):
        messages[i] = f"wall contact at t = {stop_step[i] * dt:.6g} s"
    return YawBatchResult(status, stop_step, final, max_swing, max_turn,
                          np.arange(steps + 1) * dt if keep_steps else None, history, messages)
