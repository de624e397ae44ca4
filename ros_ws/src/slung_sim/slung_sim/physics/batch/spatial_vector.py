"""The SIMD form of :mod:`slung_sim.physics.batch.spatial_kernel`: many roll-pitch-yaw
configurations per vector instruction (``simulate_spatial_batch(..., exact=False)``, the
default), for the 2-D strip walls without an airload map (``none``, ``paper``,
``images``, ``images-N``); rows with a map or the closed section run in the exact loop.

Same equations, same RK4, the same stops, every expression as in the scalar model; two
differences, both at the rounding level (as :mod:`slung_sim.physics.batch.yaw_vector`,
whose branch-free sin and cos it uses):

1. sin and cos are fdlibm's polynomial kernels (within 2 ulp of libm) instead of libm
   calls, which cannot be vectorized; tan is their quotient.
2. A branch (stream 0, locked yaw, the sling's kind) is a selection between both sides.

A block of ``LANES`` configurations keeps all its numbers in one flat work array with
rows of the compile-time length ``LANES`` (every access ``work[row * LANES + lane]``),
so that LLVM can prove its loops free of overlaps and vectorize them. Nothing here
imports rclpy.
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
from slung_sim.physics.batch import spatial_kernel as k
from slung_sim.physics.batch.yaw_kernel import (
    STATUS_BLEW_UP,
    STATUS_OK,
    STATUS_WALL_CONTACT,
    IntArray,
    image_flow,
    inlined,
)
from slung_sim.physics.batch.yaw_vector import sin_cos


def _drop_stale_cache() -> None:
    """Forget this file's cached compilations when a kernel it inlines changed (numba
    keys a cache on the function's own source file only)."""
    folder = Path(__file__).parent / "__pycache__"
    stamp = folder / f"{Path(__file__).stem}.kernel-sha256"
    from slung_sim.physics.batch import yaw_kernel, yaw_vector
    digest = hashlib.sha256(b"".join(Path(str(m.__file__)).read_bytes()
                                     for m in (k, yaw_kernel, yaw_vector))).hexdigest()
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for index in folder.glob(f"{Path(__file__).stem}.*.nbi"):
            index.unlink()
        folder.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:   # a read-only install
        pass


_drop_stale_cache()

#: Configurations per block: one row of the work array.
LANES = 32

_X = 0            # phi, phi', theta, theta', psi, psi' (6 rows)
_Y = 6            # the stage's state (6 rows)
_T = 12           # sin/cos of the stage's phi, theta, psi (6 rows: sp, cp, st, ct, sy, cy)
_K = 18           # the last stage's d(state)/dt (6 rows)
_SUMS = 24        # k1 + 2 k2 + 2 k3 + k4 (6 rows)
_HELD = 30        # the step's loads F_x, F_y, F_z, N (4 rows)
_LOADS = 34       # the stage's loads (4 rows)
_NEW = 38         # the step's end state (6 rows)
_CONTACT = 44     # 1.0 where the end state touches a wall
_OFFSET = 45      # |c| of the end state
_PARAMETERS = 46  # the P_* columns, one row each
_ROWS = _PARAMETERS + k.PARAMETER_COUNT


@inlined
def _stage_trig(w: FloatArray) -> None:
    """sin and cos of every lane's stage angles (phi, theta, psi) into _T."""
    b = LANES
    for i in range(b):
        w[_T * b + i], w[(_T + 1) * b + i] = sin_cos(w[_Y * b + i])
        w[(_T + 2) * b + i], w[(_T + 3) * b + i] = sin_cos(w[(_Y + 2) * b + i])
        w[(_T + 4) * b + i], w[(_T + 5) * b + i] = sin_cos(w[(_Y + 4) * b + i])


