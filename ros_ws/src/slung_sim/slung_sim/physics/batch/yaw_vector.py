"""The SIMD form of :mod:`slung_sim.physics.batch.yaw_kernel`: many configurations per
vector instruction, for sweeps (``simulate_yaw_batch(..., exact=False)``, the default).

Same equations, same RK4, every expression as in the scalar model; two differences, both
at the rounding level (measured in docs/benchmarks.md, "Yaw batch", and bounded in
tests/physics/test_yaw_batch.py):

1. sin and cos are the polynomial kernels below (fdlibm's: within 2 ulp of libm, or
   1e-25 absolutely next to a zero, for angles up to 1e6 rad) instead of libm calls,
   which cannot be vectorized here; tan is their quotient.
2. ``sin 2psi`` is ``2 sin psi cos psi``.

The rest is the scalar model's arithmetic in its order.

LLVM vectorizes a loop over configurations only when it can prove that its stores do
not overlap its loads. So a block of ``LANES`` configurations keeps all its numbers in
one flat work array with rows of the compile-time length ``LANES``: every access is
``work[row * LANES + lane]``, at distances LLVM can check. The airload map (a table
search per configuration) is applied lane by lane between the vector loops, by the
exact loop's code.
Nothing here imports rclpy.
"""
from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from pathlib import Path
from typing import cast

import numba
import numpy as np

from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch import yaw_kernel as k
from slung_sim.physics.batch.yaw_kernel import IntArray


def _drop_stale_cache() -> None:
    """Forget this file's cached compilations when yaw_batch_kernel.py changed.

    The kernels are cached on disk (``cache=True``: compiling them was most of a
    sweep's time, paid by every process), and numba keys a cache on the source file of
    the function alone; the loop here inlines yaw_batch_kernel's functions, so a change
    there would otherwise go unseen.
    """
    folder = Path(__file__).parent / "__pycache__"
    stamp = folder / f"{Path(__file__).stem}.kernel-sha256"
    digest = hashlib.sha256(Path(k.__file__).read_bytes()).hexdigest()
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for index in folder.glob(f"{Path(__file__).stem}.*.nbi"):
            index.unlink()
        folder.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:   # a read-only install: numba caches elsewhere or not at all
        pass


_drop_stale_cache()

#: Configurations per block: one row of the work array (a multiple of any vector width).
LANES = 32

# Rows of a block's work array: the state, sin/cos of its angles, the stage's state and
# its sin/cos, the last stage's derivative, the RK4 sums, loads, the new state.
_X = 0            # theta, theta', psi, psi' (4 rows)
_TRIG = 4         # sin theta, cos theta, sin psi, cos psi of _X (4 rows)
_Y = 8            # the stage's state (4 rows)
_YTRIG = 12       # sin/cos of the stage's angles (4 rows)
_PREVIOUS = 16    # the last stage's d(state)/dt (4 rows)
_SUMS = 20        # k1 + 2 k2 + 2 k3 + k4 (4 rows)
_HELD = 24        # the step's force and moment (2 rows)
_LOADS = 26       # the stage's force, moment, and the local flow u, v (4 rows)
_NEW = 30         # the step's end state (4 rows)
_NEWTRIG = 34     # sin/cos of its angles (4 rows)
_CONTACT = 38     # 1.0 where the end state touches a wall
_PARAMETERS = 39  # the P_* columns, one row each
_ROWS = _PARAMETERS + k.PARAMETER_COUNT

# fdlibm's __kernel_sin and __kernel_cos on [-pi/4, pi/4], and pi/2 in three 33-bit
# pieces (k times each is exact for |k| < 2^20; the rest, 8.5e-32, is left out).
_TWO_OVER_PI = 2.0 / math.pi
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, \
    -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, \
    1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, \
    2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, \
    -1.13596475577881948265e-11


