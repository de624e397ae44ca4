"""Roll, pitch and yaw of the slung box: Lagrange's equations of a rigid body on a sling.

Generalized coordinates q = (phi, theta, psi): the sling's roll about +x, its pitch about
the rolled y axis (trailing downstream) and the box's twist about the sling axis (a
Hooke's joint at the pivot, a swivel or a sling spring at the box). ``T = 1/2 q'^T M q'``
with the exact rigid-body mass matrix M(theta, psi) (gyroscopic and product-of-inertia
terms kept), ``V = m g l (1 - cos theta cos phi) + V_sling(psi) + V_walls``; forces at
the centre enter as ``Q = F . dr/dq``. Every method is complex-safe (complex step).
Derivation: docs/physics.md, "Roll, pitch and yaw".
"""
from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from typing import Any, NamedTuple

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.parameters import PitchConfig
from slung_sim.physics.spatial.walls import StripWalls, make_spatial_walls
from slung_sim.physics.walls.spatial import SpatialWallModel
from slung_sim.physics.yaw.dynamics import CoupledModel, YawConfig


def _sin(x: Any) -> Any:
    return math.sin(x) if isinstance(x, float) else cmath.sin(x)


def _cos(x: Any) -> Any:
    return math.cos(x) if isinstance(x, float) else cmath.cos(x)


def _sqrt(x: Any) -> Any:
    return math.sqrt(x) if isinstance(x, float) else cmath.sqrt(x)


def _abs(x: Any) -> Any:
    """|x| continued analytically from the real axis (complex-step safe away from 0)."""
    return x if x.real >= 0.0 else -x


class SpatialState(NamedTuple):
    """(phi [rad], phi' [rad/s], theta [rad], theta' [rad/s], psi [rad], psi' [rad/s])."""

    swing_angle_rad: complex
    swing_rate_rad_s: complex
    pitch_angle_rad: complex
    pitch_rate_rad_s: complex
    yaw_angle_rad: complex
    yaw_rate_rad_s: complex


class SpatialLoads(NamedTuple):
    """Airloads at one state, forces at the box centre.

    ``lateral_force_n`` (+y) = walls + drag's y part + the map's side force;
    ``vertical_force_n`` (+z) = walls + drag's z part; ``drag_force_n`` (+x) = drag
    (and the map's side force) along the stream; ``yaw_moment_n_m`` the generalized force
    on psi (the walls', or the airload map's); ``potential_j`` the walls' V [J];
    ``airload_side_force_n`` the map's part of the lateral force (0 without a map).
    """

    lateral_force_n: complex
    vertical_force_n: complex
    drag_force_n: complex
    yaw_moment_n_m: complex
    blockage_velocity_ratio: complex = 0.0
    airload_side_force_n: complex = 0.0
    potential_j: complex = 0.0


