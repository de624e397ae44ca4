"""Many roll-pitch-yaw runs at once: :func:`simulate_spatial_batch`, the batch form of
:func:`~slung_sim.physics.spatial.simulate.simulate_spatial` (for sweeps).

Free pitch runs in the compiled loops of :mod:`slung_sim.physics.batch.spatial_kernel`
(the same equations, the same RK4 in either scheme, the same stops, expression for
expression: equal to simulate_spatial to rounding; ``exact=True``) or, for the strip
walls without an airload map, :mod:`slung_sim.physics.batch.spatial_vector` (SIMD, the
default: equal to rounding, which an unstable run amplifies). The walls there: the 2-D strip
(``none``, ``paper``, ``images``, ``images-N``: the yawed section's dipole and its
images in the side walls, as :class:`~slung_sim.physics.spatial.walls.StripWalls`) and
the closed section (``closed``, helper "closed"'s compiled law); ``section`` (the
section's boundary-integral table) is not compiled: run simulate_spatial. Locked pitch
is simulate_coupled's run, and runs in
:func:`~slung_sim.physics.batch.yaw.simulate_yaw_batch`.
"""
from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch.yaw import simulate_yaw_batch
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.dynamics import SpatialModel
from slung_sim.physics.spatial.parameters import PitchConfig
from slung_sim.physics.spatial.walls import StripWalls
from slung_sim.physics.yaw.dynamics import Scheme, YawConfig

#: The airload-map columns, in the kernel's table order (MAP_SIDE, MAP_MOMENT, MAP_DRAG).
_MAP_COLUMNS = ("C_Y", "C_N", "C_D")
#: Wall models of the compiled loop (``images-N`` for any N).
COMPILED_WALL_MODELS: tuple[str, ...] = ("none", "paper", "images", "images-N", "closed")


def compiled_wall_model(name: str) -> bool:
    """Whether the compiled loop runs ``wall_model: name`` with pitch free."""
    return name in COMPILED_WALL_MODELS or name.startswith("images-")


class SpatialBatchResult(NamedTuple):
    """Many roll-pitch-yaw runs.

    Attributes
    ----------
    status, stop_step : ndarray of int64, shape (n,)
        Each configuration's StepStatus, and the index of its last state reached.
    final_state : ndarray, shape (n, 6)
        The last (finite) state: phi, phi', theta, theta', psi, psi' [rad, rad/s].
    max_abs_swing_rad, max_abs_pitch_rad : ndarray, shape (n,)
        Largest |phi| and |theta| reached.
    max_yaw_change_rad : ndarray, shape (n,)
        Largest |psi - psi_0| reached (0 for locked yaw).
    max_lateral_offset_m : ndarray, shape (n,)
        Largest |c| = |l cos(theta) sin(phi)| reached.
    time_s : ndarray, shape (steps + 1,) or None
        With ``keep_steps``.
    history : ndarray, shape (6, steps + 1, n) or None
        With ``keep_steps``: every step's state (rows after a stop repeat the last one).
        Locked-pitch rows come from simulate_yaw_batch (pitch 0; a locked yaw's rates
        NaN, as there).
    messages : list of str
        Why each stopped run stopped ("" for OK), as simulate_spatial words it.
    """

    status: np.ndarray
    stop_step: np.ndarray
    final_state: np.ndarray
    max_abs_swing_rad: np.ndarray
    max_abs_pitch_rad: np.ndarray
    max_yaw_change_rad: np.ndarray
    max_lateral_offset_m: np.ndarray
    time_s: np.ndarray | None
    history: np.ndarray | None
    messages: list[str]


class SpatialKernelInputs(NamedTuple):
    """The free-pitch rows packed for the kernel (see spatial_kernel._run_chunk)."""

    parameters: FloatArray
    breaks: FloatArray
    counts: np.ndarray
    tables: FloatArray
    closed_xx: FloatArray
    closed_yy: FloatArray
    state: FloatArray