@inlined
def _stage_loads(w: FloatArray) -> None:
    """spatial_kernel.loads_at of every lane (strip walls, no map) into _LOADS."""
    b = LANES
    q = _PARAMETERS * b
    for i in range(b):
        sp, cp = w[_T * b + i], w[(_T + 1) * b + i]
        st, ct = w[(_T + 2) * b + i], w[(_T + 3) * b + i]
        sy, cy = w[(_T + 4) * b + i], w[(_T + 5) * b + i]
        p_rate, t_rate = w[(_Y + 1) * b + i], w[(_Y + 3) * b + i]
        ell = w[q + k.P_LENGTH * b + i]
        stream = w[q + k.P_STREAM * b + i]
        offset = ell * ct * sp
        sine, cosine = sin_cos(math.pi * offset / w[q + k.P_WIDTH * b + i])
        force, flow_moment, local_u, _ = image_flow(
            sy, cy, sine / cosine, w[q + k.P_SCALE * b + i], w[q + k.P_ALONG * b + i],
            w[q + k.P_ACROSS * b + i], w[q + k.P_AREA * b + i], w[q + k.P_CROSS * b + i],
            w[q + k.P_ALPHA_SQ * b + i], stream, w[q + k.P_FORCE_CONSTANT * b + i],
            w[q + k.P_MOMENT_CONSTANT * b + i])
        span = w[q + k.P_SPAN * b + i]
        lateral, moment = span * force, span * flow_moment
        on = 1.0 if stream != 0.0 else 0.0
        blockage = (local_u - stream) / stream if stream != 0.0 else 0.0
        vx = ell * ct * t_rate
        vy = ell * (ct * cp * p_rate - st * sp * t_rate)
        vz = ell * (ct * sp * p_rate + st * cp * t_rate)
        wx, wy, wz = stream - vx, -vy, -vz
        speed = math.sqrt(wx * wx + wy * wy + wz * wz)
        area = w[q + k.P_BOX_HEIGHT * b + i] * (w[q + k.P_BOX_WIDTH * b + i] * abs(cy)
                                                + w[q + k.P_BOX_LENGTH * b + i] * abs(sy))
        grown = 1.0 + blockage
        gain = on * (0.5 * w[q + k.P_RHO * b + i] * speed * (grown * grown)
                     * w[q + k.P_DRAG_COEFFICIENT * b + i] * area)
        w[_LOADS * b + i] = gain * wx
        w[(_LOADS + 1) * b + i] = on * lateral + gain * wy
        w[(_LOADS + 2) * b + i] = 0.0 + gain * wz
        w[(_LOADS + 3) * b + i] = on * moment


