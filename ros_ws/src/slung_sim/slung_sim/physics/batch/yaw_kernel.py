"""The exact compiled loop of :func:`slung_sim.physics.batch.yaw.simulate_yaw_batch`
(``exact=True``; the default SIMD loop, :mod:`yaw_batch_vector`, shares its parameter
table, its airload-map code; :func:`yaw_batch_run.run_yaw_batch` runs it).

It integrates the free roll-yaw equations of :class:`~slung_sim.physics.yaw.dynamics.CoupledModel`
(potential flow of :mod:`~slung_sim.physics.walls.potential_yaw` between the walls or in free air,
the optional airload map, the linear or four-leg sling, both dampers) with the classical
RK4 of :func:`~slung_sim.physics.yaw.dynamics.simulate_coupled`, in either of its
schemes (loads at every stage, or held over the step), for many configurations at once.

Every expression is written in the arithmetic order of the scalar model, and the
constants that the scalar model computes in Python (``alpha^2``, ``4 pi rho alpha^3``,
...) are computed in Python by the caller and passed in, so that the only possible
difference from the scalar run is the last bit of the transcendental functions (numba's
libm against numpy's): see docs/benchmarks.md, "Yaw batch", for the measured agreement.

Configurations are independent. Steps run outside and configurations inside: each RK4
stage is one loop over a chunk's configurations, so that the processor overlaps one
configuration's libm calls with the next one's, and the sin and cos of a step's end
state serve both its contact test and the next step's first stage (16 libm calls a
step: sin 2psi and tan at the first stage, sin/cos of theta and psi, sin 2psi and tan at
each of the other three, sin/cos of theta and psi at the end). Chunks of configurations
run in parallel threads (the loop releases the GIL). Nothing here imports rclpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeAlias, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from slung_sim.physics.arrays import FloatArray

#: An array of int64 values (status codes, step indices, break counts).
IntArray: TypeAlias = npt.NDArray[np.int64]
_Function = TypeVar("_Function", bound=Callable[..., Any])

#: Status codes, as StepStatus (integrate.py) numbers them.
STATUS_OK: int = 0
STATUS_WALL_CONTACT: int = 1
STATUS_BLEW_UP: int = 2

# Columns of the per-configuration parameter table (see pack_parameters in yaw_batch.py).
P_LENGTH = 0            # l [m]
P_GRAVITY = 1           # m g l [N m]
P_ROLL_DAMPING = 2      # c [N m s/rad]
P_ROLL_INERTIA = 3      # I_P [kg m^2]
P_INERTIA_GAIN = 4      # m (L^2 - w^2)/12 [kg m^2]
P_YAW_INERTIA = 5       # I_z [kg m^2]
P_YAW_DAMPING = 6       # c_psi [N m s/rad]
P_SLING_STIFFNESS = 7   # k [N m/rad] (linear sling)
P_LEGS = 8              # 1.0: four-leg sling, 0.0: linear
P_LEG_MOMENT = 9        # ((-m g) r1) r2 [N m^2], as the scalar model groups it
P_LEG_HEIGHT_SQ = 10    # h0^2 [m^2]
P_LEG_TWIST = 11        # 2 r1 r2 [m^2]
P_WIDTH = 12            # tunnel width of the flow [m] (inf: free air)
P_ALPHA_SQ = 13         # (pi / 2h)^2 [1/m^2] (0 in free air)
P_FORCE_CONSTANT = 14   # 4 pi rho alpha^3 [kg/m^6]
P_SCALE = 15            # 1 / (2 pi)
P_ALONG = 16            # m_11 / rho [m^2]
P_ACROSS = 17           # m_22 / rho [m^2]
P_AREA = 18             # S [m^2]
P_CROSS = 19            # (m_11 - m_22) / (2 pi rho) [m^2]
P_STREAM = 20           # U [m/s]
P_MOMENT_CONSTANT = 21  # -2 pi rho [kg/m^3]
P_SPAN = 22             # H [m]
P_RHO = 23              # rho [kg/m^3]
P_MAP = 24              # 1.0: airload map (and U != 0), 0.0: potential flow alone
P_MAP_AREA = 25         # reference area [m^2]
P_MAP_LENGTH = 26       # reference length [m]
P_CONTACT_HALF_WIDTH = 27  # h/2 of the contact test (the config's tunnel) [m]
P_BOX_LENGTH = 28       # L [m]
P_BOX_WIDTH = 29        # w [m]
PARAMETER_COUNT = 30

#: The airload map's columns in the coefficient table: side, yaw moment, drag.
MAP_SIDE, MAP_MOMENT, MAP_DRAG = 0, 1, 2

_FULL_TURN = 2.0 * math.pi
# Plain njit helpers: LLVM inlines them into the loop. (numba's own inline="always" gave
# the same results, compiled 3.5 times slower and ran no faster.)
def _compiled(function: _Function) -> _Function:
    """``numba.njit`` (error_model="numpy": a division by zero gives inf or nan, which the
    stops catch), keeping the function's signature for the type checker."""
    return cast(_Function, numba.njit(function, error_model="numpy", cache=True))


