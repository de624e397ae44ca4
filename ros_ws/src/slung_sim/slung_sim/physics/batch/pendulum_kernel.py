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
from collections.abc import Callable
from typing import Any, TypeAlias, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.walls import force_laws as wall_force_laws
from slung_sim.physics.walls import models as walls
from slung_sim.physics.walls.section.table import locked_force_and_stiffness

#: A wall law with the kernel's one signature:
#: ``(offset [m], c0, c1, c2, c3, c4, image_count) -> (F [N], dF/dy [N/m])``.
WallLaw: TypeAlias = Callable[[float, float, float, float, float, float, int], tuple[float, float]]
#: The compiled loop over one chunk of configurations (see :func:`_make_chunk_runner`).
ChunkRunner: TypeAlias = Callable[..., None]
_Function = TypeVar("_Function", bound=Callable[..., Any])
#: An array of int64 values (status codes, step indices, crossing counts).
IntArray: TypeAlias = npt.NDArray[np.int64]

#: Largest stage increment [rad] the rotation polynomial takes; larger ones use math.sin.
SMALL_ANGLE_LIMIT_RAD: float = 0.25
#: Steps between exact recomputations of sin and cos from the angle.
REFRESH_STEPS: int = 64

#: Status codes, as StepStatus (integrate.py) numbers them.
STATUS_OK: int = 0
STATUS_WALL_CONTACT: int = 1
STATUS_BLEW_UP: int = 2

# error_model="numpy": a division by zero gives inf or nan, as in numpy (the stops catch
# them), instead of a check and a raise that would keep the loop from vectorizing.
# inline="always": numba inlines these into the loop before LLVM sees it.
def _inline(function: _Function) -> _Function:
    """``numba.njit`` inlined, keeping the function's signature for the type checker."""
    return cast(_Function, numba.njit(function, inline="always", error_model="numpy"))


_paper = _inline(wall_force_laws.paper_force_and_stiffness)
_image_series = _inline(wall_force_laws.image_series_force_and_stiffness)
_truncated = _inline(wall_force_laws.truncated_images_force_and_stiffness)


# The wall laws with one signature, (offset, c0..c4, image_count) -> (F [N], dF/dy [N/m]).
# _make_chunk_runner closes over one, so numba compiles a loop per model with its law
# inlined, and no branch on the model inside it.
@_inline
def _no_walls_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                  image_count: int) -> tuple[float, float]:
    return 0.0 * offset, 0.0 * offset


@_inline
def _paper_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
               image_count: int) -> tuple[float, float]:
    return _paper(offset, c0, c1, c2, c3, c4)


@_inline
def _image_series_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                      image_count: int) -> tuple[float, float]:
    return _image_series(math.tan(c0 * offset), c1, c2)


@_inline
def _truncated_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                   image_count: int) -> tuple[float, float]:
    return _truncated(offset, c0, c1, image_count)


#: The compiled law of each wall-model code.
WALL_LAWS: dict[int, WallLaw] = {walls.MODEL_NONE: _no_walls_law, walls.MODEL_PAPER: _paper_law,
             walls.MODEL_IMAGES: _image_series_law, walls.MODEL_IMAGES_TRUNCATED: _truncated_law}


@_inline
def _small_sincos(delta: float) -> tuple[float, float]:
    """(sin, cos) of a small angle [rad] by Taylor polynomial (|delta| <= 0.25)."""
    d2 = delta * delta
    sine = delta * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (
        -1.0 / 5040.0 + d2 * (1.0 / 362880.0 + d2 * (-1.0 / 39916800.0 + d2 * (
            1.0 / 6227020800.0)))))))
    cosine = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (
        1.0 / 40320.0 + d2 * (-1.0 / 3628800.0 + d2 * (1.0 / 479001600.0 + d2 * (
            -1.0 / 87178291200.0)))))))
    return sine, cosine


@_inline
def _sincos(delta: float, exact: bool) -> tuple[float, float]:
    if exact:
        return math.sin(delta), math.cos(delta)
    return _small_sincos(delta)


@_inline
def _turn(sine: float, cosine: float, by_sine: float, by_cosine: float) -> tuple[float, float]:
    """(sin, cos) of (a + b) from those of a and of b."""
    return sine * by_cosine + cosine * by_sine, cosine * by_cosine - sine * by_sine