@inlined
def _stage_accelerations(w: FloatArray, weight: float, first: bool) -> None:
    """spatial_kernel.accelerations_at of every lane with _LOADS; the stage's derivative
    into _K and ``weight`` times it added to _SUMS (set, with _HELD, at the first)."""
    b = LANES
    q = _PARAMETERS * b
    for i in range(b):
        sp, cp = w[_T * b + i], w[(_T + 1) * b + i]
        st, ct = w[(_T + 2) * b + i], w[(_T + 3) * b + i]
        sy, cy = w[(_T + 4) * b + i], w[(_T + 5) * b + i]
        p_rate, t_rate = w[(_Y + 1) * b + i], w[(_Y + 3) * b + i]
        psi, y_rate = w[(_Y + 4) * b + i], w[(_Y + 5) * b + i]
        fx, fy = w[_LOADS * b + i], w[(_LOADS + 1) * b + i]
        fz, moment = w[(_LOADS + 2) * b + i], w[(_LOADS + 3) * b + i]
        s2y, c2y = sin_cos(2.0 * psi)
        s2t = 2.0 * st * ct
        base = w[q + k.P_POINT_INERTIA * b + i] + w[q + k.P_INERTIA_A * b + i]
        gain, axial = w[q + k.P_INERTIA_GAIN * b + i], w[q + k.P_INERTIA_C * b + i]
        d_pp_t = s2t * (axial - base - gain * sy * sy)
        d_pt_t = -0.5 * gain * st * s2y
        d_py_t = -axial * ct
        d_pp_y = ct * ct * gain * s2y
        d_pt_y = gain * ct * c2y
        d_tt_y = -gain * s2y
        dot_pp = d_pp_t * t_rate + d_pp_y * y_rate
        dot_pt = d_pt_t * t_rate + d_pt_y * y_rate
        dot_py = d_py_t * t_rate
        h_phi = dot_pp * p_rate + dot_pt * t_rate + dot_py * y_rate
        h_theta = (dot_pt * p_rate + d_tt_y * y_rate * t_rate
                   - 0.5 * d_pp_t * p_rate * p_rate - d_pt_t * p_rate * t_rate
                   - d_py_t * p_rate * y_rate)
        h_psi = (dot_py * p_rate - 0.5 * d_pp_y * p_rate * p_rate - d_pt_y * p_rate * t_rate
                 - 0.5 * d_tt_y * t_rate * t_rate)
        ell, weight_moment = w[q + k.P_LENGTH * b + i], w[q + k.P_GRAVITY * b + i]
        q_phi = (ell * ct * (fy * cp + fz * sp) - weight_moment * ct * sp
                 - w[q + k.P_ROLL_DAMPING * b + i] * p_rate)
        q_theta = (ell * (fx * ct - fy * st * sp + fz * st * cp) - weight_moment * st * cp
                   - w[q + k.P_PITCH_DAMPING * b + i] * t_rate)
        # Both slings at once: a linear row has no leg moment (and a safe height of 1),
        # a four-leg row no stiffness (YawConfig refuses both).
        height = math.sqrt(w[q + k.P_LEG_HEIGHT_SQ * b + i]
                           - w[q + k.P_LEG_TWIST * b + i] * (1.0 - cy))
        sling = w[q + k.P_LEG_MOMENT * b + i] * sy / height \
            - w[q + k.P_SLING_STIFFNESS * b + i] * psi
        q_psi = moment + sling - w[q + k.P_YAW_DAMPING * b + i] * y_rate
        r1, r2, r3 = q_phi - h_phi, q_theta - h_theta, q_psi - h_psi
        m_pt = 0.5 * gain * ct * s2y
        m_tt = base + gain * (1.0 - sy * sy)
        inner = ct * ct * (base + gain * sy * sy)
        locked = w[q + k.P_YAW_LOCKED * b + i] != 0.0
        # Locked yaw: the full M_phiphi; free: psi'' eliminated (the reduced one).
        m_pp = inner + axial * st * st if locked else inner
        r1 = r1 if locked else r1 + st * r3
        det = m_pp * m_tt - m_pt * m_pt
        phi_acc = (r1 * m_tt - m_pt * r2) / det
        theta_acc = (m_pp * r2 - m_pt * r1) / det
        psi_acc = 0.0 if locked else r3 / axial + st * phi_acc
        w[_K * b + i] = p_rate
        w[(_K + 1) * b + i] = phi_acc
        w[(_K + 2) * b + i] = t_rate
        w[(_K + 3) * b + i] = theta_acc
        w[(_K + 4) * b + i] = y_rate
        w[(_K + 5) * b + i] = psi_acc
        if first:
            for row in range(6):
                w[(_SUMS + row) * b + i] = w[(_K + row) * b + i]
            for row in range(4):
                w[(_HELD + row) * b + i] = w[(_LOADS + row) * b + i]
        else:
            for row in range(6):
                w[(_SUMS + row) * b + i] = w[(_SUMS + row) * b + i] + weight \
                    * w[(_K + row) * b + i]


@inlined
def _stage_state(w: FloatArray, h: float) -> None:
    """The stage's state ``x + h k`` of every lane."""
    b = LANES
    for i in range(b):
        for row in range(6):
            w[(_Y + row) * b + i] = w[(_X + row) * b + i] + h * w[(_K + row) * b + i]


