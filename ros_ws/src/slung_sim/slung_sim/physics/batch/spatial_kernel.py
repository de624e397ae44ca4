"""The compiled loop of :func:`slung_sim.physics.batch.spatial.simulate_spatial_batch`.

It integrates roll, pitch and yaw as :class:`~slung_sim.physics.spatial.dynamics.SpatialModel`
does (Lagrange's equations with the exact mass matrix, drag along the relative wind on
the projected area or an airload map's C_D, the sling, the three dampers) with the
classical RK4 of :func:`~slung_sim.physics.spatial.simulate.simulate_spatial`, in either
of its schemes (loads at every stage, ``Scheme.STAGED``, or held over the step,
``Scheme.HELD``), with the same stops (a non-finite state, or the wall model's contact
margin <= 0), for many configurations at once.

The walls (column ``P_WALLS``):

* ``WALLS_STRIP``: the 2-D strip of :class:`~slung_sim.physics.spatial.walls.StripWalls`
  for ``none``, ``paper``, ``images`` and ``images-N`` (the yawed section's dipole and
  its images in the side walls, :func:`~slung_sim.physics.walls.potential_yaw.section_flow`,
  through :func:`yaw_kernel.image_flow`; free air with ``P_WIDTH`` = inf);
* ``WALLS_CLOSED``: the closed section's compiled law (side walls, floor and ceiling;
  :mod:`slung_sim.physics.walls.closed`), its Chebyshev table padded per configuration.

Every expression is the scalar model's, in its arithmetic order; the constants the
scalar model computes in Python are computed by the caller and passed in, so that the
results differ from the scalar run only in the last bits of the transcendental
functions (numba's libm against numpy's; measured: none, bit for bit on this machine,
tests/physics/test_spatial_batch.py bounds it at 1e-12). Steps run outside and
configurations inside (yaw_kernel's layout); sin and cos of a stage's angles serve both
its loads and its accelerations. Chunks of configurations run in parallel threads (the
loop releases the GIL). Nothing here imports rclpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np

from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch.yaw_kernel import (
    STATUS_BLEW_UP,
    STATUS_OK,
    STATUS_WALL_CONTACT,
    IntArray,
    _spline,
    image_flow,
)

try:  # helper "closed"'s compiled law (walls/closed/section_model.py)
    from slung_sim.physics.walls.closed.section_model import _closed_loads
    CLOSED_AVAILABLE: bool = True
except ImportError:  # pragma: no cover - the closed section not installed
    CLOSED_AVAILABLE = False

    @numba.njit(cache=True, error_model="numpy")
    def _closed_loads(y0, z0, yaw, xx, yy, reach_y, reach_z, width,  # type: ignore[no-untyped-def]
                      height_tunnel, height, finite_height, along, across, stream, rho):
        nan = math.nan
        return nan, nan, nan, nan, nan, nan, nan

_Function = TypeVar("_Function", bound=Callable[..., Any])

#: Wall codes of column P_WALLS.
WALLS_STRIP: float = 0.0
WALLS_CLOSED: float = 1.0

# Columns of the per-configuration parameter table (filled by batch/spatial.py).
P_LENGTH = 0             # l [m]
P_GRAVITY = 1            # m g l [N m]
P_POINT_INERTIA = 2      # m l^2 [kg m^2]
P_INERTIA_A = 3          # A = I_P - m l^2 [kg m^2]
P_INERTIA_GAIN = 4       # m (L^2 - w^2)/12 [kg m^2]
P_INERTIA_C = 5          # C = I_z [kg m^2]
P_ROLL_DAMPING = 6       # [N m s/rad]
P_PITCH_DAMPING = 7      # [N m s/rad]
P_YAW_DAMPING = 8        # [N m s/rad]
P_YAW_LOCKED = 9         # 1.0: psi held at 0
P_SLING_STIFFNESS = 10   # k [N m/rad]
P_LEGS = 11              # 1.0: four-leg sling
P_LEG_MOMENT = 12        # ((-m g) r1) r2 [N m^2]
P_LEG_HEIGHT_SQ = 13     # h0^2 [m^2]
P_LEG_TWIST = 14         # 2 r1 r2 [m^2]
P_STREAM = 15            # U [m/s]
P_RHO = 16               # rho [kg/m^3]
P_DRAG_COEFFICIENT = 17  # C_D [-]
P_BOX_LENGTH = 18        # L [m]
P_BOX_WIDTH = 19         # w [m]
P_BOX_HEIGHT = 20        # H [m]
P_WALLS = 21             # WALLS_STRIP or WALLS_CLOSED
P_WIDTH = 22             # the flow's (and the contact's) tunnel width [m]; inf: free air
P_ALPHA_SQ = 23          # (pi / 2 W)^2 [1/m^2] (0 in free air)
P_FORCE_CONSTANT = 24    # 4 pi rho alpha^3 [kg/m^6]
P_SCALE = 25             # 1 / (2 pi)
P_ALONG = 26             # m_11 / rho [m^2] (strip section; closed: the body's)
P_ACROSS = 27            # m_22 / rho [m^2]
P_AREA = 28              # S [m^2]
P_CROSS = 29             # (m_11 - m_22) / (2 pi rho) [m^2]
P_MOMENT_CONSTANT = 30   # -2 pi rho [kg/m^3]
P_SPAN = 31              # H [m] (the strip's span)
P_MAP = 32               # 1.0: airload map (and U != 0)
P_MAP_AREA = 33          # reference area [m^2]
P_MAP_LENGTH = 34        # reference length [m]
P_TUNNEL_HEIGHT = 35     # closed: h [m] (inf: side walls only)
P_REST_HEIGHT = 36       # closed: z_rest above mid-height [m]
P_REACH_Y = 37           # closed: the table's lateral reach [m]
P_REACH_Z = 38           # closed: the table's vertical reach [m]
P_KERNEL_HEIGHT = 39     # closed: the table's height_for_kernel [m]
P_FINITE_HEIGHT = 40     # closed: 1.0 with floor and ceiling
P_BODY_HEIGHT = 41       # closed: the table's body height H [m]
PARAMETER_COUNT = 42

#: The airload map's columns in the coefficient table (as yaw_kernel's).
MAP_SIDE, MAP_MOMENT, MAP_DRAG = 0, 1, 2


def _compiled(function: _Function) -> _Function:
    """``numba.njit`` (error_model="numpy": a division by zero gives inf or nan, which the
    stops catch), keeping the function's signature for the type checker."""
    return cast(_Function, numba.njit(function, error_model="numpy", cache=True))


