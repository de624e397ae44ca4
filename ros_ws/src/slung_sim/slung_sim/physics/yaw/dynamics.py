"""Roll and yaw of the slung box: state (theta, theta', psi, psi'), equations, energy, runs.

psi is the box's yaw about the sling axis, 0 with the length along the stream. The yaw
parameters live in :class:`YawConfig` beside the ExperimentConfig; the aerodynamics are
:mod:`potential_yaw` (default) or a measured :mod:`airload_map`. With ``locked=True``
the model is the existing pendulum, step for step and bit for bit. Derivations:
docs/physics.md, "Yaw as a degree of freedom".
"""
from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, cast

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.pendulum.integrate import StepStatus, resolve_forcing
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.walls.closed import ClosedSection, make_closed_section
from slung_sim.physics.walls.models import make_wall_model
from slung_sim.physics.walls.potential_yaw import (
    SectionShape,
    section_added_mass,
    section_flow,
)
from slung_sim.physics.walls.section.table import SectionTable, box_table_spec, cached_table
from slung_sim.physics.yaw.airload_map import AirloadMap


class FourLegSling(NamedTuple):
    """Four legs from points at ``top_radius_m`` about the sling axis to the box's corners.

    Attributes
    ----------
    top_radius_m : float
        Radius of the legs' upper ends about the sling axis [m]; 0 = one apex (no stiffness).
    bottom_radius_m : float
        Radius of the lower ends (the top-face corners: ``sqrt(L^2 + w^2)/2``) [m].
    vertical_height_m : float
        Height of the upper ends above the lower ones, untwisted [m].
    """

    top_radius_m: float
    bottom_radius_m: float
    vertical_height_m: float

    def twisted_height_m(self, yaw_rad: complex) -> complex:
        """``sqrt(h0^2 - 2 r1 r2 (1 - cos psi))``: legs of fixed length, twisted by psi [m]."""
        return cast(complex, np.sqrt(
            self.vertical_height_m ** 2
            - 2.0 * self.top_radius_m * self.bottom_radius_m * (1.0 - np.cos(yaw_rad))))

    def small_angle_stiffness_n_m_per_rad(self, weight_n: float) -> float:
        """``m g r1 r2 / h0`` [N m/rad]."""
        return weight_n * self.top_radius_m * self.bottom_radius_m / self.vertical_height_m


def box_yaw_inertia_kg_m2(config: ExperimentConfig) -> float:
    """``m (L^2 + w^2) / 12``, the uniform box about its vertical axis [kg m^2]."""
    return config.mass_kg * (config.box_length_m ** 2 + config.box_width_m ** 2) / 12.0