@inlined
def _step_end(w: FloatArray, sixth: float) -> None:
    """The step's end state of every lane, its |c| and its contact test (StripWalls)."""
    b = LANES
    q = _PARAMETERS * b
    for i in range(b):
        for row in range(6):
            w[(_NEW + row) * b + i] = w[(_X + row) * b + i] + sixth * w[(_SUMS + row) * b + i]
        sp, _ = sin_cos(w[_NEW * b + i])
        _, ct = sin_cos(w[(_NEW + 2) * b + i])
        sy, cy = sin_cos(w[(_NEW + 4) * b + i])
        offset = w[q + k.P_LENGTH * b + i] * ct * sp
        half_span = 0.5 * (w[q + k.P_BOX_LENGTH * b + i] * abs(sy)
                           + w[q + k.P_BOX_WIDTH * b + i] * abs(cy))
        # Free air: W = inf, a margin of inf.
        margin = 0.5 * w[q + k.P_WIDTH * b + i] - half_span - abs(offset)
        w[_CONTACT * b + i] = 1.0 if margin <= 0.0 else 0.0
        w[_OFFSET * b + i] = abs(offset)


def _run_chunk(staged: bool, steps: int, dt: float, parameters: FloatArray, state: FloatArray,
               status: IntArray, stop_step: IntArray, extremes: FloatArray,
               history: FloatArray) -> None:
    """spatial_kernel's chunk (strip walls, no map), ``LANES`` configurations at a time."""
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
            for row in range(6):
                w[(_X + row) * b + i] = state[source, row]
        running = np.ones(lanes, dtype=np.bool_)
        start_yaw = state[start:start + lanes, 4].copy()
        largest = np.zeros((4, lanes))
        for i in range(lanes):
            x0, x2 = state[start + i, 0], state[start + i, 2]
            largest[0, i], largest[1, i] = abs(x0), abs(x2)
            largest[3, i] = abs(parameters[start + i, k.P_LENGTH] * math.cos(x2) * math.sin(x0))
        code = np.full(lanes, STATUS_OK, dtype=np.int64)
        last = np.full(lanes, steps, dtype=np.int64)
        active = lanes
        for index in range(steps):
            if active == 0:
                break
            for i in range(b):
                for row in range(6):
                    w[(_Y + row) * b + i] = w[(_X + row) * b + i]
            _stage_trig(w)
            _stage_loads(w)
            _stage_accelerations(w, 1.0, True)
            for stage in range(3):
                _stage_state(w, dt if stage == 2 else half)
                _stage_trig(w)
                if staged:
                    _stage_loads(w)
                else:
                    for i in range(b):
                        for row in range(4):
                            w[(_LOADS + row) * b + i] = w[(_HELD + row) * b + i]
                _stage_accelerations(w, 1.0 if stage == 2 else 2.0, False)
            _step_end(w, sixth)
            for i in range(lanes):
                if not running[i]:
                    continue
                finite = True
                for row in range(6):
                    if not math.isfinite(w[(_NEW + row) * b + i]):
                        finite = False
                if not finite:
                    code[i], last[i], running[i] = STATUS_BLEW_UP, index, False
                    active -= 1
                    continue
                for row in range(6):
                    w[(_X + row) * b + i] = w[(_NEW + row) * b + i]
                largest[0, i] = max(largest[0, i], abs(w[_X * b + i]))
                largest[1, i] = max(largest[1, i], abs(w[(_X + 2) * b + i]))
                largest[2, i] = max(largest[2, i], abs(w[(_X + 4) * b + i] - start_yaw[i]))
                largest[3, i] = max(largest[3, i], w[_OFFSET * b + i])
                if keep:
                    for row in range(6):
                        history[row, index + 1, start + i] = w[(_X + row) * b + i]
                if w[_CONTACT * b + i] != 0.0:
                    code[i], last[i], running[i] = STATUS_WALL_CONTACT, index + 1, False
                    active -= 1
        for i in range(lanes):
            row = start + i
            if keep:
                for later in range(last[i] + 1, steps + 1):
                    for column in range(6):
                        history[column, later, row] = w[(_X + column) * b + i]
            for column in range(6):
                state[row, column] = w[(_X + column) * b + i]
            status[row] = code[i]
            stop_step[row] = last[i]
            for column in range(4):
                extremes[row, column] = largest[column, i]


# nogil: the chunks run in threads (yaw_run.run_in_chunks).
compiled_chunk = cast(Callable[..., None], numba.njit(_run_chunk, nogil=True, error_model="numpy",
                                                      cache=True))