class SpatialModel:
    """The equations of motion of roll, pitch and yaw (docs/physics.md).

    Parameters
    ----------
    config : ExperimentConfig
        Box, sling, tunnel, flow. An explicit ``inertia_about_pivot_kg_m2`` I_P replaces
        the roll-axis inertia about the pivot at yaw 0: the box's centroidal tensor is
        ``diag(I_P - m l^2, I_P - m l^2 + m (L^2 - w^2)/12, I_z)`` (body x along the
        length), so that at theta = 0 the kinetic energy is CoupledModel's exactly.
    yaw : YawConfig
        The yaw (locked: psi = 0 held as a constraint).
    pitch : PitchConfig
        The pitch (its drag coefficient and damper; the model itself is always 3-D).
    walls : SpatialWallModel or None
        None: :func:`~slung_sim.physics.spatial.walls.make_spatial_walls`.
    """

    def __init__(self, config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                 walls: SpatialWallModel | None = None) -> None:
        if config.forcing != "none":
            raise SlungSimError(f"forcing={config.forcing!r} with pitch free: the yaw "
                                f"stand-ins are for the planar model; use forcing: none")
        self.config, self.yaw, self.pitch = config, yaw, pitch
        self.coupled = CoupledModel(config, yaw)
        self.walls = walls if walls is not None else make_spatial_walls(config, yaw)
        self.length_m = self.coupled.length_m
        self.mass_kg = float(config.mass_kg)
        self.weight_n = self.coupled.weight_n
        self.gravity_moment_n_m = self.coupled.gravity_moment_n_m
        self.point_inertia_kg_m2 = self.mass_kg * self.length_m ** 2
        # Centroidal tensor diag(A, B, C), body x along the length L.
        self.inertia_a = self.coupled.roll_inertia_kg_m2 - self.point_inertia_kg_m2
        self.inertia_gain = self.coupled.roll_inertia_yaw_gain_kg_m2
        self.inertia_b = self.inertia_a + self.inertia_gain
        self.inertia_c = self.coupled.yaw_inertia_kg_m2
        self.roll_damping = self.coupled.roll_damping
        self.pitch_damping = float(pitch.pitch_damping_n_m_s_per_rad)
        self.yaw_damping = float(yaw.yaw_damping_n_m_s_per_rad)
        self.yaw_locked = yaw.locked
        self.stream_m_s = float(config.freestream_speed_m_s)
        self.rho = float(config.air_density_kg_m3)
        self.drag_coefficient = float(pitch.drag_coefficient)
        self.airload_map = yaw.airload_map

    # -- geometry ------------------------------------------------------------------------
    def centre(self, state: SpatialState) -> tuple[Any, Any, Any]:
        """``r = l (sin theta, cos theta sin phi, -cos theta cos phi)`` [m]."""
        phi, theta, ell = state.swing_angle_rad, state.pitch_angle_rad, self.length_m
        return (ell * _sin(theta), ell * _cos(theta) * _sin(phi),
                -ell * _cos(theta) * _cos(phi))

    def centre_velocity(self, state: SpatialState) -> tuple[Any, Any, Any]:
        """dr/dt [m/s]."""
        phi, p, theta, t = state[:4]
        sp, cp, st, ct, ell = _sin(phi), _cos(phi), _sin(theta), _cos(theta), self.length_m
        return (ell * ct * t, ell * (ct * cp * p - st * sp * t),
                ell * (ct * sp * p + st * cp * t))

    def lateral_offset_m(self, state: SpatialState) -> Any:
        """``c = l cos(theta) sin(phi)`` [m]."""
        return self.length_m * _cos(state.pitch_angle_rad) * _sin(state.swing_angle_rad)

    def rise_m(self, state: SpatialState) -> Any:
        """``l (1 - cos(theta) cos(phi))`` [m]."""
        return self.length_m * (1.0 - _cos(state.pitch_angle_rad)
                                * _cos(state.swing_angle_rad))

    def contact_margin_m(self, state: SpatialState) -> float:
        """The wall model's smallest box-to-wall distance at a (real) state [m]."""
        return float(self.walls.contact_margin_m(
            float(self.lateral_offset_m(state).real), float(self.rise_m(state).real),
            float(state.yaw_angle_rad.real)))

    def initial_state(self) -> SpatialState:
        """The run's first state, from the three configs."""
        return SpatialState(float(self.config.initial_angle_rad),
                            float(self.config.initial_rate_rad_s),
                            float(self.pitch.initial_pitch_rad),
                            float(self.pitch.initial_pitch_rate_rad_s),
                            float(self.yaw.initial_yaw_rad),
                            float(self.yaw.initial_yaw_rate_rad_s))

    # -- loads -----------------------------------------------------------------------------
    def projected_area_m2(self, yaw_rad: Any) -> Any:
        """``H (w |cos psi| + L |sin psi|)`` [m^2]."""
        c = self.config
        return c.box_height_m * (c.box_width_m * _abs(_cos(yaw_rad))
                                 + c.box_length_m * _abs(_sin(yaw_rad)))

    def loads(self, state: SpatialState) -> SpatialLoads:
        """The walls' loads at (c, rise, psi) plus the drag along the relative wind."""
        psi = state.yaw_angle_rad
        offset = self.lateral_offset_m(state)
        walls = self.walls.loads(offset, self.rise_m(state), psi)
        blockage = walls.blockage_velocity_ratio
        if self.stream_m_s == 0.0:
            # No stream, no wind axes (the swing's own dynamic pressure is not modelled).
            return SpatialLoads(walls.lateral_force_n, walls.vertical_force_n, 0.0,
                                walls.yaw_moment_n_m, blockage, 0.0, walls.potential_j)
        vx, vy, vz = self.centre_velocity(state)
        airload = self.airload_map
        if airload is None:
            wx, wy, wz = self.stream_m_s - vx, -vy, -vz
            speed = _sqrt(wx * wx + wy * wy + wz * wz)
            gain = (0.5 * self.rho * speed * (1.0 + blockage) ** 2 * self.drag_coefficient
                    * self.projected_area_m2(psi))
            return SpatialLoads(walls.lateral_force_n + gain * wy,
                                walls.vertical_force_n + gain * wz, gain * wx,
                                walls.yaw_moment_n_m, blockage, 0.0, walls.potential_j)
        if isinstance(self.walls, StripWalls):
            local_u, local_v = self.walls.local_wind_m_s(offset, psi)
        else:
            local_u, local_v = self.stream_m_s * (1.0 + blockage), 0.0
        wx, wy, wz = local_u - vx, local_v - vy, -vz
        wind_angle = math.atan(wy / wx) if isinstance(wy / wx, float) else cmath.atan(wy / wx)
        coefficients = airload.coefficients(psi - wind_angle)
        square = wx * wx + wy * wy + wz * wz
        load = 0.5 * self.rho * square * airload.reference_area_m2
        along = load * coefficients.drag / _sqrt(square)
        side = load * coefficients.side
        lateral = along * wy + side * _cos(wind_angle)
        return SpatialLoads(walls.lateral_force_n + lateral, walls.vertical_force_n + along * wz,
                            along * wx - side * _sin(wind_angle),
                            load * airload.reference_length_m * coefficients.yaw_moment,
                            blockage, lateral, walls.potential_j)

    def generalized_forces(self, state: SpatialState,
                           loads: SpatialLoads) -> tuple[Any, Any, Any]:
        """(Q_phi, Q_theta, Q_psi): the loads, gravity, the sling and the dampers."""
        phi, p, theta, t, psi, y = state
        sp, cp, st, ct, ell = _sin(phi), _cos(phi), _sin(theta), _cos(theta), self.length_m
        fx, fy, fz = loads.drag_force_n, loads.lateral_force_n, loads.vertical_force_n
        weight = self.gravity_moment_n_m
        q_phi = ell * ct * (fy * cp + fz * sp) - weight * ct * sp - self.roll_damping * p
        q_theta = (ell * (fx * ct - fy * st * sp + fz * st * cp) - weight * st * cp
                   - self.pitch_damping * t)
        q_psi = loads.yaw_moment_n_m + self.coupled.sling_moment_n_m(psi) - self.yaw_damping * y
        return q_phi, q_theta, q_psi

    # -- inertia ---------------------------------------------------------------------------
    def mass_matrix(self, pitch_rad: Any, yaw_rad: Any) -> tuple[Any, Any, Any, Any, Any]:
        """(M_phiphi, M_thetatheta, M_phitheta, M_phipsi, M_psipsi); M_thetapsi = 0."""
        st, ct, s2y = _sin(pitch_rad), _cos(pitch_rad), _sin(2.0 * yaw_rad)
        sy = _sin(yaw_rad)
        base = self.point_inertia_kg_m2 + self.inertia_a
        gain, axial = self.inertia_gain, self.inertia_c
        return (ct * ct * (base + gain * sy * sy) + axial * st * st,
                base + gain * (1.0 - sy * sy), 0.5 * gain * ct * s2y, -axial * st, axial)

    def accelerations(self, state: SpatialState, loads: SpatialLoads) -> tuple[Any, Any, Any]:
        """(phi'', theta'', psi'') [rad/s^2] from Lagrange's equations with these loads."""
        _, p, theta, t, psi, y = state
        st, ct = _sin(theta), _cos(theta)
        sy = _sin(psi)
        s2t, s2y, c2y = 2.0 * st * ct, _sin(2.0 * psi), _cos(2.0 * psi)
        base = self.point_inertia_kg_m2 + self.inertia_a
        gain, axial = self.inertia_gain, self.inertia_c
        # dM/dtheta and dM/dpsi (the nonzero entries).
        d_pp_t = s2t * (axial - base - gain * sy * sy)
        d_pt_t = -0.5 * gain * st * s2y
        d_py_t = -axial * ct
        d_pp_y = ct * ct * gain * s2y
        d_pt_y = gain * ct * c2y
        d_tt_y = -gain * s2y
        dot_pp = d_pp_t * t + d_pp_y * y
        dot_pt = d_pt_t * t + d_pt_y * y
        dot_py = d_py_t * t
        h_phi = dot_pp * p + dot_pt * t + dot_py * y
        h_theta = (dot_pt * p + d_tt_y * y * t
                   - 0.5 * d_pp_t * p * p - d_pt_t * p * t - d_py_t * p * y)
        h_psi = dot_py * p - 0.5 * d_pp_y * p * p - d_pt_y * p * t - 0.5 * d_tt_y * t * t
        q_phi, q_theta, q_psi = self.generalized_forces(state, loads)
        r1, r2, r3 = q_phi - h_phi, q_theta - h_theta, q_psi - h_psi
        m_pt = 0.5 * gain * ct * s2y
        m_tt = base + gain * (1.0 - sy * sy)
        if self.yaw_locked:
            m_pp = ct * ct * (base + gain * sy * sy) + axial * st * st
            det = m_pp * m_tt - m_pt * m_pt
            return (r1 * m_tt - m_pt * r2) / det, (m_pp * r2 - m_pt * r1) / det, 0.0
        # Eliminate psi'': M_phiphi - M_phipsi^2 / C = cos^2 theta (base + gain sin^2 psi).
        reduced = ct * ct * (base + gain * sy * sy)
        r1 = r1 + st * r3
        det = reduced * m_tt - m_pt * m_pt
        phi_acc = (r1 * m_tt - m_pt * r2) / det
        theta_acc = (reduced * r2 - m_pt * r1) / det
        return phi_acc, theta_acc, r3 / axial + st * phi_acc

    def derivative(self, state: SpatialState) -> SpatialState:
        """d(state)/dt with the loads at this state (the continuous equations)."""
        phi_acc, theta_acc, psi_acc = self.accelerations(state, self.loads(state))
        return SpatialState(state.swing_rate_rad_s, phi_acc, state.pitch_rate_rad_s, theta_acc,
                            state.yaw_rate_rad_s, psi_acc)

    # -- invariants ------------------------------------------------------------------------
    def energy_j(self, state: SpatialState) -> Any:
        """T + gravity + sling + the walls' potential [J] (kept with no damping, no drag)."""
        phi, p, theta, t, psi, y = state
        m_pp, m_tt, m_pt, m_py, m_yy = self.mass_matrix(theta, psi)
        if self.yaw_locked:
            m_py = m_yy = 0.0
        kinetic = 0.5 * (m_pp * p * p + m_tt * t * t + m_yy * y * y) + m_pt * p * t \
            + m_py * p * y
        gravity = self.gravity_moment_n_m * (1.0 - _cos(theta) * _cos(phi))
        walls = self.walls.loads(self.lateral_offset_m(state), self.rise_m(state), psi)
        return kinetic + gravity + self.coupled.sling_potential_j(psi) + walls.potential_j

    def vertical_angular_momentum(self, state: SpatialState) -> Any:
        """Angular momentum about the vertical through the pivot [kg m^2/s] (kept with a
        swivel, no air and no damping)."""
        phi, p, theta, t, psi, y = state
        sp, cp, st, ct, sy, cy = (_sin(phi), _cos(phi), _sin(theta), _cos(theta), _sin(psi),
                                  _cos(psi))
        w1, w2, w3 = p * ct, -t, y - p * st
        body = (w1 * cy + w2 * sy, -w1 * sy + w2 * cy, w3)
        point = self.point_inertia_kg_m2
        momentum = ((self.inertia_a + point) * body[0], (self.inertia_b + point) * body[1],
                    self.inertia_c * body[2])
        row = (cp * st * cy + sp * sy, -cp * st * sy + sp * cy, cp * ct)
        return row[0] * momentum[0] + row[1] * momentum[1] + row[2] * momentum[2]


