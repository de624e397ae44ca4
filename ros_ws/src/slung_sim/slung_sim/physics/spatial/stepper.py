"""Roll, pitch and yaw one step at a time, as the ROS graph runs them.

:class:`SpatialStepper` is :class:`~slung_sim.physics.yaw.stepper.CoupledStepper`'s
counterpart with pitch free: the simulator holds it and integrates the loads wall_aero
computes with :func:`spatial_wall_loads` at the state it published. Both call the
functions ``simulate_spatial(..., Scheme.HELD)`` runs offline, so a lockstep graph run
equals the offline run bit for bit.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from slung_sim.physics.pendulum.stepper import FixedStepper, StepOutcome, StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.dynamics import (
    SpatialLoads,
    SpatialModel,
    SpatialState,
    held_spatial_step,
    held_values,
)
from slung_sim.physics.spatial.parameters import PitchConfig
from slung_sim.physics.spatial.simulate import spatial_step_end
from slung_sim.physics.spatial.walls import StripWalls
from slung_sim.physics.yaw.dynamics import YawConfig

#: Complex-step size for dF/dphi (exact to rounding: no subtraction) [rad].
_COMPLEX_STEP_RAD: float = 1e-20


class SpatialHeldLoads(NamedTuple):
    """What wall_aero answers a state with when pitch is free (real floats).

    Attributes
    ----------
    lateral_force_n, vertical_force_n, drag_force_n : float
        Forces at the box centre along +y, +z, +x [N] (walls, drag, airload map).
    stiffness_n_per_m : float
        dF_y/dc at this state, pitch, yaw and rates held [N/m].
    yaw_moment_n_m : float
        Generalized force on psi [N m].
    pitch_moment_n_m : float
        Q_theta of these loads (no gravity, no damper) [N m].
    airload_side_force_n : float
        The airload map's part of the lateral force [N].
    blockage_velocity_ratio : float
        ``(u_local - U) / U`` at the box [-].
    image_positions_m : tuple of float
        The nearest image behind each side wall (negative first) [m]; empty in free air
        and for the closed section.
    """

    lateral_force_n: float
    stiffness_n_per_m: float
    vertical_force_n: float
    drag_force_n: float
    yaw_moment_n_m: float
    pitch_moment_n_m: float
    airload_side_force_n: float
    blockage_velocity_ratio: float
    image_positions_m: tuple[float, ...]

    def held(self) -> SpatialLoads:
        """The loads a step holds."""
        return SpatialLoads(self.lateral_force_n, self.vertical_force_n, self.drag_force_n,
                            self.yaw_moment_n_m, self.blockage_velocity_ratio,
                            self.airload_side_force_n)


def pitch_moment_n_m(model: SpatialModel, state: SpatialState, loads: SpatialLoads) -> float:
    """``Q_theta = l (F_x cos theta - F_y sin theta sin phi + F_z sin theta cos phi)`` [N m]."""
    phi, theta = float(state.swing_angle_rad.real), float(state.pitch_angle_rad.real)
    st, ct = math.sin(theta), math.cos(theta)
    return float(model.length_m * (loads.drag_force_n * ct
                                   - loads.lateral_force_n * st * math.sin(phi)
                                   + loads.vertical_force_n * st * math.cos(phi)).real)


def spatial_wall_loads(model: SpatialModel, state: SpatialState) -> SpatialHeldLoads:
    """The loads held over a step from ``state`` (those ``simulate_spatial(HELD)`` holds)."""
    loads = held_values(model.loads(state))
    phi, theta = float(state.swing_angle_rad.real), float(state.pitch_angle_rad.real)
    stepped = model.loads(state._replace(swing_angle_rad=complex(phi, _COMPLEX_STEP_RAD)))
    slope = complex(stepped.lateral_force_n).imag / _COMPLEX_STEP_RAD
    stiffness = slope / (model.length_m * math.cos(theta) * math.cos(phi))
    images: tuple[float, ...] = ()
    walls = model.walls
    if isinstance(walls, StripWalls) and not math.isinf(walls.tunnel_width_m):
        offset = float(model.lateral_offset_m(state).real)
        width = walls.tunnel_width_m
        images = (-width - offset, width - offset)
    real = [complex(value).real for value in loads]
    return SpatialHeldLoads(real[0], stiffness, real[1], real[2], real[3],
                            pitch_moment_n_m(model, state, loads), real[5], real[4], images)


class SpatialStepper(FixedStepper):
    """Fixed-step RK4 of roll, pitch and yaw, the loads held over the step.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; ``forcing`` must be ``none``.
    yaw : YawConfig
        Free or locked yaw.
    pitch : PitchConfig
        A free pitch (a locked one is CoupledStepper's or PendulumStepper's).
    """

    def __init__(self, config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig) -> None:
        if pitch.locked:
            raise ValueError("SpatialStepper is for a free pitch; a locked one is "
                             "CoupledStepper (yaw free) or PendulumStepper (yaw locked)")
        self.config, self.yaw, self.pitch = config, yaw, pitch
        self.model = SpatialModel(config, yaw, pitch)
        self._dt = float(config.dt_s)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state, step 0, status OK."""
        self._step_index = 0
        self._state = self.model.initial_state()
        self._status = StepStatus.OK
        self._message = ""
        self._last: StepOutcome | None = None

    def continued(self, config: ExperimentConfig) -> SpatialStepper:
        """A stepper for ``config`` (a runtime change) that carries on from this state."""
        successor = SpatialStepper(config, self.yaw, self.pitch)
        successor._step_index, successor._state = self._step_index, self._state
        successor._status, successor._message, successor._last = (
            self._status, self._message, self._last)
        return successor

    # -- state -------------------------------------------------------------------------
    @property
    def state(self) -> SpatialState:
        """(phi, phi', theta, theta', psi, psi') now."""
        return self._state

    @property
    def swing_angle_rad(self) -> float:
        """phi [rad]."""
        return float(self._state.swing_angle_rad.real)

    @property
    def swing_rate_rad_s(self) -> float:
        """phi' [rad/s]."""
        return float(self._state.swing_rate_rad_s.real)

    @property
    def pitch_angle_rad(self) -> float:
        """theta [rad]."""
        return float(self._state.pitch_angle_rad.real)

    @property
    def pitch_rate_rad_s(self) -> float:
        """theta' [rad/s]."""
        return float(self._state.pitch_rate_rad_s.real)

    @property
    def yaw_angle_rad(self) -> float:
        """psi [rad]."""
        return float(self._state.yaw_angle_rad.real)

    @property
    def yaw_rate_rad_s(self) -> float:
        """psi' [rad/s]."""
        return float(self._state.yaw_rate_rad_s.real)

    @property
    def lateral_offset_m(self) -> float:
        """Box-centre offset ``c = l cos(theta) sin(phi)`` [m]."""
        return float(self.model.lateral_offset_m(self._state).real)

    # -- stepping ----------------------------------------------------------------------
    def step(self, lateral_force_n: float, vertical_force_n: float = 0.0,
             drag_force_n: float = 0.0, yaw_moment_n_m: float = 0.0,
             stiffness_n_per_m: float = 0.0) -> StepOutcome:
        """Advance one RK4 step with the forces at the centre and the yaw moment held.

        ``stiffness_n_per_m`` is accepted and not used. Never raises: a non-finite input
        or result gives ``BLEW_UP``, the wall model's contact margin <= 0 ``WALL_CONTACT``.
        """
        if self._status is not StepStatus.OK:
            assert self._last is not None, "a stopped stepper keeps its last outcome"
            return self._last
        values = (float(lateral_force_n), float(vertical_force_n), float(drag_force_n),
                  float(yaw_moment_n_m))
        force = values[0]
        if not all(math.isfinite(value) for value in values):
            return self._stop(StepStatus.BLEW_UP, force, 0.0,
                              f"non-finite load at step {self._step_index}: lateral_force_n="
                              f"{values[0]!r}, vertical_force_n={values[1]!r}, drag_force_n="
                              f"{values[2]!r}, yaw_moment_n_m={values[3]!r}")
        new = held_spatial_step(self.model, self._state, self._dt, SpatialLoads(*values))
        status, message = spatial_step_end(new, self._step_index + 1, self._dt, self.model)
        if status is StepStatus.BLEW_UP:
            return self._stop(status, force, 0.0, message)
        self._state = new
        self._step_index += 1
        if status is StepStatus.WALL_CONTACT:
            return self._stop(status, force, 0.0, message)
        self._last = StepOutcome(StepStatus.OK, self._step_index, self.time_s,
                                 self.swing_angle_rad, self.swing_rate_rad_s, force, 0.0)
        return self._last


