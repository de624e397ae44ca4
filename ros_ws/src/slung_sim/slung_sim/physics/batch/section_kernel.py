"""The section walls' compiled batch loop: the locked law's Chebyshev series across a chunk.

``section`` (and ``closed``, whose locked force is held in the same series) cannot use
the pendulum loop's one-law-per-configuration inlining at speed: see the comment below.
:func:`run_section_batch` is what :func:`~slung_sim.physics.batch.pendulum_kernel.run_batch`
calls for them. Nothing here imports rclpy.
"""
from __future__ import annotations

import concurrent.futures
import math
from collections.abc import Callable
from typing import cast

import numba
import numpy as np
import numpy.typing as npt

from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch.kernel_common import (
    REFRESH_STEPS,
    SMALL_ANGLE_LIMIT_RAD,
    STATUS_OK,
    ChunkRunner,
    IntArray,
    end_step,
    inline,
    lateral_force,
    rk4,
    rotate,
    turn,
)
from slung_sim.physics.walls.section.table import (
    locked_clenshaw_end,
    locked_clenshaw_step,
    locked_finish,
    locked_map,
)


# -- section: the locked law's series across the chunk --------------------------------
# The section law's cost is its Chebyshev series (48 terms), a chain of dependent
# operations per configuration that no single evaluation can hide. The section loop
# therefore runs each RK4 stage over the whole chunk in passes: the map c -> u
# (branch-free, table.locked_map), Clenshaw's recurrence with the configurations
# innermost (one term across every configuration at once), then the stage's
# arithmetic; the first two vectorize. The tables come in as an argument (no
# compilation per set of tables) and the operations per configuration are
# table.locked_force_and_stiffness's, so the batch equals the scalar law, and so the
# stepper, bit for bit.
@inline
def _given_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
               image_count: int) -> tuple[float, float]:
    """The law already evaluated: (c0, c1) are its (F, dF/dy) at this offset."""
    return c0, c1


@inline
def _section_series(row: FloatArray, two_u: FloatArray, b1: FloatArray, b2: FloatArray,
                    d1: FloatArray, d2: FloatArray, e1: FloatArray, e2: FloatArray) -> None:
    """Clenshaw's recurrence (table.locked_clenshaw_step) down to k = 1 for every
    configuration of the chunk (all on one table's yaw-0 series ``row``), in place; the
    terms of index 1 end in (b1, d1, e1), of index 2 in (b2, d2, e2).

    Two terms a pass, the arrays trading roles, so that each term stores three arrays
    and moves none.
    """
    m = two_u.shape[0]
    for i in range(m):
        b1[i] = b2[i] = d1[i] = d2[i] = e1[i] = e2[i] = 0.0
    k = row.shape[0] - 1
    while k >= 2:
        a, a_next = row[k], row[k - 1]
        for i in range(m):
            b2[i], d2[i], e2[i] = locked_clenshaw_step(a, two_u[i], b1[i], b2[i], d1[i], d2[i],
                                                       e1[i], e2[i])
            b1[i], d1[i], e1[i] = locked_clenshaw_step(a_next, two_u[i], b2[i], b1[i], d2[i],
                                                       d1[i], e2[i], e1[i])
        k -= 2
    if k == 1:  # one term left: it becomes b_1, the former b_1 becomes b_2
        a = row[1]
        for i in range(m):
            b0, d0, e0 = locked_clenshaw_step(a, two_u[i], b1[i], b2[i], d1[i], d2[i], e1[i],
                                              e2[i])
            b2[i], d2[i], e2[i] = b1[i], d1[i], e1[i]
            b1[i], d1[i], e1[i] = b0, d0, e0


# Called, not inlined (as _section_step): one compiled copy, not one per stage; the call
# costs nothing next to a pass over the chunk.
@numba.njit(nogil=True, error_model="numpy")
def _section_law_pass(row: FloatArray, pressure: FloatArray,
                      contact: FloatArray, x_max: FloatArray, offset: FloatArray,
                      work: FloatArray, force: FloatArray, stiffness: FloatArray) -> None:
    """table.locked_force_and_stiffness at every configuration's ``offset`` into
    ``force`` and ``stiffness``; ``work`` is scratch, shape (14, m)."""
    m = offset.shape[0]
    u, two_u, xi, past_x, x_c, x_cc, beyond, valid = (
        work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7])
    b1, b2, d1, d2, e1, e2 = work[8], work[9], work[10], work[11], work[12], work[13]
    for i in range(m):
        u[i], xi[i], past_x[i], x_c[i], x_cc[i], beyond[i], ok = locked_map(
            offset[i], contact[i], x_max[i])
        two_u[i] = 2.0 * u[i]
        valid[i] = 1.0 if ok else 0.0
    _section_series(row, two_u, b1, b2, d1, d2, e1, e2)
    for i in range(m):
        g_u, g_uu = locked_clenshaw_end(u[i], b1[i], d1[i], d2[i], e1[i], e2[i])
        force[i], stiffness[i] = locked_finish(pressure[i], x_max[i], xi[i], past_x[i],
                                               x_c[i], x_cc[i], beyond[i], valid[i] > 0.5,
                                               g_u, g_uu)