def _closed_row(row: FloatArray, walls: Any) -> tuple[FloatArray, FloatArray]:
    """The closed section's columns of ``row``, and its table's (xx, yy)."""
    from slung_sim.physics.batch import spatial_kernel as k
    try:
        table, spec, body = walls.table, walls.table.spec, walls.body
        row[k.P_WALLS] = k.WALLS_CLOSED
        row[k.P_WIDTH] = float(walls.tunnel_width_m)
        row[k.P_TUNNEL_HEIGHT] = float(walls.tunnel_height_m)
        row[k.P_REST_HEIGHT] = float(walls.rest_height_m)
        row[k.P_REACH_Y] = float(spec.lateral_reach_m)
        row[k.P_REACH_Z] = float(spec.vertical_reach_m)
        row[k.P_KERNEL_HEIGHT] = float(table.height_for_kernel)
        row[k.P_FINITE_HEIGHT] = 1.0 if table.finite_height else 0.0
        row[k.P_BODY_HEIGHT] = float(spec.height_m)
        row[k.P_ALONG] = float(body.along_m2)
        row[k.P_ACROSS] = float(body.across_m2)
        row[k.P_BOX_LENGTH], row[k.P_BOX_WIDTH], row[k.P_BOX_HEIGHT] = walls.box
        return (np.asarray(table.xx, dtype=float), np.asarray(table.yy, dtype=float))
    except AttributeError as error:
        raise SlungSimError(f"wall_model: closed is not in the compiled batch with this "
                            f"closed section ({error}); run simulate_spatial") from None


def _parameter_row(model: SpatialModel) -> tuple[FloatArray, tuple[FloatArray, FloatArray]]:
    """One configuration's P_* columns (each constant as SpatialModel computes it) and its
    closed-section table (1 x 1 zeros for the strip)."""
    from slung_sim.physics.batch import spatial_kernel as k
    config, yaw = model.config, model.yaw
    row = np.zeros(k.PARAMETER_COUNT)
    row[k.P_LENGTH] = model.length_m
    row[k.P_GRAVITY] = model.gravity_moment_n_m
    row[k.P_POINT_INERTIA] = model.point_inertia_kg_m2
    row[k.P_INERTIA_A] = model.inertia_a
    row[k.P_INERTIA_GAIN] = model.inertia_gain
    row[k.P_INERTIA_C] = model.inertia_c
    row[k.P_ROLL_DAMPING] = model.roll_damping
    row[k.P_PITCH_DAMPING] = model.pitch_damping
    row[k.P_YAW_DAMPING] = model.yaw_damping
    row[k.P_YAW_LOCKED] = 1.0 if model.yaw_locked else 0.0
    row[k.P_SLING_STIFFNESS] = yaw.sling_yaw_stiffness_n_m_per_rad
    legs = yaw.four_leg_sling
    if legs is not None:
        row[k.P_LEGS] = 1.0
        row[k.P_LEG_MOMENT] = -model.weight_n * legs.top_radius_m * legs.bottom_radius_m
        row[k.P_LEG_HEIGHT_SQ] = legs.vertical_height_m ** 2
        row[k.P_LEG_TWIST] = 2.0 * legs.top_radius_m * legs.bottom_radius_m
    row[k.P_STREAM] = model.stream_m_s
    row[k.P_RHO] = model.rho
    row[k.P_DRAG_COEFFICIENT] = model.drag_coefficient
    row[k.P_BOX_LENGTH] = config.box_length_m
    row[k.P_BOX_WIDTH] = config.box_width_m
    row[k.P_BOX_HEIGHT] = config.box_height_m
    airload = model.airload_map
    if airload is not None and model.stream_m_s != 0.0:
        row[k.P_MAP] = 1.0
        row[k.P_MAP_AREA] = airload.reference_area_m2
        row[k.P_MAP_LENGTH] = airload.reference_length_m
    walls = model.walls
    empty = (np.zeros((1, 1)), np.zeros((1, 1)))
    if not isinstance(walls, StripWalls):
        return row, _closed_row(row, walls)
    coupled = walls.coupled
    if coupled.section_table is not None:
        raise SlungSimError("wall_model: section (the section's table) is not in the compiled "
                            "batch with pitch free; run simulate_spatial")
    row[k.P_WALLS] = k.WALLS_STRIP
    width = walls.tunnel_width_m
    row[k.P_WIDTH] = width
    if not math.isinf(width):
        alpha = 0.5 * math.pi / width
        row[k.P_ALPHA_SQ] = (0.5 * math.pi / width) ** 2
        row[k.P_FORCE_CONSTANT] = 4.0 * math.pi * coupled.rho * alpha ** 3
    added = coupled.added_mass
    scale = 1.0 / (2.0 * math.pi)
    row[k.P_SCALE] = scale
    row[k.P_ALONG] = added.along_m2
    row[k.P_ACROSS] = added.across_m2
    row[k.P_AREA] = added.area_m2
    row[k.P_CROSS] = scale * (added.along_m2 - added.across_m2)
    row[k.P_MOMENT_CONSTANT] = -2.0 * math.pi * coupled.rho
    row[k.P_SPAN] = coupled.span_m
    return row, empty