@_compiled
def contact_margin(p: FloatArray, i: int, offset: float, rise: float, yaw: float) -> float:
    """The wall model's smallest box-to-wall distance [m] (StripWalls', ClosedSection's)."""
    width: float = p[i, P_WIDTH]
    if math.isinf(width):
        return math.inf
    half_span: float = 0.5 * (p[i, P_BOX_LENGTH] * abs(math.sin(yaw))
                              + p[i, P_BOX_WIDTH] * abs(math.cos(yaw)))
    if p[i, P_WALLS] != WALLS_CLOSED:
        return 0.5 * width - half_span - abs(offset)
    lateral = 0.5 * width - abs(offset) - half_span
    height: float = p[i, P_TUNNEL_HEIGHT]
    if math.isinf(height):
        return lateral
    vertical: float = 0.5 * height - abs(p[i, P_REST_HEIGHT] + rise) - 0.5 * p[i, P_BOX_HEIGHT]
    return min(lateral, vertical)


@_compiled
def loads_at(p: FloatArray, i: int, breaks: FloatArray, count: int, tables: FloatArray,
             closed_xx: FloatArray, closed_yy: FloatArray, sp: float, cp: float, st: float,
             ct: float, sy: float, cy: float, p_rate: float, t_rate: float, psi: float
             ) -> tuple[float, float, float, float]:
    """(F_x drag, F_y lateral, F_z vertical [N], yaw moment [N m]) of SpatialModel.loads,
    given sin and cos of phi, theta and psi, for row ``i`` of the tables (``p`` (n,
    PARAMETER_COUNT), ``breaks`` (n, k), ``tables`` (n, 3, 4, k - 1), ``closed_xx`` and
    ``closed_yy`` (n, J, K)). Whole tables and a row index: no array views in the loop."""
    ell = p[i, P_LENGTH]
    offset = ell * ct * sp
    rise = ell * (1.0 - ct * cp)
    stream = p[i, P_STREAM]
    if p[i, P_WALLS] == WALLS_CLOSED:
        _, _, lateral, vertical, moment, _, blockage = _closed_loads(
            offset, p[i, P_REST_HEIGHT] + rise, psi, closed_xx[i], closed_yy[i],
            p[i, P_REACH_Y], p[i, P_REACH_Z], p[i, P_WIDTH], p[i, P_KERNEL_HEIGHT],
            p[i, P_BODY_HEIGHT], p[i, P_FINITE_HEIGHT] != 0.0, p[i, P_ALONG], p[i, P_ACROSS],
            stream, p[i, P_RHO])
        local_u, local_v = stream * (1.0 + blockage), 0.0
    elif stream == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    else:
        tangent = 0.0
        if not math.isinf(p[i, P_WIDTH]):
            tangent = math.tan(math.pi * offset / p[i, P_WIDTH])
        force, flow_moment, local_u, local_v = image_flow(
            sy, cy, tangent, p[i, P_SCALE], p[i, P_ALONG], p[i, P_ACROSS], p[i, P_AREA],
            p[i, P_CROSS], p[i, P_ALPHA_SQ], stream, p[i, P_FORCE_CONSTANT],
            p[i, P_MOMENT_CONSTANT])
        span = p[i, P_SPAN]
        lateral, vertical, moment = span * force, 0.0, span * flow_moment
        blockage = (local_u - stream) / stream
    if stream == 0.0:
        return 0.0, lateral, vertical, moment
    vx = ell * ct * t_rate
    vy = ell * (ct * cp * p_rate - st * sp * t_rate)
    vz = ell * (ct * sp * p_rate + st * cp * t_rate)
    if p[i, P_MAP] == 0.0:
        wx, wy, wz = stream - vx, -vy, -vz
        speed = math.sqrt(wx * wx + wy * wy + wz * wz)
        area = p[i, P_BOX_HEIGHT] * (p[i, P_BOX_WIDTH] * abs(cy) + p[i, P_BOX_LENGTH] * abs(sy))
        grown = 1.0 + blockage
        gain = 0.5 * p[i, P_RHO] * speed * (grown * grown) * p[i, P_DRAG_COEFFICIENT] * area
        return gain * wx, lateral + gain * wy, vertical + gain * wz, moment
    wx, wy, wz = local_u - vx, local_v - vy, -vz
    wind_angle = math.atan(wy / wx)
    sideslip = psi - wind_angle
    side_c = _spline(MAP_SIDE, sideslip, breaks, i, count, tables)
    moment_c = _spline(MAP_MOMENT, sideslip, breaks, i, count, tables)
    drag_c = _spline(MAP_DRAG, sideslip, breaks, i, count, tables)
    square = wx * wx + wy * wy + wz * wz
    load = 0.5 * p[i, P_RHO] * square * p[i, P_MAP_AREA]
    along = load * drag_c / math.sqrt(square)
    side = load * side_c
    side_force = along * wy + side * math.cos(wind_angle)
    return (along * wx - side * math.sin(wind_angle), lateral + side_force,
            vertical + along * wz, load * p[i, P_MAP_LENGTH] * moment_c)