@numba.njit(nogil=True, error_model="numpy")
def _section_step(exact: bool, staged: bool, row: FloatArray,
                  c0: FloatArray, c1: FloatArray, c2: FloatArray, length: FloatArray,
                  lever: FloatArray, gravity: FloatArray, damping: FloatArray,
                  amplitude: FloatArray, gain: FloatArray, phase_step_sine: FloatArray,
                  phase_step_cosine: FloatArray, half: float, dt: float, angle: FloatArray,
                  rate: FloatArray, sine: FloatArray, cosine: FloatArray,
                  phase_sine: FloatArray, phase_cosine: FloatArray, status: IntArray,
                  new_angle: FloatArray, new_rate: FloatArray, new_sine: FloatArray,
                  new_cosine: FloatArray, work: FloatArray, stage: FloatArray) -> int:
    """One RK4 step of every configuration, as :func:`rk4` takes it with the section
    law; with ``exact``, only the running configurations are written. Returns how
    many need the step redone with exact trigonometry (not ``exact`` only)."""
    m = angle.shape[0]
    offset, force, stiffness = stage[0], stage[1], stage[2]
    for i in range(m):
        offset[i] = length[i] * sine[i]
    _section_law_pass(row, c0, c1, c2, offset, work, force, stiffness)
    redo = 0
    if not staged:  # the law once a step: rk4 itself, given the law's answer
        for i in range(m):
            if exact and status[i] != STATUS_OK:
                continue
            a, r, s, c, largest = rk4(
                _given_law, 0, False, exact, force[i], stiffness[i], 0.0, 0.0, 0.0,
                length[i], lever[i], gravity[i], damping[i], amplitude[i], gain[i],
                phase_step_sine[i], phase_step_cosine[i], half, dt, angle[i], rate[i],
                sine[i], cosine[i], phase_sine[i], phase_cosine[i])
            new_angle[i] = a
            new_rate[i] = r
            new_sine[i] = s
            new_cosine[i] = c
            redo += largest > SMALL_ANGLE_LIMIT_RAD
        return redo
    # Forces at every stage: rk4's operations, a stage at a time across the chunk.
    k_sum, rate_sum, largest = stage[3], stage[4], stage[5]
    mid_sine, end_sine = stage[6], stage[7]
    stage_sine, stage_cosine, stage_rate = stage[8], stage[9], stage[10]
    for i in range(m):
        lateral = lateral_force(_given_law, 0, force[i], stiffness[i], 0.0, 0.0, 0.0,
                                 length[i], amplitude[i], gain[i], sine[i], cosine[i],
                                 rate[i], phase_sine[i])
        k1 = lever[i] * lateral * cosine[i] - gravity[i] * sine[i] - damping[i] * rate[i]
        mid_phase_sine, mid_phase_cosine = turn(phase_sine[i], phase_cosine[i],
                                                 phase_step_sine[i], phase_step_cosine[i])
        end_phase_sine, _ = turn(mid_phase_sine, mid_phase_cosine, phase_step_sine[i],
                                  phase_step_cosine[i])
        mid_sine[i] = mid_phase_sine
        end_sine[i] = end_phase_sine
        k_sum[i] = k1
        rate_sum[i] = rate[i]
        largest[i] = 0.0
        stage_rate[i] = rate[i]  # the slopes of stage 2: (theta', k1)
        stage_sine[i] = k1
    for number in range(3):  # stages 2, 3, 4
        size = dt if number == 2 else half
        weight = 1.0 if number == 2 else 2.0
        for i in range(m):
            delta = size * stage_rate[i]
            s, c = rotate(sine[i], cosine[i], delta, exact)
            slope_rate = stage_sine[i]
            stage_rate[i] = rate[i] + size * slope_rate
            stage_sine[i] = s
            stage_cosine[i] = c
            largest[i] = max(largest[i], abs(delta))
            offset[i] = length[i] * s
        _section_law_pass(row, c0, c1, c2, offset, work, force, stiffness)
        for i in range(m):
            phase = end_sine[i] if number == 2 else mid_sine[i]
            lateral = lateral_force(_given_law, 0, force[i], stiffness[i], 0.0, 0.0, 0.0,
                                     length[i], amplitude[i], gain[i], stage_sine[i],
                                     stage_cosine[i], stage_rate[i], phase)
            k = (lever[i] * lateral * stage_cosine[i] - gravity[i] * stage_sine[i]
                 - damping[i] * stage_rate[i])
            k_sum[i] = k_sum[i] + weight * k
            rate_sum[i] = rate_sum[i] + weight * stage_rate[i]
            stage_sine[i] = k  # the next stage's slopes: (this stage's rate, k)
    for i in range(m):
        if exact and status[i] != STATUS_OK:
            continue
        delta = (dt / 6.0) * rate_sum[i]
        new_rate[i] = rate[i] + (dt / 6.0) * k_sum[i]
        new_sine[i], new_cosine[i] = rotate(sine[i], cosine[i], delta, exact)
        new_angle[i] = angle[i] + delta
        redo += max(largest[i], abs(delta)) > SMALL_ANGLE_LIMIT_RAD
    return redo


