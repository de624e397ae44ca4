"""What the compiled batch loops share: types, status codes, inlining and trigonometry by rotation.

The pendulum's loop (:mod:`slung_sim.physics.batch.pendulum_kernel`) and the section
walls' loop (:mod:`slung_sim.physics.batch.section_kernel`) both take no sin or cos per
RK4 stage: they turn the angle's (sin, cos) by each stage's increment (docs/physics.md,
"Integration"). Nothing here imports rclpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeAlias, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from slung_sim.physics.arrays import FloatArray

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
def inline(function: _Function) -> _Function:
    """``numba.njit`` inlined, keeping the function's signature for the type checker."""
    return cast(_Function, numba.njit(function, inline="always", error_model="numpy"))




# The wall laws with one signature, (offset, c0..c4, image_count) -> (F [N], dF/dy [N/m]).
# _make_chunk_runner closes over one, so numba compiles a loop per model with its law
# inlined, and no branch on the model inside it.
@inline
def small_sincos(delta: float) -> tuple[float, float]:
    """(sin, cos) of a small angle [rad] by Taylor polynomial (|delta| <= 0.25)."""
    d2 = delta * delta
    sine = delta * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (
        -1.0 / 5040.0 + d2 * (1.0 / 362880.0 + d2 * (-1.0 / 39916800.0 + d2 * (
            1.0 / 6227020800.0)))))))
    cosine = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (
        1.0 / 40320.0 + d2 * (-1.0 / 3628800.0 + d2 * (1.0 / 479001600.0 + d2 * (
            -1.0 / 87178291200.0)))))))
    return sine, cosine


@inline
def sincos(delta: float, exact: bool) -> tuple[float, float]:
    if exact:
        return math.sin(delta), math.cos(delta)
    return small_sincos(delta)


@inline
def turn(sine: float, cosine: float, by_sine: float, by_cosine: float) -> tuple[float, float]:
    """(sin, cos) of (a + b) from those of a and of b."""
    return sine * by_cosine + cosine * by_sine, cosine * by_cosine - sine * by_sine


@inline
def rotate(sine: float, cosine: float, delta: float, exact: bool) -> tuple[float, float]:
    """(sin, cos) of (theta + delta) from those of theta."""
    by_sine, by_cosine = sincos(delta, exact)
    return turn(sine, cosine, by_sine, by_cosine)


@inline
def lateral_force(law: WallLaw, image_count: int, c0: float, c1: float, c2: float, c3: float,
                   c4: float, length: float, amplitude: float, gain: float, sine: float,
                   cosine: float, rate: float, phase_sine: float) -> float:
    """Wall force + yaw stand-in [N], as the stepper computes it."""
    force, stiffness = law(length * sine, c0, c1, c2, c3, c4, image_count)
    return force + amplitude * phase_sine + gain * stiffness * (length * cosine * rate)


@inline
def stage(law: WallLaw, image_count: int, staged: bool, exact: bool, c0: float, c1: float,
           c2: float, c3: float, c4: float, length: float, lever: float, gravity: float,
           damping: float, amplitude: float, gain: float, sine: float, cosine: float,
           rate: float, size: float, slope_angle: float, slope_rate: float,
           held_force: float, phase_sine: float) -> tuple[float, float, float]:
    """One RK4 stage at ``(theta + size slope_angle, theta' + size slope_rate)``.

    Returns (the stage's rate, its angular acceleration, |its angle increment|).
    """
    delta = size * slope_angle
    stage_sine, stage_cosine = rotate(sine, cosine, delta, exact)
    stage_rate = rate + size * slope_rate
    force = held_force
    if staged:
        force = lateral_force(law, image_count, c0, c1, c2, c3, c4, length, amplitude,
                               gain, stage_sine, stage_cosine, stage_rate, phase_sine)
    acceleration = lever * force * stage_cosine - gravity * stage_sine - damping * stage_rate
    return stage_rate, acceleration, abs(delta)


@inline
def rk4(law: WallLaw, image_count: int, staged: bool, exact: bool, c0: float, c1: float,
         c2: float, c3: float, c4: float, length: float, lever: float, gravity: float,
         damping: float, amplitude: float, gain: float, phase_step_sine: float,
         phase_step_cosine: float, half: float, dt: float, angle: float, rate: float,
         sine: float, cosine: float, phase_sine: float, phase_cosine: float
         ) -> tuple[float, float, float, float, float]:
    """One RK4 step of one configuration.

    Returns (angle, rate, sin, cos, largest |stage increment|) after the step.
    """
    force = lateral_force(law, image_count, c0, c1, c2, c3, c4, length, amplitude, gain,
                           sine, cosine, rate, phase_sine)
    k1 = lever * force * cosine - gravity * sine - damping * rate
    # sin(omega t + phi) at t + dt/2 and t + dt, by the exact rotation through omega dt / 2.
    mid_phase_sine, mid_phase_cosine = turn(phase_sine, phase_cosine, phase_step_sine,
                                             phase_step_cosine)
    end_phase_sine, _ = turn(mid_phase_sine, mid_phase_cosine, phase_step_sine,
                              phase_step_cosine)
    rate2, k2, delta2 = stage(law, image_count, staged, exact, c0, c1, c2, c3, c4, length,
                               lever, gravity, damping, amplitude, gain, sine, cosine, rate,
                               half, rate, k1, force, mid_phase_sine)
    rate3, k3, delta3 = stage(law, image_count, staged, exact, c0, c1, c2, c3, c4, length,
                               lever, gravity, damping, amplitude, gain, sine, cosine, rate,
                               half, rate2, k2, force, mid_phase_sine)
    rate4, k4, delta4 = stage(law, image_count, staged, exact, c0, c1, c2, c3, c4, length,
                               lever, gravity, damping, amplitude, gain, sine, cosine, rate,
                               dt, rate3, k3, force, end_phase_sine)
    delta = (dt / 6.0) * (rate + 2.0 * rate2 + 2.0 * rate3 + rate4)
    new_rate = rate + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    new_sine, new_cosine = rotate(sine, cosine, delta, exact)
    largest = max(delta2, delta3, delta4, abs(delta))
    return angle + delta, new_rate, new_sine, new_cosine, largest


@inline
def end_step(index: int, dt: float, keep: bool, length: FloatArray, max_offset: FloatArray,
             angle: FloatArray, rate: FloatArray, sine: FloatArray, cosine: FloatArray,
             new_angle: FloatArray, new_rate: FloatArray, new_sine: FloatArray,
             new_cosine: FloatArray, status: IntArray, stop_step: IntArray,
             crossings: IntArray, first_crossing_s: FloatArray, last_crossing_s: FloatArray,
             last_peak: FloatArray, first_peak: FloatArray, segment_peak: FloatArray,
             max_abs: FloatArray, phase_sine: FloatArray, phase_cosine: FloatArray,
             phase_step_sine: FloatArray, phase_step_cosine: FloatArray,
             history: FloatArray) -> int:
    """A step's end for every configuration of a chunk, in place: the stops (non-finite,
    wall contact), the crossing and peak summaries, the state kept, the forcing phase
    moved on by dt, the history row. Returns how many configurations have stopped."""
    m = angle.shape[0]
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
        ps, pc = turn(phase_sine[i], phase_cosine[i], phase_step_sine[i],
                       phase_step_cosine[i])
        phase_sine[i], phase_cosine[i] = turn(ps, pc, phase_step_sine[i],
                                               phase_step_cosine[i])
        if keep:
            history[index + 1, i] = kept
    return stopped