@k.inlined
def sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x) without branches (so that a loop of them vectorizes): within
    2 ulp of libm, or 1e-25 absolutely next to a zero, for |x| < 1e6 rad."""
    turns = math.floor(x * _TWO_OVER_PI + 0.5)
    y = ((x - turns * _PIO2_1) - turns * _PIO2_2) - turns * _PIO2_3
    z = y * y
    sine = y + z * y * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    half_z = 0.5 * z
    w = 1.0 - half_z
    cosine = w + (((1.0 - w) - half_z)
                  + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    # The quadrant, turns mod 4, as 0.0 .. 3.0; its selections as exact 0/1 products.
    quadrant = turns - 4.0 * math.floor(0.25 * turns)
    upper = math.floor(0.5 * quadrant)
    odd = quadrant - 2.0 * upper
    even = 1.0 - odd
    after = quadrant + 1.0
    sign_cos = 1.0 - 2.0 * math.floor(0.5 * (after - 4.0 * math.floor(0.25 * after)))
    return ((1.0 - 2.0 * upper) * (odd * cosine + even * sine),
            sign_cos * (odd * sine + even * cosine))


@k.inlined
def _stage_loads(w: FloatArray) -> None:
    """Potential-flow loads of every lane at the stage state (_Y, _YTRIG) into _LOADS:
    yaw_batch_kernel._loads without the map, expression for expression."""
    b = LANES
    q = _PARAMETERS * b
    for i in range(b):
        sin_yaw, cos_yaw = w[(_YTRIG + 2) * b + i], w[(_YTRIG + 3) * b + i]
        offset = w[q + k.P_LENGTH * b + i] * w[_YTRIG * b + i]
        sine, cosine = sin_cos(math.pi * offset / w[q + k.P_WIDTH * b + i])
        force, moment, u, v = k.image_flow(
            sin_yaw, cos_yaw, sine / cosine, w[q + k.P_SCALE * b + i],
            w[q + k.P_ALONG * b + i], w[q + k.P_ACROSS * b + i], w[q + k.P_AREA * b + i],
            w[q + k.P_CROSS * b + i], w[q + k.P_ALPHA_SQ * b + i], w[q + k.P_STREAM * b + i],
            w[q + k.P_FORCE_CONSTANT * b + i], w[q + k.P_MOMENT_CONSTANT * b + i])
        span = w[q + k.P_SPAN * b + i]
        w[_LOADS * b + i] = span * force
        w[(_LOADS + 1) * b + i] = span * moment
        w[(_LOADS + 2) * b + i] = u
        w[(_LOADS + 3) * b + i] = v


@k.inlined
def _stage_accelerations(w: FloatArray, weight: float, first: bool) -> None:
    """theta'', psi'' of every lane at the stage state with _LOADS (or, with the map,
    whatever _apply_maps left there); then the stage's derivative into _PREVIOUS and
    ``weight`` times it added to _SUMS (set, at the first stage)."""
    b = LANES
    q = _PARAMETERS * b
    for i in range(b):
        rate, yaw, yaw_rate = w[(_Y + 1) * b + i], w[(_Y + 2) * b + i], w[(_Y + 3) * b + i]
        sin_angle, cos_angle = w[_YTRIG * b + i], w[(_YTRIG + 1) * b + i]
        sin_yaw, cos_yaw = w[(_YTRIG + 2) * b + i], w[(_YTRIG + 3) * b + i]
        force, moment = w[_LOADS * b + i], w[(_LOADS + 1) * b + i]
        gain = w[q + k.P_INERTIA_GAIN * b + i]
        inertia = w[q + k.P_ROLL_INERTIA * b + i] + gain * sin_yaw * sin_yaw
        slope = gain * (2.0 * sin_yaw * cos_yaw)
        roll_moment = (-w[q + k.P_GRAVITY * b + i] * sin_angle
                       - w[q + k.P_ROLL_DAMPING * b + i] * rate
                       + w[q + k.P_LENGTH * b + i] * cos_angle * force
                       - slope * yaw_rate * rate)
        # Both slings at once: a linear row has no leg moment (and a safe height of 1),
        # a four-leg row no stiffness (YawConfig refuses both).
        height = math.sqrt(w[q + k.P_LEG_HEIGHT_SQ * b + i]
                           - w[q + k.P_LEG_TWIST * b + i] * (1.0 - cos_yaw))
        sling = w[q + k.P_LEG_MOMENT * b + i] * sin_yaw / height \
            - w[q + k.P_SLING_STIFFNESS * b + i] * yaw
        yaw_total = (0.5 * slope * rate * rate + moment + sling
                     - w[q + k.P_YAW_DAMPING * b + i] * yaw_rate)
        roll = roll_moment / inertia
        yaw_acc = yaw_total / w[q + k.P_YAW_INERTIA * b + i]
        w[_PREVIOUS * b + i] = rate
        w[(_PREVIOUS + 1) * b + i] = roll
        w[(_PREVIOUS + 2) * b + i] = yaw_rate
        w[(_PREVIOUS + 3) * b + i] = yaw_acc
        if first:
            w[_SUMS * b + i] = rate
            w[(_SUMS + 1) * b + i] = roll
            w[(_SUMS + 2) * b + i] = yaw_rate
            w[(_SUMS + 3) * b + i] = yaw_acc
            w[_HELD * b + i] = force
            w[(_HELD + 1) * b + i] = moment
        else:
            w[_SUMS * b + i] = w[_SUMS * b + i] + weight * rate
            w[(_SUMS + 1) * b + i] = w[(_SUMS + 1) * b + i] + weight * roll
            w[(_SUMS + 2) * b + i] = w[(_SUMS + 2) * b + i] + weight * yaw_rate
            w[(_SUMS + 3) * b + i] = w[(_SUMS + 3) * b + i] + weight * yaw_acc


@k.inlined
def _stage_state(w: FloatArray, h: float) -> None:
    """The stage's state ``x + h k`` of every lane, and the sin/cos of its angles."""
    b = LANES
    for i in range(b):
        for row in range(4):
            w[(_Y + row) * b + i] = w[(_X + row) * b + i] + h * w[(_PREVIOUS + row) * b + i]
        w[_YTRIG * b + i], w[(_YTRIG + 1) * b + i] = sin_cos(w[_Y * b + i])
        w[(_YTRIG + 2) * b + i], w[(_YTRIG + 3) * b + i] = sin_cos(w[(_Y + 2) * b + i])


