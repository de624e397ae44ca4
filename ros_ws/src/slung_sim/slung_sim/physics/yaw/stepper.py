"""Free roll and yaw one step at a time, as the ROS graph runs them.

:class:`CoupledStepper` is :class:`~slung_sim.physics.pendulum.integrate.PendulumStepper`'s
counterpart for a free yaw: the simulator node holds it and integrates the loads that
wall_aero computes with :func:`coupled_wall_loads` at the state it published. Both call
the functions ``simulate_coupled(..., Scheme.HELD)`` runs offline, so a lockstep graph
run equals the offline run bit for bit. Derivations: docs/physics.md, "Yaw as a degree
of freedom".
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from slung_sim.physics.pendulum.stepper import FixedStepper, StepOutcome, StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.yaw.dynamics import (
    CoupledModel,
    State,
    YawConfig,
    free_contact_limit_m,
    held_free_step,
    held_loads,
    step_end,
)

#: Complex-step size for dF/dtheta (exact to rounding: no subtraction) [rad].
_COMPLEX_STEP_RAD: float = 1e-20


class CoupledWallLoads(NamedTuple):
    """What wall_aero answers a state with when yaw is free.

    Attributes
    ----------
    lateral_force_n : float
        Images' force plus the airload map's side force, along +y [N].
    stiffness_n_per_m : float
        dF/dy at this state, the swing rate and yaw held [N/m] (latency compensation).
    yaw_moment_n_m : float
        Moment about the sling (z) axis, positive increasing psi [N m].
    airload_side_force_n : float
        The airload map's part of ``lateral_force_n`` (0 with potential flow alone) [N].
    blockage_velocity_ratio : float
        ``(u_local - U) / U`` at the box centre [-].
    image_positions_m : tuple of float
        The nearest image behind each wall (negative wall first) [m]; empty in free air.
    """

    lateral_force_n: float
    stiffness_n_per_m: float
    yaw_moment_n_m: float
    airload_side_force_n: float
    blockage_velocity_ratio: float
    image_positions_m: tuple[float, ...]


def coupled_wall_loads(model: CoupledModel, state: State) -> CoupledWallLoads:
    """The loads held over a free step from ``state`` (those ``simulate_coupled`` holds)."""
    aero = model.aero(state)
    force_n, moment_n_m = held_loads(aero)
    angle = float(np.real(state.swing_angle_rad))
    stepped = model.aero(state._replace(swing_angle_rad=angle + 1j * _COMPLEX_STEP_RAD))
    slope_per_rad = float(np.imag(stepped.lateral_force_n)) / _COMPLEX_STEP_RAD
    stiffness = slope_per_rad / (model.length_m * math.cos(angle))
    width = model.tunnel_width_m
    offset = model.length_m * math.sin(angle)
    images = () if math.isinf(width) else (-width - offset, width - offset)
    return CoupledWallLoads(force_n, stiffness, moment_n_m,
                            float(np.real(aero.airload_side_force_n)),
                            float(np.real(aero.blockage_velocity_ratio)), images)


class CoupledStepper(FixedStepper):
    """Fixed-step RK4 of roll and yaw, loads held over the step.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; ``forcing`` must be ``none`` (free yaw replaces the stand-ins).
    yaw : YawConfig
        A free yaw (``locked=False``).
    """

    def __init__(self, config: ExperimentConfig, yaw: YawConfig) -> None:
        if yaw.locked:
            raise ValueError("CoupledStepper is for a free yaw; a locked one is "
                             "PendulumStepper")
        self.config = config
        self.yaw = yaw
        self.model = CoupledModel(config, yaw)
        self._dt = float(config.dt_s)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state, step 0, status OK."""
        self._step_index = 0
        self._state = State(float(self.config.initial_angle_rad),
                            float(self.config.initial_rate_rad_s),
                            float(self.yaw.initial_yaw_rad),
                            float(self.yaw.initial_yaw_rate_rad_s))
        self._status = StepStatus.OK
        self._message = ""
        self._last: StepOutcome | None = None

    def continued(self, config: ExperimentConfig) -> CoupledStepper:
        """A stepper for ``config`` (a runtime change) that carries on from this state."""
        successor = CoupledStepper(config, self.yaw)
        successor._step_index, successor._state = self._step_index, self._state
        successor._status, successor._message, successor._last = (
            self._status, self._message, self._last)
        return successor

    # -- state -------------------------------------------------------------------------
    @property
    def state(self) -> State:
        """(theta, theta', psi, psi') now."""
        return self._state

    @property
    def swing_angle_rad(self) -> float:
        """theta [rad]."""
        return float(self._state.swing_angle_rad.real)

    @property
    def swing_rate_rad_s(self) -> float:
        """theta' [rad/s]."""
        return float(self._state.swing_rate_rad_s.real)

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
        """Box-centre offset ``y = l sin(theta)`` [m]."""
        return self.model.length_m * math.sin(self.swing_angle_rad)

    # -- stepping ----------------------------------------------------------------------
    def step(self, lateral_force_n: float, stiffness_n_per_m: float = 0.0,
             yaw_moment_n_m: float = 0.0) -> StepOutcome:
        """Advance one RK4 step with the lateral force and yaw moment held.

        ``stiffness_n_per_m`` is accepted for the same call as PendulumStepper's and not
        used (no stand-in reads it). Never raises: a non-finite input or result gives
        ``BLEW_UP``, a corner reaching a wall ``WALL_CONTACT``.
        """
        if self._status is not StepStatus.OK:
            assert self._last is not None, "a stopped stepper keeps its last outcome"
            return self._last
        force, moment = float(lateral_force_n), float(yaw_moment_n_m)
        if not (math.isfinite(force) and math.isfinite(moment)):
            return self._stop(StepStatus.BLEW_UP, force, 0.0,
                              f"non-finite load at step {self._step_index}: lateral_force_n="
                              f"{force!r}, yaw_moment_n_m={moment!r}")
        new = held_free_step(self.model, self._state, self._dt, force, moment)
        finite = all(math.isfinite(value.real) for value in new)
        offset = self.model.length_m * math.sin(new.swing_angle_rad.real) if finite else 0.0
        limit = free_contact_limit_m(self.model, new.yaw_angle_rad.real) if finite else 0.0
        status, message = step_end(new, self._step_index + 1, self._dt, offset, limit)
        if status is StepStatus.BLEW_UP:
            return self._stop(status, force, 0.0, message)
        self._state = new
        self._step_index += 1
        if status is StepStatus.WALL_CONTACT:
            return self._stop(status, force, 0.0, message)
        self._last = StepOutcome(StepStatus.OK, self._step_index, self.time_s,
                                 self.swing_angle_rad, self.swing_rate_rad_s, force, 0.0)
        return self._last