def pack_spatial_inputs(configs: Sequence[ExperimentConfig], yaws: Sequence[YawConfig],
                        pitches: Sequence[PitchConfig]) -> SpatialKernelInputs:
    """The kernel's parameter table, padded airload-map splines and closed tables, and the
    initial states, for free-pitch rows."""
    models = [SpatialModel(c, y, p) for c, y, p in zip(configs, yaws, pitches, strict=True)]
    rows, closed = zip(*(_parameter_row(model) for model in models))
    n = len(models)
    from slung_sim.physics.batch import spatial_kernel as k
    parameters = np.array(rows, dtype=float).reshape(n, k.PARAMETER_COUNT)
    splines = [None if m.airload_map is None else
               [m.airload_map.spline_table(name) for name in _MAP_COLUMNS] for m in models]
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
    # Closed tables, zero-padded to one shape (zero terms add exactly nothing).
    rows_j = max(xx.shape[0] for xx, _ in closed)
    rows_k = max(xx.shape[1] for xx, _ in closed)
    closed_xx = np.zeros((n, rows_j, rows_k))
    closed_yy = np.zeros((n, rows_j, rows_k))
    for i, (xx, yy) in enumerate(closed):
        closed_xx[i, :xx.shape[0], :xx.shape[1]] = xx
        closed_yy[i, :yy.shape[0], :yy.shape[1]] = yy
    state: FloatArray = np.array([[float(np.real(v)) for v in m.initial_state()]
                                  for m in models], dtype=np.float64).reshape(n, 6)
    return SpatialKernelInputs(parameters, breaks, counts, tables, closed_xx, closed_yy, state)


def _as_list(values: Any, kind: type, count: int, name: str) -> list[Any]:
    chosen = [values] * count if isinstance(values, kind) else list(values)
    if len(chosen) != count:
        raise SlungSimError(f"{count} configurations but {len(chosen)} {name}s: give one "
                            f"{name}, or one per configuration")
    return chosen