@_compiled
def _spline(column: int, angle: float, breaks: FloatArray, row: int, count: int,
            tables: FloatArray) -> float:
    """The periodic spline of airload_map._PeriodicSpline at a real angle [rad]
    (configuration ``row`` of the padded breaks and tables)."""
    turns = math.floor((angle - breaks[row, 0]) / _FULL_TURN)
    shifted = angle - turns * _FULL_TURN
    # searchsorted(breaks[:count], shifted, side="right") - 1, clipped to the pieces.
    low, high = 0, count
    while low < high:
        middle = (low + high) // 2
        if breaks[row, middle] <= shifted:
            low = middle + 1
        else:
            high = middle
    index = min(max(low - 1, 0), count - 2)
    local = shifted - breaks[row, index]
    value: float = ((tables[row, column, 0, index] * local + tables[row, column, 1, index])
                    * local + tables[row, column, 2, index]) * local \
        + tables[row, column, 3, index]
    return value


def inlined(function: _Function) -> _Function:
    """As _compiled, and inlined by numba itself into every caller (a loop LLVM is to
    vectorize must see no calls)."""
    return cast(_Function, numba.njit(function, error_model="numpy", inline="always",
                                           cache=True))


@inlined
def image_flow(sin_yaw: float, cos_yaw: float, tangent: float, scale: float, along: float,
               across: float, area: float, cross: float, alpha_sq: float, stream: float,
               force_constant: float, moment_constant: float
               ) -> tuple[float, float, float, float]:
    """(lateral force [N/m], yaw moment [N m/m], local u, v [m/s]) of the yawed section's
    dipole and its images (potential_yaw.section_flow), given psi's sin and cos and
    ``tan(pi y / h)``; the P_* constants as arguments."""
    xx = scale * (along * (cos_yaw * cos_yaw) + across * (sin_yaw * sin_yaw) + area)
    xy = cross * sin_yaw * cos_yaw
    yy = scale * (along * (sin_yaw * sin_yaw) + across * (cos_yaw * cos_yaw) + area)
    sec_sq = 1.0 + tangent * tangent
    gain_u = alpha_sq * (1.0 / 3.0 + sec_sq)
    gain_v = alpha_sq * (sec_sq - 1.0 / 3.0)
    a11 = 1.0 - xx * gain_u
    a12 = -xy * gain_v
    a21 = -xy * gain_u
    a22 = 1.0 - yy * gain_v
    rhs_x = xx * stream
    rhs_y = xy * stream
    determinant = a11 * a22 - a12 * a21
    mu_x = (a22 * rhs_x - a12 * rhs_y) / determinant
    mu_y = (a11 * rhs_y - a21 * rhs_x) / determinant
    u = stream + gain_u * mu_x
    v = gain_v * mu_y
    force = force_constant * (1.0 + tangent * tangent) * tangent * (mu_x * mu_x + mu_y * mu_y)
    moment = moment_constant * (u * mu_y - v * mu_x)
    return force, moment, u, v


@_compiled
def _loads(p: FloatArray, i: int, breaks: FloatArray, count: int, tables: FloatArray,
           rate: float, yaw: float, sin_angle: float, cos_angle: float, sin_yaw: float,
           cos_yaw: float) -> tuple[float, float]:
    """(lateral force [N], yaw moment [N m]) of CoupledModel.aero at a state of row ``i``
    of the parameter table ``p``, given sin and cos of theta and psi."""
    offset = p[i, P_LENGTH] * sin_angle
    tangent = math.tan(math.pi * offset / p[i, P_WIDTH])
    force, moment, u, v = image_flow(
        sin_yaw, cos_yaw, tangent, p[i, P_SCALE], p[i, P_ALONG], p[i, P_ACROSS], p[i, P_AREA],
        p[i, P_CROSS], p[i, P_ALPHA_SQ], p[i, P_STREAM], p[i, P_FORCE_CONSTANT],
        p[i, P_MOMENT_CONSTANT])
    span = p[i, P_SPAN]
    if p[i, P_MAP] == 0.0:
        return span * force, span * moment
    swing_velocity = p[i, P_LENGTH] * cos_angle * rate
    wind_u = u
    wind_v = v - swing_velocity
    wind_angle = math.atan(wind_v / wind_u)
    sideslip = yaw - wind_angle
    side = _spline(MAP_SIDE, sideslip, breaks, i, count, tables)
    yaw_moment = _spline(MAP_MOMENT, sideslip, breaks, i, count, tables)
    drag = _spline(MAP_DRAG, sideslip, breaks, i, count, tables)
    dynamic_pressure = 0.5 * p[i, P_RHO] * (wind_u * wind_u + wind_v * wind_v)
    load = dynamic_pressure * p[i, P_MAP_AREA]
    side_force = load * (drag * math.sin(wind_angle) + side * math.cos(wind_angle))
    map_moment = load * p[i, P_MAP_LENGTH] * yaw_moment
    return span * force + side_force, map_moment