@_compiled
def _rows(p: FloatArray, breaks: FloatArray, table: FloatArray, xx: FloatArray,
          yy: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """One configuration's arrays as one-row tables."""
    return (p.reshape(1, p.size), breaks.reshape(1, breaks.size),
            table.reshape(1, table.shape[0], table.shape[1], table.shape[2]),
            xx.reshape(1, xx.shape[0], xx.shape[1]), yy.reshape(1, yy.shape[0], yy.shape[1]))


@_compiled
def loads(p: FloatArray, breaks: FloatArray, count: int, table: FloatArray, xx: FloatArray,
          yy: FloatArray, phi: float, p_rate: float, theta: float, t_rate: float, psi: float
          ) -> tuple[float, float, float, float]:
    """:func:`loads_at` at a state of one configuration (SpatialModel.loads): ``p``
    (PARAMETER_COUNT,), ``breaks`` (k,), ``table`` (3, 4, k - 1), ``xx``, ``yy`` (J, K)."""
    rows = _rows(p, breaks, table, xx, yy)
    return loads_at(rows[0], 0, rows[1], count, rows[2], rows[3], rows[4], math.sin(phi),
                    math.cos(phi), math.sin(theta), math.cos(theta), math.sin(psi),
                    math.cos(psi), p_rate, t_rate, psi)


@_compiled
def accelerations_at(p: FloatArray, i: int, sp: float, cp: float, st: float, ct: float, sy: float,
                     cy: float, p_rate: float, t_rate: float, psi: float, y_rate: float,
                     fx: float, fy: float, fz: float, moment: float
                     ) -> tuple[float, float, float]:
    """(phi'', theta'', psi'') of SpatialModel.accelerations [rad/s^2] with these loads,
    given sin and cos of phi, theta and psi."""
    s2t, s2y, c2y = 2.0 * st * ct, math.sin(2.0 * psi), math.cos(2.0 * psi)
    base = p[i, P_POINT_INERTIA] + p[i, P_INERTIA_A]
    gain, axial = p[i, P_INERTIA_GAIN], p[i, P_INERTIA_C]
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
    ell, weight = p[i, P_LENGTH], p[i, P_GRAVITY]
    q_phi = ell * ct * (fy * cp + fz * sp) - weight * ct * sp - p[i, P_ROLL_DAMPING] * p_rate
    q_theta = (ell * (fx * ct - fy * st * sp + fz * st * cp) - weight * st * cp
               - p[i, P_PITCH_DAMPING] * t_rate)
    if p[i, P_LEGS] != 0.0:
        height = math.sqrt(p[i, P_LEG_HEIGHT_SQ] - p[i, P_LEG_TWIST] * (1.0 - cy))
        sling = p[i, P_LEG_MOMENT] * sy / height
    else:
        sling = -p[i, P_SLING_STIFFNESS] * psi
    q_psi = moment + sling - p[i, P_YAW_DAMPING] * y_rate
    r1, r2, r3 = q_phi - h_phi, q_theta - h_theta, q_psi - h_psi
    m_pt = 0.5 * gain * ct * s2y
    m_tt = base + gain * (1.0 - sy * sy)
    if p[i, P_YAW_LOCKED] != 0.0:
        m_pp = ct * ct * (base + gain * sy * sy) + axial * st * st
        det = m_pp * m_tt - m_pt * m_pt
        return (r1 * m_tt - m_pt * r2) / det, (m_pp * r2 - m_pt * r1) / det, 0.0
    reduced = ct * ct * (base + gain * sy * sy)
    r1 = r1 + st * r3
    det = reduced * m_tt - m_pt * m_pt
    phi_acc = (r1 * m_tt - m_pt * r2) / det
    theta_acc = (reduced * r2 - m_pt * r1) / det
    return phi_acc, theta_acc, r3 / axial + st * phi_acc


@_compiled
def accelerations(p: FloatArray, phi: float, p_rate: float, theta: float, t_rate: float,
                  psi: float, y_rate: float, fx: float, fy: float, fz: float,
                  moment: float) -> tuple[float, float, float]:
    """:func:`accelerations_at` at a state (SpatialModel.accelerations) [rad/s^2]."""
    return accelerations_at(p.reshape(1, p.size), 0, math.sin(phi), math.cos(phi),
                            math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi),
                            p_rate, t_rate, psi, y_rate, fx, fy, fz, moment)