def _run_rows(vector: bool, staged: bool, steps: int, dt: float, threads: int,
              inputs: SpatialKernelInputs, rows: np.ndarray, state: FloatArray,
              status: np.ndarray, stop_step: np.ndarray, extremes: FloatArray,
              history: FloatArray) -> None:
    """Run ``rows`` of the packed inputs in the SIMD loop (``vector``) or the exact one,
    in threads, and write their results into the full arrays."""
    from slung_sim.physics.batch import spatial_kernel, spatial_vector
    from slung_sim.physics.batch.yaw_run import run_in_chunks
    sub_state = np.ascontiguousarray(state[rows])
    sub_status = np.zeros(rows.size, dtype=np.int64)
    sub_stop = np.zeros(rows.size, dtype=np.int64)
    sub_extremes = np.zeros((rows.size, 4))
    sub_history = np.ascontiguousarray(history[:, :, rows])
    parameters = np.ascontiguousarray(inputs.parameters[rows])
    breaks = np.ascontiguousarray(inputs.breaks[rows])
    counts = np.ascontiguousarray(inputs.counts[rows])
    tables = np.ascontiguousarray(inputs.tables[rows])
    closed_xx = np.ascontiguousarray(inputs.closed_xx[rows])
    closed_yy = np.ascontiguousarray(inputs.closed_yy[rows])

    def run(part: slice) -> None:
        if vector:
            spatial_vector.compiled_chunk(
                staged, int(steps), dt, parameters[part], sub_state[part], sub_status[part],
                sub_stop[part], sub_extremes[part], sub_history[:, :, part])
        else:
            spatial_kernel.compiled_chunk(
                staged, int(steps), dt, parameters[part], breaks[part], counts[part],
                tables[part], closed_xx[part], closed_yy[part], sub_state[part],
                sub_status[part], sub_stop[part], sub_extremes[part], sub_history[:, :, part])

    run_in_chunks(run, rows.size, min(threads, rows.size),
                  spatial_vector.LANES if vector else 1)
    state[rows], status[rows], stop_step[rows] = sub_state, sub_status, sub_stop
    extremes[rows] = sub_extremes
    history[:, :, rows] = sub_history