@_compiled
def _accelerations(p: FloatArray, i: int, rate: float, yaw: float, yaw_rate: float,
                   sin_angle: float, cos_angle: float, sin_yaw: float, cos_yaw: float,
                   force: float, moment: float) -> tuple[float, float]:
    """(theta'', psi'') of CoupledModel.accelerations [rad/s^2]."""
    gain = p[i, P_INERTIA_GAIN]
    inertia = p[i, P_ROLL_INERTIA] + gain * sin_yaw * sin_yaw
    slope = gain * math.sin(2.0 * yaw)
    roll_moment = (-p[i, P_GRAVITY] * sin_angle - p[i, P_ROLL_DAMPING] * rate
                   + p[i, P_LENGTH] * cos_angle * force - slope * yaw_rate * rate)
    if p[i, P_LEGS] != 0.0:
        height = math.sqrt(p[i, P_LEG_HEIGHT_SQ] - p[i, P_LEG_TWIST] * (1.0 - cos_yaw))
        sling = p[i, P_LEG_MOMENT] * sin_yaw / height
    else:
        sling = -p[i, P_SLING_STIFFNESS] * yaw
    yaw_total = (0.5 * slope * rate * rate + moment + sling - p[i, P_YAW_DAMPING] * yaw_rate)
    return roll_moment / inertia, yaw_total / p[i, P_YAW_INERTIA]


@_compiled
def derivative(p: FloatArray, breaks: FloatArray, count: int, table: FloatArray, angle: float,
               rate: float, yaw: float, yaw_rate: float) -> tuple[float, float, float, float]:
    """d(theta, theta', psi, psi')/dt of one configuration (the continuous equations);
    compiled, callable from Python (a fast right-hand side for solve_ivp). The arguments
    are one row of run_yaw_batch's: ``p`` of shape (PARAMETER_COUNT,), ``breaks`` (k,),
    ``table`` (3, 4, k - 1)."""
    sin_angle, cos_angle = math.sin(angle), math.cos(angle)
    sin_yaw, cos_yaw = math.sin(yaw), math.cos(yaw)
    rows, row_breaks = p.reshape(1, p.size), breaks.reshape(1, breaks.size)
    row_table = table.reshape(1, *table.shape)
    force, moment = _loads(rows, 0, row_breaks, count, row_table, rate, yaw, sin_angle,
                           cos_angle, sin_yaw, cos_yaw)
    roll, yaw_acc = _accelerations(rows, 0, rate, yaw, yaw_rate, sin_angle, cos_angle, sin_yaw,
                                   cos_yaw, force, moment)
    return rate, roll, yaw_rate, yaw_acc


