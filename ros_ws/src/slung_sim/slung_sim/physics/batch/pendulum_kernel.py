"""The compiled (numba) inner loop of :func:`slung_sim.physics.batch.pendulum.simulate_batch`.

It runs :func:`simulate_batch`'s scheme step for step: the wall force from the very force
laws the wall models evaluate (:mod:`slung_sim.physics.walls.force_laws`, compiled here),
the yaw stand-ins of :mod:`slung_sim.physics.pendulum.forcing`, the stops of
:class:`~slung_sim.physics.pendulum.integrate.PendulumStepper`. It is compiled because at dt = 1 ms
the numpy call overhead, not the arithmetic, sets a sweep's time. Why it vectorizes and
how it takes no sin or cos per RK4 stage (trigonometry by rotation): docs/physics.md,
"Integration". Nothing here imports rclpy.
"""
from __future__ import annotations

import concurrent.futures
import functools
import math
from typing import Any, cast

import numba
import numpy as np
import numpy.typing as npt

from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch import section_kernel
from slung_sim.physics.batch.kernel_common import (
    REFRESH_STEPS,
    SMALL_ANGLE_LIMIT_RAD,
    STATUS_OK,
    ChunkRunner,
    IntArray,
    WallLaw,
    end_step,
    inline,
    rk4,
)
from slung_sim.physics.walls import base as walls
from slung_sim.physics.walls import force_laws as wall_force_laws

_paper = inline(wall_force_laws.paper_force_and_stiffness)
_image_series = inline(wall_force_laws.image_series_force_and_stiffness)
_truncated = inline(wall_force_laws.truncated_images_force_and_stiffness)


@inline
def _no_walls_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                  image_count: int) -> tuple[float, float]:
    return 0.0 * offset, 0.0 * offset


@inline
def _paper_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
               image_count: int) -> tuple[float, float]:
    return _paper(offset, c0, c1, c2, c3, c4)


@inline
def _image_series_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                      image_count: int) -> tuple[float, float]:
    return _image_series(math.tan(c0 * offset), c1, c2)


@inline
def _truncated_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                   image_count: int) -> tuple[float, float]:
    return _truncated(offset, c0, c1, image_count)


#: The compiled law of each wall-model code.
WALL_LAWS: dict[int, WallLaw] = {walls.MODEL_NONE: _no_walls_law, walls.MODEL_PAPER: _paper_law,
             walls.MODEL_IMAGES: _image_series_law, walls.MODEL_IMAGES_TRUNCATED: _truncated_law}


@inline
def _advance(law: WallLaw, image_count: int, staged: bool, c0: FloatArray, c1: FloatArray,
             c2: FloatArray, c3: FloatArray, c4: FloatArray, length: FloatArray,
             lever: FloatArray, gravity: FloatArray, damping: FloatArray,
             amplitude: FloatArray, gain: FloatArray, phase_step_sine: FloatArray,
             phase_step_cosine: FloatArray, half: float, dt: float, angle: FloatArray,
             rate: FloatArray, sine: FloatArray, cosine: FloatArray, phase_sine: FloatArray,
             phase_cosine: FloatArray, new_angle: FloatArray, new_rate: FloatArray,
             new_sine: FloatArray, new_cosine: FloatArray) -> int:
    """The vectorized pass: every configuration of a chunk by the rotation polynomial.

    Returns how many need the step redone with exact trigonometry.
    """
    redo = 0
    for i in range(angle.shape[0]):
        a, r, s, c, largest = rk4(
            law, image_count, staged, False, c0[i], c1[i], c2[i], c3[i], c4[i], length[i],
            lever[i], gravity[i], damping[i], amplitude[i], gain[i], phase_step_sine[i],
            phase_step_cosine[i], half, dt, angle[i], rate[i], sine[i], cosine[i],
            phase_sine[i], phase_cosine[i])
        new_angle[i] = a
        new_rate[i] = r
        new_sine[i] = s
        new_cosine[i] = c
        redo += largest > SMALL_ANGLE_LIMIT_RAD
    return redo


def _make_chunk_runner(law: WallLaw) -> ChunkRunner:
    """The chunk loop compiled for one wall law.

    A closure, so that numba sees the law as a constant and inlines it into the loop
    (passed as an argument it would be called through a pointer, and not vectorize).
    """

    def run_chunk(image_count: int, staged: bool, steps: int, dt: float, c0: FloatArray,
                  c1: FloatArray, c2: FloatArray, c3: FloatArray, c4: FloatArray,
                  length: FloatArray, lever: FloatArray, gravity: FloatArray,
                  damping: FloatArray, max_offset: FloatArray, amplitude: FloatArray,
                  frequency: FloatArray, phase: FloatArray, gain: FloatArray,
                  angle: FloatArray, rate: FloatArray, status: IntArray, stop_step: IntArray,
                  segment_peak: FloatArray, last_peak: FloatArray, first_peak: FloatArray,
                  first_crossing_s: FloatArray, last_crossing_s: FloatArray,
                  crossings: IntArray, max_abs: FloatArray, history: FloatArray) -> None:
        """Advance one chunk of configurations ``steps`` steps in place (see run_batch)."""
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
        for index in range(steps):
            if index % REFRESH_STEPS == 0:
                time_s = index * dt
                for i in range(m):
                    sine[i] = math.sin(angle[i])
                    cosine[i] = math.cos(angle[i])
                    phase_sine[i] = math.sin(frequency[i] * time_s + phase[i])
                    phase_cosine[i] = math.cos(frequency[i] * time_s + phase[i])
            redo = _advance(law, image_count, staged, c0, c1, c2, c3, c4, length, lever, gravity,
                            damping, amplitude, gain, phase_step_sine, phase_step_cosine, half,
                            dt, angle, rate, sine, cosine, phase_sine, phase_cosine, new_angle,
                            new_rate, new_sine, new_cosine)
            if redo:
                for i in range(m):
                    if status[i] != STATUS_OK:
                        continue
                    a, r, s, c, _ = rk4(
                        law, image_count, staged, True, c0[i], c1[i], c2[i], c3[i], c4[i],
                        length[i], lever[i], gravity[i], damping[i], amplitude[i], gain[i],
                        phase_step_sine[i], phase_step_cosine[i], half, dt, angle[i], rate[i],
                        sine[i], cosine[i], phase_sine[i], phase_cosine[i])
                    new_angle[i] = a
                    new_rate[i] = r
                    new_sine[i] = s
                    new_cosine[i] = c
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

    return cast(ChunkRunner, numba.njit(run_chunk, nogil=True, error_model="numpy"))