@k.inlined
def _step_end(w: FloatArray, sixth: float) -> None:
    """The step's end state of every lane, the sin/cos of its angles, its contact test."""
    b = LANES
    q = _PARAMETERS * b
    for i in range(b):
        for row in range(4):
            w[(_NEW + row) * b + i] = w[(_X + row) * b + i] + sixth * w[(_SUMS + row) * b + i]
        sin_angle, cos_angle = sin_cos(w[_NEW * b + i])
        sin_yaw, cos_yaw = sin_cos(w[(_NEW + 2) * b + i])
        w[_NEWTRIG * b + i], w[(_NEWTRIG + 1) * b + i] = sin_angle, cos_angle
        w[(_NEWTRIG + 2) * b + i], w[(_NEWTRIG + 3) * b + i] = sin_yaw, cos_yaw
        extent = 0.5 * (w[q + k.P_BOX_LENGTH * b + i] * abs(sin_yaw)
                        + w[q + k.P_BOX_WIDTH * b + i] * abs(cos_yaw))
        touching = abs(w[q + k.P_LENGTH * b + i] * sin_angle) \
            >= w[q + k.P_CONTACT_HALF_WIDTH * b + i] - extent
        w[_CONTACT * b + i] = 1.0 if touching else 0.0


@numba.njit(error_model="numpy", cache=True)
def _apply_maps(w: FloatArray, map_lanes: IntArray, start: int, parameters: FloatArray,
                breaks: FloatArray, counts: IntArray, tables: FloatArray) -> None:
    """The loads of the lanes with an airload map, one by one, over _LOADS: the exact
    loop's (yaw_batch_kernel._loads, whose image force has libm's tan)."""
    b = LANES
    for i in map_lanes:
        row = start + i
        force, moment = k._loads(
            parameters, row, breaks, counts[row], tables, w[(_Y + 1) * b + i],
            w[(_Y + 2) * b + i], w[_YTRIG * b + i], w[(_YTRIG + 1) * b + i],
            w[(_YTRIG + 2) * b + i], w[(_YTRIG + 3) * b + i])
        w[_LOADS * b + i], w[(_LOADS + 1) * b + i] = force, moment