def _run_chunk(staged: bool, steps: int, dt: float, parameters: FloatArray, breaks: FloatArray,
               counts: IntArray, tables: FloatArray, state: FloatArray, status: IntArray,
               stop_step: IntArray, max_abs_swing: FloatArray, max_yaw_change: FloatArray,
               history: FloatArray) -> None:
    """Advance each configuration of a chunk ``steps`` steps, in place (yaw_batch_run).

    Steps outside, configurations inside: each RK4 stage is one loop over the chunk's
    configurations, whose iterations are independent, so the processor overlaps one
    configuration's libm calls and divisions with the next one's (a single
    configuration is one long chain of dependent calls). The sin and cos of a step's
    end state serve both its contact test and the next step's first stage.
    """
    n = state.shape[0]
    keep = history.shape[1] > 0
    half = 0.5 * dt
    sixth = dt / 6.0
    x = np.ascontiguousarray(state.T)        # (theta, theta', psi, psi') of each configuration
    trig = np.empty((4, n))                  # sin theta, cos theta, sin psi, cos psi of x
    previous = np.empty((4, n))              # the last stage's d(state)/dt
    sums = np.empty((4, n))                  # k1 + 2 k2 + 2 k3 + k4, as it builds up
    held = np.empty((2, n))                  # the step's loads (held over it: Scheme.HELD)
    running = np.ones(n, dtype=np.bool_)
    start_yaw = x[2].copy()
    largest_swing = np.abs(x[0])
    largest_turn = np.zeros(n)
    code = np.full(n, STATUS_OK, dtype=np.int64)
    last = np.full(n, steps, dtype=np.int64)
    for i in range(n):
        trig[0, i], trig[1, i] = math.sin(x[0, i]), math.cos(x[0, i])
        trig[2, i], trig[3, i] = math.sin(x[2, i]), math.cos(x[2, i])
    active = n
    for index in range(steps):
        if active == 0:
            break
        for i in range(n):
            if not running[i]:
                continue
            rate, yaw, yaw_rate = x[1, i], x[2, i], x[3, i]
            force, moment = _loads(parameters, i, breaks, counts[i], tables, rate, yaw,
                                   trig[0, i], trig[1, i], trig[2, i], trig[3, i])
            roll, yaw_acc = _accelerations(parameters, i, rate, yaw, yaw_rate, trig[0, i],
                                           trig[1, i], trig[2, i], trig[3, i], force, moment)
            held[0, i], held[1, i] = force, moment
            previous[0, i], previous[1, i] = rate, roll
            previous[2, i], previous[3, i] = yaw_rate, yaw_acc
            sums[0, i], sums[1, i], sums[2, i], sums[3, i] = rate, roll, yaw_rate, yaw_acc
        for stage in range(3):
            h = dt if stage == 2 else half
            weight = 1.0 if stage == 2 else 2.0
            for i in range(n):
                if not running[i]:
                    continue
                angle = x[0, i] + h * previous[0, i]
                rate = x[1, i] + h * previous[1, i]
                yaw = x[2, i] + h * previous[2, i]
                yaw_rate = x[3, i] + h * previous[3, i]
                sin_angle, cos_angle = math.sin(angle), math.cos(angle)
                sin_yaw, cos_yaw = math.sin(yaw), math.cos(yaw)
                force, moment = held[0, i], held[1, i]
                if staged:
                    force, moment = _loads(parameters, i, breaks, counts[i], tables, rate,
                                           yaw, sin_angle, cos_angle, sin_yaw, cos_yaw)
                roll, yaw_acc = _accelerations(parameters, i, rate, yaw, yaw_rate, sin_angle,
                                               cos_angle, sin_yaw, cos_yaw, force, moment)
                previous[0, i], previous[1, i] = rate, roll
                previous[2, i], previous[3, i] = yaw_rate, yaw_acc
                sums[0, i] = sums[0, i] + weight * rate
                sums[1, i] = sums[1, i] + weight * roll
                sums[2, i] = sums[2, i] + weight * yaw_rate
                sums[3, i] = sums[3, i] + weight * yaw_acc
        for i in range(n):
            if not running[i]:
                continue
            n0 = x[0, i] + sixth * sums[0, i]
            n1 = x[1, i] + sixth * sums[1, i]
            n2 = x[2, i] + sixth * sums[2, i]
            n3 = x[3, i] + sixth * sums[3, i]
            if not (math.isfinite(n0) and math.isfinite(n1) and math.isfinite(n2)
                    and math.isfinite(n3)):
                code[i], last[i], running[i] = STATUS_BLEW_UP, index, False
                active -= 1
                continue
            x[0, i], x[1, i], x[2, i], x[3, i] = n0, n1, n2, n3
            largest_swing[i] = max(largest_swing[i], abs(n0))
            largest_turn[i] = max(largest_turn[i], abs(n2 - start_yaw[i]))
            if keep:
                history[0, index + 1, i] = n0
                history[1, index + 1, i] = n1
                history[2, index + 1, i] = n2
                history[3, index + 1, i] = n3
            sin_angle, sin_yaw, cos_yaw = math.sin(n0), math.sin(n2), math.cos(n2)
            trig[0, i], trig[1, i], trig[2, i], trig[3, i] = (sin_angle, math.cos(n0), sin_yaw,
                                                              cos_yaw)
            extent = 0.5 * (parameters[i, P_BOX_LENGTH] * abs(sin_yaw)
                            + parameters[i, P_BOX_WIDTH] * abs(cos_yaw))
            if abs(parameters[i, P_LENGTH] * sin_angle) \
                    >= parameters[i, P_CONTACT_HALF_WIDTH] - extent:
                code[i], last[i], running[i] = STATUS_WALL_CONTACT, index + 1, False
                active -= 1
    for i in range(n):
        if keep:
            for later in range(last[i] + 1, steps + 1):
                history[0, later, i] = x[0, i]
                history[1, later, i] = x[1, i]
                history[2, later, i] = x[2, i]
                history[3, later, i] = x[3, i]
        state[i, 0], state[i, 1], state[i, 2], state[i, 3] = x[0, i], x[1, i], x[2, i], x[3, i]
        status[i] = code[i]
        stop_step[i] = last[i]
        max_abs_swing[i] = largest_swing[i]
        max_yaw_change[i] = largest_turn[i]


# nogil: the chunks run in threads.
compiled_chunk = cast(Callable[..., None],
                       numba.njit(_run_chunk, nogil=True, error_model="numpy",
                                  cache=True))