@_inline
def _rotate(sine: float, cosine: float, delta: float, exact: bool) -> tuple[float, float]:
    """(sin, cos) of (theta + delta) from those of theta."""
    by_sine, by_cosine = _sincos(delta, exact)
    return _turn(sine, cosine, by_sine, by_cosine)


@_inline
def _lateral_force(law: WallLaw, image_count: int, c0: float, c1: float, c2: float, c3: float,
                   c4: float, length: float, amplitude: float, gain: float, sine: float,
                   cosine: float, rate: float, phase_sine: float) -> float:
    """Wall force + yaw stand-in [N], as the stepper computes it."""
    force, stiffness = law(length * sine, c0, c1, c2, c3, c4, image_count)
    return force + amplitude * phase_sine + gain * stiffness * (length * cosine * rate)


@_inline
def _stage(law: WallLaw, image_count: int, staged: bool, exact: bool, c0: float, c1: float,
           c2: float, c3: float, c4: float, length: float, lever: float, gravity: float,
           damping: float, amplitude: float, gain: float, sine: float, cosine: float,
           rate: float, size: float, slope_angle: float, slope_rate: float,
           held_force: float, phase_sine: float) -> tuple[float, float, float]:
    """One RK4 stage at ``(theta + size slope_angle, theta' + size slope_rate)``.

    Returns (the stage's rate, its angular acceleration, |its angle increment|).
    """
    delta = size * slope_angle
    stage_sine, stage_cosine = _rotate(sine, cosine, delta, exact)
    stage_rate = rate + size * slope_rate
    force = held_force
    if staged:
        force = _lateral_force(law, image_count, c0, c1, c2, c3, c4, length, amplitude,
                               gain, stage_sine, stage_cosine, stage_rate, phase_sine)
    acceleration = lever * force * stage_cosine - gravity * stage_sine - damping * stage_rate
    return stage_rate, acceleration, abs(delta)


@_inline
def _rk4(law: WallLaw, image_count: int, staged: bool, exact: bool, c0: float, c1: float,
         c2: float, c3: float, c4: float, length: float, lever: float, gravity: float,
         damping: float, amplitude: float, gain: float, phase_step_sine: float,
         phase_step_cosine: float, half: float, dt: float, angle: float, rate: float,
         sine: float, cosine: float, phase_sine: float, phase_cosine: float
         ) -> tuple[float, float, float, float, float]:
    """One RK4 step of one configuration.

    Returns (angle, rate, sin, cos, largest |stage increment|) after the step.
    """
    force = _lateral_force(law, image_count, c0, c1, c2, c3, c4, length, amplitude, gain,
                           sine, cosine, rate, phase_sine)
    k1 = lever * force * cosine - gravity * sine - damping * rate
    # sin(omega t + phi) at t + dt/2 and t + dt, by the exact rotation through omega dt / 2.
    mid_phase_sine, mid_phase_cosine = _turn(phase_sine, phase_cosine, phase_step_sine,
                                             phase_step_cosine)
    end_phase_sine, _ = _turn(mid_phase_sine, mid_phase_cosine, phase_step_sine,
                              phase_step_cosine)
    rate2, k2, delta2 = _stage(law, image_count, staged, exact, c0, c1, c2, c3, c4, length,
                               lever, gravity, damping, amplitude, gain, sine, cosine, rate,
                               half, rate, k1, force, mid_phase_sine)
    rate3, k3, delta3 = _stage(law, image_count, staged, exact, c0, c1, c2, c3, c4, length,
                               lever, gravity, damping, amplitude, gain, sine, cosine, rate,
                               half, rate2, k2, force, mid_phase_sine)
    rate4, k4, delta4 = _stage(law, image_count, staged, exact, c0, c1, c2, c3, c4, length,
                               lever, gravity, damping, amplitude, gain, sine, cosine, rate,
                               dt, rate3, k3, force, end_phase_sine)
    delta = (dt / 6.0) * (rate + 2.0 * rate2 + 2.0 * rate3 + rate4)
    new_rate = rate + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    new_sine, new_cosine = _rotate(sine, cosine, delta, exact)
    largest = max(delta2, delta3, delta4, abs(delta))
    return angle + delta, new_rate, new_sine, new_cosine, largest