@functools.cache
def _chunk_runner(model_code: int) -> ChunkRunner:
    return _make_chunk_runner(WALL_LAWS[model_code])


def run_batch(model_code: int, image_count: int, staged: bool, steps: int, dt: float,
              threads: int, coefficients: FloatArray, history: FloatArray,
              law_table: FloatArray | None = None,
              **arrays: npt.NDArray[np.float64 | np.int64]) -> None:
    """Advance every configuration ``steps`` steps, in place, in ``threads`` chunks.

    Parameters
    ----------
    model_code, image_count : int
        The wall model (MODEL_* of walls.py) and, for ``images-N``, N. Each model's loop
        is compiled on its first use (a few seconds).
    staged : bool
        Forces at every RK4 stage (True) or held over the step (False).
    steps : int
        Steps to take; dt [s] each.
    threads : int
        Chunks of configurations, each run in its own thread (the compiled loop
        releases the GIL).
    coefficients : ndarray, shape (n, KERNEL_COEFFICIENT_COUNT)
        The wall law's constants (WallModel.kernel_coefficients()).
    history : ndarray, shape (steps + 1, n) or (0, n)
        Every step's angle when it has rows; row 0 is filled by the caller.
    law_table : ndarray, optional
        ``section`` only: its tables' rows (SectionWalls.kernel_table()), indexed by
        the coefficients' column 3 (an argument of the one compiled section loop: no
        compilation per set of tables).
    **arrays : ndarray, shape (n,)
        Inputs ``length`` l [m], ``lever`` l / I [1/(kg m)], ``gravity`` m g l / I
        [1/s^2], ``damping`` c / I [1/s], ``max_offset`` the largest |l sin theta| before
        wall contact [m], ``amplitude`` [N], ``frequency`` [rad/s] and ``phase`` [rad] of
        the sine forcing (amplitude 0 when not sine), ``gain`` [s] of wall_derivative (0
        when not). Updated in place: ``angle`` [rad] and ``rate`` [rad/s] (a stopped
        configuration keeps its last state: the touching one, or the last finite one),
        ``status`` (STATUS_*), ``stop_step`` (index of the last state reached),
        ``crossings`` (int64), and the running summaries ``segment_peak``,
        ``last_peak``, ``first_peak``, ``first_crossing_s``, ``last_crossing_s``,
        ``max_abs`` (see BatchResult).
    """
    columns = [np.ascontiguousarray(coefficients[:, k]) for k in range(coefficients.shape[1])]
    order = ("length", "lever", "gravity", "damping", "max_offset", "amplitude", "frequency",
             "phase", "gain", "angle", "rate", "status", "stop_step", "segment_peak",
             "last_peak", "first_peak", "first_crossing_s", "last_crossing_s", "crossings",
             "max_abs")
    if model_code in (walls.MODEL_SECTION, walls.MODEL_CLOSED):
        if law_table is None:
            raise ValueError("the section law needs its law_table")
        # One loop per table (a sweep of one geometry: one), so that the series runs on
        # one row across the chunk; each configuration's arithmetic is its own, so the
        # grouping changes no result.
        groups = section_kernel.section_groups(law_table, columns[3])
        for indices, row in groups:
            whole = len(groups) == 1
            laws = columns[:3] if whole else [c[indices] for c in columns[:3]]
            state = ([arrays[name] for name in order] if whole
                     else [arrays[name][indices] for name in order])
            kept = history if whole else history[:, indices]

            def run_section(part: slice, row: FloatArray = row, laws: list[FloatArray] = laws,
                            state: list[npt.NDArray[Any]] = state,
                            kept: FloatArray = kept) -> None:
                section_kernel.run_section_chunk(row, staged, steps, dt,
                                                 *[c[part] for c in laws],
                                                 *[a[part] for a in state], kept[:, part])
            section_kernel.in_chunks(indices.size, threads, run_section)
            if not whole:
                for name, values in zip(order, state, strict=True):
                    arrays[name][indices] = values
                history[:, indices] = kept
        return
    runner = _chunk_runner(model_code)
    n = arrays["angle"].shape[0]
    size = -(-n // max(1, threads))

    def run(lo: int) -> None:
        part = slice(lo, min(n, lo + size))
        runner(image_count, staged, steps, dt, *[c[part] for c in columns],
               *[arrays[name][part] for name in order], history[:, part])

    starts = range(0, n, size)
    if len(starts) == 1:
        run(0)
        return
    with concurrent.futures.ThreadPoolExecutor(len(starts)) as pool:
        for future in [pool.submit(run, lo) for lo in starts]:
            future.result()