def _non_negative(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0.0:
        raise SlungSimError(f"{name}={value!r} must be a finite number >= 0")
    return float(value)


@dataclass(frozen=True)
class YawConfig:
    """The yaw degree of freedom's parameters (beside an ExperimentConfig).

    Attributes
    ----------
    locked : bool
        True: psi stays 0 and the model is the existing pendulum exactly.
    yaw_inertia_kg_m2 : float
        I_z about the sling axis [kg m^2]; 0 = the uniform box's ``m (L^2 + w^2)/12``.
    sling_yaw_stiffness_n_m_per_rad : float
        Linear sling spring [N m/rad]; 0 with no four-leg sling = a rigid link on a swivel.
    yaw_damping_n_m_s_per_rad : float
        Linear yaw damper [N m s/rad].
    four_leg_sling : FourLegSling or None
        Exact twisted-legs restoring moment instead of the linear spring.
    section : str
        ``rectangle`` (tabulated added mass) or ``ellipse`` (exact).
    initial_yaw_rad, initial_yaw_rate_rad_s : float
        psi and psi' at t = 0 [rad], [rad/s].
    airload_map : AirloadMap or None
        Measured quasi-steady loads replacing the free-air potential moment.
    """

    locked: bool = False
    yaw_inertia_kg_m2: float = 0.0
    sling_yaw_stiffness_n_m_per_rad: float = 0.0
    yaw_damping_n_m_s_per_rad: float = 0.0
    four_leg_sling: FourLegSling | None = None
    section: str = "rectangle"
    initial_yaw_rad: float = 0.0
    initial_yaw_rate_rad_s: float = 0.0
    airload_map: AirloadMap | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        _non_negative("yaw_inertia_kg_m2", self.yaw_inertia_kg_m2)
        _non_negative("sling_yaw_stiffness_n_m_per_rad", self.sling_yaw_stiffness_n_m_per_rad)
        _non_negative("yaw_damping_n_m_s_per_rad", self.yaw_damping_n_m_s_per_rad)
        SectionShape.parse(self.section)
        for name in ("initial_yaw_rad", "initial_yaw_rate_rad_s"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise SlungSimError(f"{name}={value!r} must be finite")
        legs = self.four_leg_sling
        if legs is not None:
            _non_negative("four_leg_sling.top_radius_m", legs.top_radius_m)
            if not (legs.bottom_radius_m > 0.0 and legs.vertical_height_m > 0.0):
                raise SlungSimError(f"four_leg_sling={legs!r}: bottom_radius_m and "
                                    f"vertical_height_m must be > 0")
            if self.sling_yaw_stiffness_n_m_per_rad > 0.0:
                raise SlungSimError("give sling_yaw_stiffness_n_m_per_rad or four_leg_sling, "
                                    "not both: the four legs are the stiffness")
        if self.locked and (self.initial_yaw_rad != 0.0 or self.initial_yaw_rate_rad_s != 0.0
                            or self.airload_map is not None):
            raise SlungSimError("locked yaw is the existing model (psi = 0, no airload map): "
                                f"initial_yaw_rad={self.initial_yaw_rad!r}, "
                                f"initial_yaw_rate_rad_s={self.initial_yaw_rate_rad_s!r}")


class AeroLoads(NamedTuple):
    """Airloads at one state: lateral force [N] at the box centre, yaw moment [N m],
    the potential-flow potential [J] (0 reference: centred, narrow side windward, in
    this stream), the blockage ratio [-] and the airload map's part of the lateral
    force [N] (0 with potential flow alone)."""

    lateral_force_n: complex
    yaw_moment_n_m: complex
    potential_j: complex
    blockage_velocity_ratio: complex
    airload_side_force_n: complex = 0.0


class State(NamedTuple):
    """(theta [rad], theta' [rad/s], psi [rad], psi' [rad/s])."""

    swing_angle_rad: complex
    swing_rate_rad_s: complex
    yaw_angle_rad: complex
    yaw_rate_rad_s: complex


class CoupledModel:
    """The equations of motion of roll and yaw (see docs/physics.md).

    Parameters
    ----------
    config : ExperimentConfig
        Box, sling, tunnel, flow. ``wall_model: none`` is free air; ``section`` the
        rectangular section's exact potential flow between the walls (its table, which
        replaces ``yaw.section``'s added-mass dipole); ``closed`` the 3-D box in the
        closed section (walls/closed: side walls, floor and ceiling; at its rest height,
        since the rise and the vertical force belong to a free pitch, physics/spatial);
        any other wall model means the point dipole's exact image series here (the
        paper's face formula has no yaw).
    yaw : YawConfig
        The yaw degree of freedom.
    """

    def __init__(self, config: ExperimentConfig, yaw: YawConfig) -> None:
        self.config = config
        self.yaw = yaw
        pendulum = config.pendulum
        self.length_m = float(pendulum.centre_distance_m)
        self.weight_n = float(config.mass_kg * config.gravity_m_s2)
        self.gravity_moment_n_m = float(pendulum.mass_kg * pendulum.gravity_m_s2
                                        * pendulum.centre_distance_m)
        self.roll_damping = float(pendulum.damping_n_m_s_per_rad)
        self.roll_inertia_kg_m2 = float(pendulum.inertia_about_pivot_kg_m2)
        self.inverse_roll_inertia = 1.0 / self.roll_inertia_kg_m2
        # Swing inertia grows with yaw: I_P(psi) = I_P + m (L^2 - w^2)/12 sin^2 psi.
        self.roll_inertia_yaw_gain_kg_m2 = config.mass_kg * (
            config.box_length_m ** 2 - config.box_width_m ** 2) / 12.0
        self.yaw_inertia_kg_m2 = yaw.yaw_inertia_kg_m2 or box_yaw_inertia_kg_m2(config)
        self.tunnel_width_m = math.inf if config.wall_model == "none" \
            else float(config.tunnel_width_m)
        self.added_mass = section_added_mass(SectionShape.parse(yaw.section),
                                             config.box_length_m, config.box_width_m)
        self.span_m = float(config.box_height_m)
        self.stream_m_s = float(config.freestream_speed_m_s)
        self.rho = float(config.air_density_kg_m3)
        self.section_table: SectionTable | None = None
        self.closed_section: ClosedSection | None = None
        self._reference_potential: complex
        if config.wall_model == "closed":
            self.closed_section = make_closed_section(config, yaw)
            self._reference_potential = 0j
        elif config.wall_model == "section":
            if yaw.airload_map is not None:
                raise SlungSimError("wall_model: section with an airload map is not supported: "
                                    "the section table has no local cross-flow; use images")
            self.section_table = cached_table(box_table_spec(
                config.box_length_m, config.box_width_m, config.tunnel_width_m))
            # V = -pi rho U^2 H G(c, psi): the loads' scale [N/m].
            self._pressure_span = math.pi * self.rho * self.stream_m_s ** 2 * self.span_m
            self._reference_potential = -self._pressure_span \
                * self.section_table.evaluate(0.0, 0.0).dipole_per_stream_m2
        else:
            reference = section_flow(self.added_mass, 0.0, 0.0, self.tunnel_width_m,
                                     self.stream_m_s, self.rho)
            self._reference_potential = self.span_m * reference.potential_j_per_m

    # -- pieces --------------------------------------------------------------------------
    def roll_inertia(self, yaw_rad: complex) -> tuple[complex, complex]:
        """(I_P(psi), dI_P/dpsi) [kg m^2]."""
        sine = np.sin(yaw_rad)
        gain = self.roll_inertia_yaw_gain_kg_m2
        return self.roll_inertia_kg_m2 + gain * sine * sine, gain * np.sin(2.0 * yaw_rad)

    def sling_moment_n_m(self, yaw_rad: complex) -> complex:
        """Restoring moment of the sling about its axis, ``-dV_sling/dpsi`` [N m]."""
        legs = self.yaw.four_leg_sling
        if legs is not None:
            return cast(complex, -self.weight_n * legs.top_radius_m * legs.bottom_radius_m
                        * np.sin(yaw_rad) / legs.twisted_height_m(yaw_rad))
        return -self.yaw.sling_yaw_stiffness_n_m_per_rad * yaw_rad

    def sling_potential_j(self, yaw_rad: complex) -> complex:
        """V_sling(psi) [J], 0 at psi = 0."""
        legs = self.yaw.four_leg_sling
        if legs is not None:
            return self.weight_n * (legs.vertical_height_m - legs.twisted_height_m(yaw_rad))
        return 0.5 * self.yaw.sling_yaw_stiffness_n_m_per_rad * yaw_rad * yaw_rad

    def yaw_stiffness_n_m_per_rad(self) -> float:
        """The sling's small-angle yaw stiffness [N m/rad]."""
        legs = self.yaw.four_leg_sling
        if legs is not None:
            return legs.small_angle_stiffness_n_m_per_rad(self.weight_n)
        return self.yaw.sling_yaw_stiffness_n_m_per_rad

    def aero(self, state: State) -> AeroLoads:
        """Airloads at a state: potential flow, or the map plus the walls' image force."""
        offset = self.length_m * np.sin(state.swing_angle_rad)
        if self.section_table is not None:
            return self._section_aero(offset, state.yaw_angle_rad)
        if self.closed_section is not None:
            if self.yaw.airload_map is not None:
                raise SlungSimError("wall_model: closed with an airload map needs pitch_mode "
                                    "free (the 3-D model); with pitch locked use images")
            closed = self.closed_section.loads(offset, 0.0, state.yaw_angle_rad)
            return AeroLoads(closed.lateral_force_n, closed.yaw_moment_n_m, closed.potential_j,
                             closed.blockage_velocity_ratio)
        flow = section_flow(self.added_mass, state.yaw_angle_rad, offset, self.tunnel_width_m,
                            self.stream_m_s, self.rho)
        span = self.span_m
        potential = span * flow.potential_j_per_m - self._reference_potential
        airload = self.yaw.airload_map
        # With no stream the map has no wind axes; the swing's own dynamic pressure
        # would be second order in the swing speed.
        if airload is None or self.stream_m_s == 0.0:
            return AeroLoads(span * flow.force_y_n_per_m, span * flow.moment_n_m_per_m,
                             potential, flow.blockage_velocity_ratio)
        # Quasi-steady map: the relative wind is the local (blocked) flow minus the swing.
        swing_velocity = self.length_m * np.cos(state.swing_angle_rad) * state.swing_rate_rad_s
        wind_u, wind_v = flow.local_u_m_s, flow.local_v_m_s - swing_velocity
        wind_angle = np.arctan(wind_v / wind_u)
        coefficients = airload.coefficients(state.yaw_angle_rad - wind_angle)
        dynamic_pressure = 0.5 * self.rho * (wind_u * wind_u + wind_v * wind_v)
        load = dynamic_pressure * airload.reference_area_m2
        side = load * (coefficients.drag * np.sin(wind_angle)
                       + coefficients.side * np.cos(wind_angle))
        moment = load * airload.reference_length_m * coefficients.yaw_moment
        return AeroLoads(span * flow.force_y_n_per_m + side, moment, potential,
                         flow.blockage_velocity_ratio, side)

    def _section_aero(self, offset_m: complex, yaw_rad: complex) -> AeroLoads:
        """The section table's loads: F = -dV/dc, N = -dV/dpsi, V = -pi rho U^2 H G."""
        assert self.section_table is not None
        g, slope_c, slope_psi, _, blockage = self.section_table.evaluate_complex(
            offset_m, yaw_rad)
        scale = self._pressure_span
        return AeroLoads(scale * slope_c, scale * slope_psi,
                         -scale * g - self._reference_potential, blockage)

    def accelerations(self, state: State, lateral_force_n: complex,
                      yaw_moment_n_m: complex) -> tuple[complex, complex]:
        """(theta'', psi'') [rad/s^2] from Lagrange's equations with the given loads."""
        angle, rate, yaw_angle, yaw_rate = state
        inertia, inertia_slope = self.roll_inertia(yaw_angle)
        roll_moment = (-self.gravity_moment_n_m * np.sin(angle) - self.roll_damping * rate
                       + self.length_m * np.cos(angle) * lateral_force_n
                       - inertia_slope * yaw_rate * rate)
        yaw_total = (0.5 * inertia_slope * rate * rate + yaw_moment_n_m
                     + self.sling_moment_n_m(yaw_angle)
                     - self.yaw.yaw_damping_n_m_s_per_rad * yaw_rate)
        return roll_moment / inertia, yaw_total / self.yaw_inertia_kg_m2

    def derivative(self, state: State) -> State:
        """d(state)/dt with the airloads at this state (the continuous equations)."""
        loads = self.aero(state)
        roll, yaw = self.accelerations(state, loads.lateral_force_n, loads.yaw_moment_n_m)
        return State(state.swing_rate_rad_s, roll, state.yaw_rate_rad_s, yaw)

    def energy_j(self, state: State) -> complex:
        """Kinetic + gravity + sling + potential-flow energy [J] (conserved without
        damping or map)."""
        angle, rate, yaw_angle, yaw_rate = state
        inertia, _ = self.roll_inertia(yaw_angle)
        return cast(complex, 0.5 * inertia * rate * rate
                    + 0.5 * self.yaw_inertia_kg_m2 * yaw_rate * yaw_rate
                    + self.gravity_moment_n_m * (1.0 - np.cos(angle))
                    + self.sling_potential_j(yaw_angle) + self.aero(state).potential_j)

    def half_extent_m(self, yaw_rad: float) -> float:
        """Half the box's extent toward a wall at yaw psi [m]."""
        c = self.config
        return 0.5 * (c.box_length_m * abs(math.sin(yaw_rad))
                      + c.box_width_m * abs(math.cos(yaw_rad)))


class Scheme(enum.Enum):
    """HELD: loads from the step's start, held over it (the nodes' scheme);
    STAGED: loads at every RK4 stage (classical RK4 of the continuous equations)."""

    HELD = "held"
    STAGED = "staged"


class CoupledTrajectory(NamedTuple):
    """One coupled run, every step; loads are NaN at a stopped run's last state."""

    time_s: np.ndarray
    swing_angle_rad: np.ndarray
    swing_rate_rad_s: np.ndarray
    yaw_angle_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray
    lateral_force_n: np.ndarray
    yaw_moment_n_m: np.ndarray
    status: StepStatus
    message: str


def _rk4(state: State, dt: float, derivative: Callable[[State], State]) -> State:
    """Classical RK4, in the arithmetic order of PendulumStepper.step."""
    half = 0.5 * dt
    k1 = derivative(state)
    k2 = derivative(State(*(x + half * k for x, k in zip(state, k1))))
    k3 = derivative(State(*(x + half * k for x, k in zip(state, k2))))
    k4 = derivative(State(*(x + dt * k for x, k in zip(state, k3))))
    return State(*(x + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                   for x, a, b, c, d in zip(state, k1, k2, k3, k4)))


def held_free_step(model: CoupledModel, state: State, dt: float, lateral_force_n: float,
                   yaw_moment_n_m: float) -> State:
    """One RK4 step of free roll and yaw with the loads held over it (the nodes' scheme)."""
    def derivative(s: State) -> State:
        roll, yaw_acc = model.accelerations(s, lateral_force_n, yaw_moment_n_m)
        return State(s.swing_rate_rad_s, roll, s.yaw_rate_rad_s, yaw_acc)
    return _rk4(state, dt, derivative)


def held_loads(aero: AeroLoads) -> tuple[float, float]:
    """(lateral force [N], yaw moment [N m]) of a state's airloads, as held over a step."""
    return float(np.real(aero.lateral_force_n)), float(np.real(aero.yaw_moment_n_m))


def free_loads(model: CoupledModel, state: State) -> tuple[float, float]:
    """(lateral force [N], yaw moment [N m]) at a state, as held over a free step."""
    return held_loads(model.aero(state))


def free_contact_limit_m(model: CoupledModel, yaw_rad: float) -> float:
    """The largest |offset| of the box centre before a corner reaches a wall at yaw psi [m]."""
    return 0.5 * float(model.config.tunnel_width_m) - model.half_extent_m(yaw_rad)


def step_end(new: State, steps_taken: int, dt: float, offset_m: float,
             limit_m: float) -> tuple[StepStatus, str]:
    """How a step that reached ``new`` ends: OK, BLEW_UP (not finite) or WALL_CONTACT."""
    if not all(math.isfinite(value.real) and value.imag == 0.0 for value in new):
        return (StepStatus.BLEW_UP,
                f"the state became non-finite at step {steps_taken}: the run blew up")
    if abs(offset_m) >= limit_m:
        return StepStatus.WALL_CONTACT, f"wall contact at t = {steps_taken * dt:.6g} s"
    return StepStatus.OK, ""


def simulate_coupled(config: ExperimentConfig, yaw: YawConfig,
                     scheme: Scheme = Scheme.STAGED) -> CoupledTrajectory:
    """Run roll and yaw for ``config.step_count`` steps of ``dt_s``.

    Locked yaw runs the existing pendulum (its wall model, its yaw stand-in, forces held
    over the step) and equals :func:`slung_sim.physics.pendulum.integrate.simulate` bit for bit.
    Free yaw needs ``forcing: none`` (yaw itself replaces the stand-ins).

    Returns
    -------
    CoupledTrajectory
        A wall contact (a box corner reaching a wall) or a non-finite state ends it early.
    """
    model = CoupledModel(config, yaw)
    dt = float(config.dt_s)
    count = config.step_count + 1
    columns = np.full((6, count), np.nan)
    state = State(float(config.initial_angle_rad), float(config.initial_rate_rad_s),
                  float(yaw.initial_yaw_rad), float(yaw.initial_yaw_rate_rad_s))
    if yaw.locked:
        walls = make_wall_model(config.wall_model, config)
        forcing = resolve_forcing(config)
        length, gravity = model.length_m, model.gravity_moment_n_m
        damping, inverse = model.roll_damping, model.inverse_roll_inertia

        def loads(s: State, step: int) -> tuple[float, float]:
            angle, rate = s.swing_angle_rad.real, s.swing_rate_rad_s.real
            result = walls.evaluate(angle)
            stand_in = forcing.force_n(step * dt, result.stiffness_n_per_m,
                                       length * math.cos(angle) * rate)
            return result.lateral_force_n + stand_in, 0.0

        def held(force: float) -> Callable[[State], State]:
            def derivative(s: State) -> State:
                angle, rate = s.swing_angle_rad.real, s.swing_rate_rad_s.real
                return State(rate, (-gravity * math.sin(angle) - damping * rate
                                    + length * math.cos(angle) * force) * inverse, 0.0, 0.0)
            return derivative
        max_offset = float(config.max_lateral_offset_m)
    else:
        if config.forcing != "none":
            raise SlungSimError(f"forcing={config.forcing!r} with free yaw: the yaw stand-ins "
                                f"are for a locked yaw; use forcing: none")

        def loads(s: State, step: int) -> tuple[float, float]:
            return free_loads(model, s)

        def staged(s: State) -> State:
            return State(*(float(np.real(value)) for value in model.derivative(s)))
    status, message, last = StepStatus.OK, "", 0
    columns[:4, 0] = state
    for index in range(config.step_count):
        force, moment = loads(state, index)
        columns[4, index], columns[5, index] = force, moment
        if yaw.locked:
            new = _rk4(state, dt, held(force))
        elif scheme is Scheme.HELD:
            new = held_free_step(model, state, dt, force, moment)
        else:
            new = _rk4(state, dt, staged)
        finite = all(math.isfinite(value.real) for value in new)
        offset = model.length_m * math.sin(new.swing_angle_rad.real) if finite else 0.0
        limit = (max_offset if yaw.locked else
                 free_contact_limit_m(model, new.yaw_angle_rad.real) if finite else 0.0)
        status, message = step_end(new, index + 1, dt, offset, limit)
        if status is StepStatus.BLEW_UP:
            break
        state = new
        last = index + 1
        columns[:4, last] = state
        if status is StepStatus.WALL_CONTACT:
            break
    if status is StepStatus.OK:
        columns[4, last], columns[5, last] = loads(state, last)
    n = last + 1
    return CoupledTrajectory(np.arange(n) * dt, columns[0, :n], columns[1, :n], columns[2, :n],
                             columns[3, :n], columns[4, :n], columns[5, :n], status, message)