def simulate_spatial_batch(configs: Sequence[ExperimentConfig],
                           yaws: Sequence[YawConfig] | YawConfig,
                           pitches: Sequence[PitchConfig] | PitchConfig,
                           scheme: Scheme = Scheme.STAGED, *, keep_steps: bool = False,
                           threads: int | None = None, exact: bool = False
                           ) -> SpatialBatchResult:
    """Run many roll-pitch-yaw configurations at once, each as :func:`simulate_spatial`.

    Parameters
    ----------
    configs : sequence of ExperimentConfig
        All with the same ``dt_s`` and ``step_count``; free-pitch ones need
        ``forcing: none`` and a wall model of :data:`COMPILED_WALL_MODELS`.
    yaws, pitches : one, or one per configuration
        Locked-pitch rows are simulate_coupled's run (simulate_yaw_batch).
    scheme : Scheme
        STAGED (loads at every RK4 stage, the default) or HELD (the nodes' scheme).
    keep_steps : bool
        Keep every step's state (memory 6 x steps x n).
    threads : int, optional
        Chunks run in parallel; by default the cores this process may use. The result
        does not depend on it.
    exact : bool
        True: every free-pitch row in :mod:`spatial_kernel`'s loop (libm's sin and cos:
        simulate_spatial to rounding, bit for bit where numba's libm is numpy's); False
        (the default): rows with the strip walls and no airload map in
        :mod:`spatial_vector`'s SIMD loop (several times faster, equal to rounding, which
        an unstable run amplifies), the others in the exact loop. Passed to
        simulate_yaw_batch for the locked-pitch rows.

    Raises
    ------
    SlungSimError
        Empty, mismatched lengths, dt or step counts that differ, a stand-in with free
        pitch, a wall model not compiled, or threads < 1.
    """
    configs = list(configs)
    if not configs:
        raise SlungSimError("simulate_spatial_batch needs at least one configuration")
    n = len(configs)
    yaw_list: list[YawConfig] = _as_list(yaws, YawConfig, n, "YawConfig")
    pitch_list: list[PitchConfig] = _as_list(pitches, PitchConfig, n, "PitchConfig")
    dt = float(configs[0].dt_s)
    steps = configs[0].step_count
    for index, (config, pitch) in enumerate(zip(configs, pitch_list)):
        if config.dt_s != dt or config.step_count != steps:
            raise SlungSimError(f"configuration {index} has dt_s={config.dt_s!r}, "
                                f"{config.step_count} steps; the batch needs dt_s={dt!r}, "
                                f"{steps} steps for all")
        if not pitch.locked and not compiled_wall_model(config.wall_model):
            raise SlungSimError(f"configuration {index}: wall_model: {config.wall_model} with "
                                f"pitch free is not in the compiled batch (it has "
                                f"{'|'.join(COMPILED_WALL_MODELS)}); run simulate_spatial")
    threads = len(os.sched_getaffinity(0)) if threads is None else int(threads)
    if threads < 1:
        raise SlungSimError(f"threads={threads} must be at least 1")
    status = np.zeros(n, dtype=np.int64)
    stop_step = np.full(n, steps, dtype=np.int64)
    final = np.zeros((n, 6))
    extremes = np.zeros((n, 4))
    history = np.full((6, steps + 1, n), np.nan) if keep_steps else None
    locked = np.array([p.locked for p in pitch_list])
    free_rows, locked_rows = np.flatnonzero(~locked), np.flatnonzero(locked)
    if free_rows.size:
        from slung_sim.physics.batch import spatial_kernel
        inputs = pack_spatial_inputs([configs[i] for i in free_rows],
                                     [yaw_list[i] for i in free_rows],
                                     [pitch_list[i] for i in free_rows])
        count = free_rows.size
        state = inputs.state
        part_status = np.zeros(count, dtype=np.int64)
        part_stop = np.zeros(count, dtype=np.int64)
        part_extremes = np.zeros((count, 4))
        part_history = np.empty((6, steps + 1 if keep_steps else 0, count))
        if keep_steps:
            part_history[:, 0, :] = state.T

        if exact:
            simd = np.zeros(count, dtype=bool)
        else:
            simd = (inputs.parameters[:, spatial_kernel.P_MAP] == 0.0) \
                & (inputs.parameters[:, spatial_kernel.P_WALLS] == spatial_kernel.WALLS_STRIP)
        for vector, rows in ((True, np.flatnonzero(simd)), (False, np.flatnonzero(~simd))):
            if rows.size:
                _run_rows(vector, scheme is Scheme.STAGED, steps, dt, threads, inputs, rows,
                          state, part_status, part_stop, part_extremes, part_history)
        status[free_rows], stop_step[free_rows] = part_status, part_stop
        final[free_rows], extremes[free_rows] = state, part_extremes
        if history is not None:
            history[:, :, free_rows] = part_history
    if locked_rows.size:
        chosen = [configs[i] for i in locked_rows]
        batch = simulate_yaw_batch(chosen, [yaw_list[i] for i in locked_rows], scheme,
                                   keep_steps=keep_steps, threads=threads, exact=exact)
        status[locked_rows], stop_step[locked_rows] = batch.status, batch.stop_step
        final[np.ix_(locked_rows, np.array([0, 1, 4, 5]))] = batch.final_state
        extremes[locked_rows, 0] = batch.max_abs_swing_rad
        extremes[locked_rows, 2] = batch.max_yaw_change_rad
        lengths = np.array([float(c.pendulum.centre_distance_m) for c in chosen])
        extremes[locked_rows, 3] = lengths * np.sin(np.minimum(batch.max_abs_swing_rad,
                                                               0.5 * math.pi))
        if history is not None and batch.history is not None:
            for column, source in zip((0, 1, 4, 5), range(4)):
                history[column][:, locked_rows] = batch.history[source]
            history[2][:, locked_rows] = 0.0
            history[3][:, locked_rows] = 0.0
    messages = [""] * n
    for i in np.flatnonzero(status == StepStatus.BLEW_UP):
        messages[i] = f"the state became non-finite at step {stop_step[i] + 1}: the run blew up"
    for i in np.flatnonzero(status == StepStatus.WALL_CONTACT):
        messages[i] = f"wall contact at t = {stop_step[i] * dt:.6g} s"
    return SpatialBatchResult(status, stop_step, final, extremes[:, 0].copy(),
                              extremes[:, 1].copy(), extremes[:, 2].copy(),
                              extremes[:, 3].copy(),
                              np.arange(steps + 1) * dt if keep_steps else None, history,
                              messages)