@_compiled
def derivative(p: FloatArray, breaks: FloatArray, count: int, table: FloatArray,
               xx: FloatArray, yy: FloatArray, phi: float, p_rate: float, theta: float,
               t_rate: float, psi: float, y_rate: float
               ) -> tuple[float, float, float, float, float, float]:
    """d(state)/dt of one configuration (SpatialModel.derivative); compiled and callable
    from Python (a fast right-hand side for solve_ivp)."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    sy, cy = math.sin(psi), math.cos(psi)
    rows = _rows(p, breaks, table, xx, yy)
    fx, fy, fz, moment = loads_at(rows[0], 0, rows[1], count, rows[2], rows[3], rows[4], sp,
                                  cp, st, ct, sy, cy, p_rate, t_rate, psi)
    a, b, c = accelerations_at(rows[0], 0, sp, cp, st, ct, sy, cy, p_rate, t_rate, psi, y_rate,
                               fx, fy, fz, moment)
    return p_rate, a, t_rate, b, y_rate, c


@_compiled
def _stage(load: bool, p: FloatArray, breaks: FloatArray, counts: IntArray, tables: FloatArray,
           closed_xx: FloatArray, closed_yy: FloatArray, s: FloatArray, i: int,
           held: FloatArray, out: FloatArray) -> None:
    """d(s[:, i])/dt into ``out[:, i]``: the loads at the state when ``load`` (and kept in
    ``held[:, i]``), else ``held[:, i]`` (F_x, F_y, F_z, N)."""
    phi, theta, psi = s[0, i], s[2, i], s[4, i]
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    sy, cy = math.sin(psi), math.cos(psi)
    if load:
        fx, fy, fz, moment = loads_at(p, i, breaks, counts[i], tables, closed_xx, closed_yy,
                                      sp, cp, st, ct, sy, cy, s[1, i], s[3, i], psi)
        held[0, i], held[1, i], held[2, i], held[3, i] = fx, fy, fz, moment
    else:
        fx, fy, fz, moment = held[0, i], held[1, i], held[2, i], held[3, i]
    a, b, c = accelerations_at(p, i, sp, cp, st, ct, sy, cy, s[1, i], s[3, i], psi, s[5, i],
                               fx, fy, fz, moment)
    out[0, i], out[1, i], out[2, i] = s[1, i], a, s[3, i]
    out[3, i], out[4, i], out[5, i] = b, s[5, i], c


def _run_chunk(staged: bool, steps: int, dt: float, parameters: FloatArray, breaks: FloatArray,
               counts: IntArray, tables: FloatArray, closed_xx: FloatArray,
               closed_yy: FloatArray, state: FloatArray, status: IntArray, stop_step: IntArray,
               extremes: FloatArray, history: FloatArray) -> None:
    """Advance each configuration of a chunk ``steps`` RK4 steps of ``dt``, in place.

    ``state`` (n, 6) holds (phi, phi', theta, theta', psi, psi') and on return the last
    state reached (a touching state is kept, a non-finite one is not); ``extremes``
    (n, 4) gets max |phi|, max |theta|, max |psi - psi_0| and max |c|; ``history``
    (6, steps + 1 or 0, n) every step's state (rows after a stop repeat the last one).

    Steps outside, configurations inside: each RK4 stage is one loop over the chunk's
    configurations, whose iterations are independent, so that the processor overlaps
    one configuration's libm calls with the next one's (yaw_kernel's layout).
    """
    n = state.shape[0]
    keep = history.shape[1] > 0
    half = 0.5 * dt
    sixth = dt / 6.0
    x = np.ascontiguousarray(state.T)
    y = np.empty((6, n))
    k = np.empty((6, n))
    sums = np.empty((6, n))
    held = np.zeros((4, n))
    running = np.ones(n, dtype=np.bool_)
    code = np.full(n, STATUS_OK, dtype=np.int64)
    last = np.full(n, steps, dtype=np.int64)
    start_yaw = x[4].copy()
    largest = np.zeros((4, n))
    for i in range(n):
        largest[0, i], largest[1, i] = abs(x[0, i]), abs(x[2, i])
        largest[3, i] = abs(parameters[i, P_LENGTH] * math.cos(x[2, i]) * math.sin(x[0, i]))
    active = n
    for index in range(steps):
        if active == 0:
            break
        for i in range(n):
            if running[i]:
                # The step's loads: the first stage's, held over the step (HELD).
                _stage(True, parameters, breaks, counts, tables, closed_xx, closed_yy, x, i,
                       held, k)
                for j in range(6):
                    sums[j, i] = k[j, i]
        for stage in range(3):
            h = dt if stage == 2 else half
            weight = 1.0 if stage == 2 else 2.0
            for i in range(n):
                if not running[i]:
                    continue
                for j in range(6):
                    y[j, i] = x[j, i] + h * k[j, i]
                _stage(staged, parameters, breaks, counts, tables, closed_xx, closed_yy, y, i,
                       held, k)
                for j in range(6):
                    sums[j, i] = sums[j, i] + weight * k[j, i]
        for i in range(n):
            if not running[i]:
                continue
            finite = True
            for j in range(6):
                y[j, i] = x[j, i] + sixth * sums[j, i]
                if not math.isfinite(y[j, i]):
                    finite = False
            if not finite:
                code[i], last[i], running[i] = STATUS_BLEW_UP, index, False
                active -= 1
                continue
            for j in range(6):
                x[j, i] = y[j, i]
            if keep:
                for j in range(6):
                    history[j, index + 1, i] = x[j, i]
            ct = math.cos(x[2, i])
            offset = parameters[i, P_LENGTH] * ct * math.sin(x[0, i])
            rise = parameters[i, P_LENGTH] * (1.0 - ct * math.cos(x[0, i]))
            largest[0, i] = max(largest[0, i], abs(x[0, i]))
            largest[1, i] = max(largest[1, i], abs(x[2, i]))
            largest[2, i] = max(largest[2, i], abs(x[4, i] - start_yaw[i]))
            largest[3, i] = max(largest[3, i], abs(offset))
            if contact_margin(parameters, i, offset, rise, x[4, i]) <= 0.0:
                code[i], last[i], running[i] = STATUS_WALL_CONTACT, index + 1, False
                active -= 1
    for i in range(n):
        if keep:
            for later in range(last[i] + 1, steps + 1):
                for j in range(6):
                    history[j, later, i] = x[j, i]
        for j in range(6):
            state[i, j] = x[j, i]
        status[i], stop_step[i] = code[i], last[i]
        for j in range(4):
            extremes[i, j] = largest[j, i]


# nogil: the chunks run in threads.
compiled_chunk = cast(Callable[..., None],
                      numba.njit(_run_chunk, nogil=True, error_model="numpy", cache=True))