def rk4(state: SpatialState, dt: float,
        derivative: Callable[[SpatialState], SpatialState]) -> SpatialState:
    """Classical RK4, in the arithmetic order of yaw.dynamics._rk4."""
    half = 0.5 * dt
    k1 = derivative(state)
    k2 = derivative(SpatialState(*(x + half * k for x, k in zip(state, k1))))
    k3 = derivative(SpatialState(*(x + half * k for x, k in zip(state, k2))))
    k4 = derivative(SpatialState(*(x + dt * k for x, k in zip(state, k3))))
    return SpatialState(*(x + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                          for x, a, b, c, d in zip(state, k1, k2, k3, k4)))


def held_values(loads: SpatialLoads) -> SpatialLoads:
    """The loads as real floats, as held over a step."""
    return SpatialLoads(*(float(value.real) if isinstance(value, complex) else float(value)
                          for value in loads))


def held_spatial_step(model: SpatialModel, state: SpatialState, dt: float,
                      loads: SpatialLoads) -> SpatialState:
    """One RK4 step with the loads (forces at the centre, yaw moment) held over it."""
    def derivative(s: SpatialState) -> SpatialState:
        phi_acc, theta_acc, psi_acc = model.accelerations(s, loads)
        return SpatialState(s.swing_rate_rad_s, phi_acc, s.pitch_rate_rad_s, theta_acc,
                            s.yaw_rate_rad_s, psi_acc)
    return rk4(state, dt, derivative)