@_inline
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
        a, r, s, c, largest = _rk4(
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
                    a, r, s, c, _ = _rk4(
                        law, image_count, staged, True, c0[i], c1[i], c2[i], c3[i], c4[i],
                        length[i], lever[i], gravity[i], damping[i], amplitude[i], gain[i],
                        phase_step_sine[i], phase_step_cosine[i], half, dt, angle[i], rate[i],
                        sine[i], cosine[i], phase_sine[i], phase_cosine[i])
                    new_angle[i] = a
                    new_rate[i] = r
                    new_sine[i] = s
                    new_cosine[i] = c
            stopped = 0
            for i in range(m):
                running = status[i] == STATUS_OK
                old = angle[i]
                a = new_angle[i]
                finite = math.isfinite(a) and math.isfinite(new_rate[i])
                advance = running and finite
                blew = running and not finite
                contact = advance and abs(length[i] * new_sine[i]) >= max_offset[i]
                crossed = advance and a * old < 0.0
                when = (index + old / (old - a)) * dt
                first = crossings[i] == 0
                first_crossing_s[i] = when if crossed and first else first_crossing_s[i]
                last_crossing_s[i] = when if crossed else last_crossing_s[i]
                last_peak[i] = segment_peak[i] if crossed and not first else last_peak[i]
                first_peak[i] = segment_peak[i] if crossed and crossings[i] == 1 else first_peak[i]
                crossings[i] += crossed
                kept = a if advance else old
                segment_peak[i] = max(0.0 if crossed else segment_peak[i], abs(kept))
                max_abs[i] = max(max_abs[i], abs(kept))
                angle[i] = kept
                rate[i] = new_rate[i] if advance else rate[i]
                sine[i] = new_sine[i] if advance else sine[i]
                cosine[i] = new_cosine[i] if advance else cosine[i]
                status[i] = STATUS_BLEW_UP if blew else (
                    STATUS_WALL_CONTACT if contact else status[i])
                stop_step[i] = index if blew else (index + 1 if contact else stop_step[i])
                stopped += status[i] != STATUS_OK
                # The forcing phase moves on by dt (two half-step rotations).
                ps, pc = _turn(phase_sine[i], phase_cosine[i], phase_step_sine[i],
                               phase_step_cosine[i])
                phase_sine[i], phase_cosine[i] = _turn(ps, pc, phase_step_sine[i],
                                                       phase_step_cosine[i])
                if keep:
                    history[index + 1, i] = kept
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


def _make_section_law(rows: FloatArray) -> WallLaw:
    """``section``'s law with its tables' yaw-0 rows compiled in as constants:
    c0 = pi rho U^2 H, c1 = the contact offset, c2 = x_max, c3 = the row's index."""

    @_inline
    def _section_law(offset: float, c0: float, c1: float, c2: float, c3: float, c4: float,
                     image_count: int) -> tuple[float, float]:
        return locked_force_and_stiffness(offset, c0, c1, c2, rows[int(c3)])
    return cast(WallLaw, _section_law)


@functools.lru_cache(maxsize=8)
def _section_chunk_runner(rows_bytes: bytes, row_count: int) -> ChunkRunner:
    rows = np.frombuffer(rows_bytes, dtype=np.float64).reshape(row_count, -1).copy()
    return _make_chunk_runner(_make_section_law(rows))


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
        ``section`` only: its tables' rows (SectionWalls.kernel_table()), compiled into
        the loop as constants (a new set of tables compiles a new loop).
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
    if model_code == walls.MODEL_SECTION:
        if law_table is None:
            raise ValueError("the section law needs its law_table")
        table = np.ascontiguousarray(law_table, dtype=np.float64)
        runner = _section_chunk_runner(table.tobytes(), table.shape[0])
    else:
        runner = _chunk_runner(model_code)
    columns = [np.ascontiguousarray(coefficients[:, k]) for k in range(coefficients.shape[1])]
    order = ("length", "lever", "gravity", "damping", "max_offset", "amplitude", "frequency",
             "phase", "gain", "angle", "rate", "status", "stop_step", "segment_peak",
             "last_peak", "first_peak", "first_crossing_s", "last_crossing_s", "crossings",
             "max_abs")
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