def _run_chunk(staged: bool, steps: int, dt: float, parameters: FloatArray, breaks: FloatArray,
               counts: IntArray, tables: FloatArray, state: FloatArray, status: IntArray,
               stop_step: IntArray, max_abs_swing: FloatArray, max_yaw_change: FloatArray,
               history: FloatArray) -> None:
    """yaw_batch_kernel's chunk, ``LANES`` configurations at a time (yaw_batch_run)."""
    n = state.shape[0]
    keep = history.shape[1] > 0
    half = 0.5 * dt
    sixth = dt / 6.0
    b = LANES
    w = np.empty(_ROWS * b)
    for start in range(0, n, b):
        lanes = min(b, n - start)
        for i in range(b):
            # Padding lanes repeat the block's first configuration (finite, ignored).
            source = start + i if i < lanes else start
            for column in range(k.PARAMETER_COUNT):
                w[(_PARAMETERS + column) * b + i] = parameters[source, column]
            if parameters[source, k.P_LEGS] == 0.0:
                w[(_PARAMETERS + k.P_LEG_HEIGHT_SQ) * b + i] = 1.0
                w[(_PARAMETERS + k.P_LEG_MOMENT) * b + i] = 0.0
            for row in range(4):
                w[(_X + row) * b + i] = state[source, row]
            w[_TRIG * b + i], w[(_TRIG + 1) * b + i] = sin_cos(state[source, 0])
            w[(_TRIG + 2) * b + i], w[(_TRIG + 3) * b + i] = sin_cos(state[source, 2])
        map_lanes = np.array([i for i in range(lanes) if parameters[start + i, k.P_MAP] != 0.0],
                             dtype=np.int64)
        running = np.ones(lanes, dtype=np.bool_)
        start_yaw = state[start:start + lanes, 2].copy()
        largest_swing = np.abs(state[start:start + lanes, 0])
        largest_turn = np.zeros(lanes)
        code = np.full(lanes, k.STATUS_OK, dtype=np.int64)
        last = np.full(lanes, steps, dtype=np.int64)
        active = lanes
        for index in range(steps):
            if active == 0:
                break
            for i in range(b):
                for row in range(4):
                    w[(_Y + row) * b + i] = w[(_X + row) * b + i]
                    w[(_YTRIG + row) * b + i] = w[(_TRIG + row) * b + i]
            _stage_loads(w)
            _apply_maps(w, map_lanes, start, parameters, breaks, counts, tables)
            _stage_accelerations(w, 1.0, True)
            for stage in range(3):
                _stage_state(w, dt if stage == 2 else half)
                if staged:
                    _stage_loads(w)
                    _apply_maps(w, map_lanes, start, parameters, breaks, counts, tables)
                else:
                    for i in range(b):
                        w[_LOADS * b + i] = w[_HELD * b + i]
                        w[(_LOADS + 1) * b + i] = w[(_HELD + 1) * b + i]
                _stage_accelerations(w, 1.0 if stage == 2 else 2.0, False)
            _step_end(w, sixth)
            for i in range(lanes):
                if not running[i]:
                    continue
                n0, n1 = w[_NEW * b + i], w[(_NEW + 1) * b + i]
                n2, n3 = w[(_NEW + 2) * b + i], w[(_NEW + 3) * b + i]
                if not (math.isfinite(n0) and math.isfinite(n1) and math.isfinite(n2)
                        and math.isfinite(n3)):
                    code[i], last[i], running[i] = k.STATUS_BLEW_UP, index, False
                    active -= 1
                    continue
                for row in range(4):
                    w[(_X + row) * b + i] = w[(_NEW + row) * b + i]
                    w[(_TRIG + row) * b + i] = w[(_NEWTRIG + row) * b + i]
                largest_swing[i] = max(largest_swing[i], abs(n0))
                largest_turn[i] = max(largest_turn[i], abs(n2 - start_yaw[i]))
                if keep:
                    history[0, index + 1, start + i] = n0
                    history[1, index + 1, start + i] = n1
                    history[2, index + 1, start + i] = n2
                    history[3, index + 1, start + i] = n3
                if w[_CONTACT * b + i] != 0.0:
                    code[i], last[i], running[i] = k.STATUS_WALL_CONTACT, index + 1, False
                    active -= 1
        for i in range(lanes):
            row = start + i
            if keep:
                for later in range(last[i] + 1, steps + 1):
                    for column in range(4):
                        history[column, later, row] = w[(_X + column) * b + i]
            for column in range(4):
                state[row, column] = w[(_X + column) * b + i]
            status[row] = code[i]
            stop_step[row] = last[i]
            max_abs_swing[row] = largest_swing[i]
            max_yaw_change[row] = largest_turn[i]


# nogil: the chunks run in threads (yaw_batch_run.run_in_chunks).
compiled_chunk = cast(Callable[..., None], numba.njit(_run_chunk, nogil=True, error_model="numpy",
                                                      cache=True))