def _section_chunk(row: FloatArray, staged: bool, steps: int,
                   dt: float, c0: FloatArray, c1: FloatArray, c2: FloatArray,
                   length: FloatArray, lever: FloatArray, gravity: FloatArray,
                   damping: FloatArray, max_offset: FloatArray, amplitude: FloatArray,
                   frequency: FloatArray, phase: FloatArray, gain: FloatArray,
                   angle: FloatArray, rate: FloatArray, status: IntArray,
                   stop_step: IntArray, segment_peak: FloatArray, last_peak: FloatArray,
                   first_peak: FloatArray, first_crossing_s: FloatArray,
                   last_crossing_s: FloatArray, crossings: IntArray, max_abs: FloatArray,
                   history: FloatArray) -> None:
    """The chunk loop of ``section`` (run_chunk's, a step at a time by _section_step), for
    configurations on one table: ``row`` its yaw-0 series, c0..c2 the law's constants
    (SectionLaw.kernel_columns)."""
    m = angle.shape[0]
    keep = history.shape[0] > 0
    half = 0.5 * dt
    phase_step_sine = np.sin(frequency * half)
    phase_step_cosine = np.cos(frequency * half)
    sine = np.empty(m)
    cosine = np.empty(m)
    phase_sine = np.empty(m)
    phase_cosine = np.empty(m)
    new_angle = np.empty(m)
    new_rate = np.empty(m)
    new_sine = np.empty(m)
    new_cosine = np.empty(m)
    work = np.empty((14, m))
    stage = np.empty((11, m))
    for index in range(steps):
        if index % REFRESH_STEPS == 0:
            time_s = index * dt
            for i in range(m):
                sine[i] = math.sin(angle[i])
                cosine[i] = math.cos(angle[i])
                phase_sine[i] = math.sin(frequency[i] * time_s + phase[i])
                phase_cosine[i] = math.cos(frequency[i] * time_s + phase[i])
        redo = _section_step(False, staged, row, c0, c1, c2, length, lever,
                             gravity, damping, amplitude, gain, phase_step_sine,
                             phase_step_cosine, half, dt, angle, rate, sine, cosine,
                             phase_sine, phase_cosine, status, new_angle, new_rate, new_sine,
                             new_cosine, work, stage)
        if redo:
            _section_step(True, staged, row, c0, c1, c2, length, lever,
                          gravity, damping, amplitude, gain, phase_step_sine,
                          phase_step_cosine, half, dt, angle, rate, sine, cosine, phase_sine,
                          phase_cosine, status, new_angle, new_rate, new_sine, new_cosine,
                          work, stage)
        stopped = end_step(index, dt, keep, length, max_offset, angle, rate, sine, cosine,
                           new_angle, new_rate, new_sine, new_cosine, status, stop_step,
                           crossings, first_crossing_s, last_crossing_s, last_peak,
                           first_peak, segment_peak, max_abs, phase_sine, phase_cosine,
                           phase_step_sine, phase_step_cosine, history)
        if stopped == m:
            if keep:
                for later in range(index + 2, steps + 1):
                    for i in range(m):
                        history[later, i] = angle[i]
            break


run_section_chunk = cast(ChunkRunner, numba.njit(_section_chunk, nogil=True,
                                                  error_model="numpy"))


def section_groups(law_table: FloatArray,
                    index: FloatArray) -> list[tuple[npt.NDArray[np.intp], FloatArray]]:
    """The configurations by the table they use: (their indices, its yaw-0 series)."""
    table = np.ascontiguousarray(law_table, dtype=np.float64)
    rows = table[np.asarray(index, dtype=np.int64)]
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    return [(np.flatnonzero(inverse == g), np.ascontiguousarray(unique[g]))
            for g in range(unique.shape[0])]


def in_chunks(n: int, threads: int, run: Callable[[slice], None]) -> None:
    """``run`` over ``threads`` contiguous chunks of range(n), each in its own thread."""
    size = -(-n // max(1, threads))
    starts = range(0, n, size)
    if len(starts) == 1:
        run(slice(0, n))
        return
    with concurrent.futures.ThreadPoolExecutor(len(starts)) as pool:
        for future in [pool.submit(run, slice(lo, min(n, lo + size))) for lo in starts]:
            future.result()
