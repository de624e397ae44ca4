"""Integration: the RK4 stepper the simulator node uses, and the batch stepper for sweeps.

:class:`PendulumStepper` advances the equation of motion of :mod:`slung_sim.physics.pendulum.load`
by one classical RK4 step with the forces held over the step. :func:`simulate` is that
stepper in a loop fed by the wall model, so a lockstep node graph that passes the
float64 values through messages reproduces it bit for bit. Many configurations at once:
:func:`slung_sim.physics.batch.pendulum.simulate_batch`.
:func:`resolve_forcing` is where a config's yaw stand-in is made, including the free
swing a sine at ``forcing_frequency_rad_s = 0`` needs. The scheme, its stops and the
first-order wall coupling: docs/physics.md, "Integration".
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.pendulum.forcing import YawForcing, make_forcing

# StepStatus and StepOutcome are part of this module's interface (simulate returns them).
from slung_sim.physics.pendulum.stepper import FixedStepper
from slung_sim.physics.pendulum.stepper import StepOutcome as StepOutcome
from slung_sim.physics.pendulum.stepper import StepStatus as StepStatus
from slung_sim.physics.walls.base import WallModel
from slung_sim.physics.walls.models import make_wall_model

if TYPE_CHECKING:
    from slung_sim.physics.presets import ExperimentConfig


@functools.lru_cache(maxsize=256)
def _free_swing_frequency_cached(free: ExperimentConfig) -> float:
    # analysis pulls in scipy.optimize, which only this run needs, not the node's stepper.
    from slung_sim.physics.analysis import dominant_frequency_rad_s

    trajectory = simulate(free)
    if not trajectory.ok:
        raise SlungSimError(f"the free swing used to find forcing_frequency_rad_s ended with "
                            f"{trajectory.status.label}: {trajectory.message}")
    frequency = dominant_frequency_rad_s(trajectory.time_s, trajectory.swing_angle_rad)
    if not math.isfinite(frequency):
        raise SlungSimError("forcing_frequency_rad_s=0 asks for the free swing's frequency, "
                            "but the free swing has too few cycles in duration_s="
                            f"{free.duration_s!r} to find it")
    return frequency


def free_swing_frequency_rad_s(config: ExperimentConfig) -> float:
    """Dominant frequency [rad/s] of the free swing (Case 1) from the config's start.

    The run is the config with no walls, no forcing and no damping, over its own
    ``duration_s`` and ``dt_s``; the result is cached per configuration.

    Raises
    ------
    SlungSimError
        If that run stops early or has too few cycles to find a frequency.
    """
    free = config.replace(wall_model="none", forcing="none", damping_n_m_s_per_rad=0.0)
    return _free_swing_frequency_cached(free)


def resolve_forcing(config: ExperimentConfig) -> YawForcing:
    """The config's yaw stand-in, a sine's frequency 0 replaced by the free swing's.

    Only a sine with ``forcing_frequency_rad_s = 0`` runs anything (the free swing, by
    :func:`free_swing_frequency_rad_s`, cached); other configs are read as they are.
    """
    wants_free_swing = config.forcing == "sine" and config.forcing_frequency_rad_s == 0.0
    return make_forcing(config, free_swing_frequency_rad_s(config) if wants_free_swing
                        else None)


class PendulumStepper(FixedStepper):
    """Fixed-step RK4 for the compound pendulum, forces held over the step.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment.
    forcing : YawForcing, optional
        An already resolved yaw stand-in; by default :func:`resolve_forcing` (which runs
        the free swing when a sine's ``forcing_frequency_rad_s`` is 0, once per config).
    """

    def __init__(self, config: ExperimentConfig, forcing: YawForcing | None = None) -> None:
        self.config = config
        self.forcing = forcing if forcing is not None else resolve_forcing(config)
        pendulum = config.pendulum
        self._length = float(pendulum.centre_distance_m)
        self._gravity_moment = float(pendulum.mass_kg * pendulum.gravity_m_s2
                                     * pendulum.centre_distance_m)
        self._damping = float(pendulum.damping_n_m_s_per_rad)
        self._inverse_inertia = 1.0 / float(pendulum.inertia_about_pivot_kg_m2)
        self._dt = float(config.dt_s)
        self._max_offset = float(config.max_lateral_offset_m)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state, step 0, status OK."""
        self._step_index = 0
        self._angle = float(self.config.initial_angle_rad)
        self._rate = float(self.config.initial_rate_rad_s)
        self._status = StepStatus.OK
        self._message = ""
        self._last: StepOutcome | None = None

    def continued(self, config: ExperimentConfig,
                  forcing: YawForcing | None = None) -> PendulumStepper:
        """A stepper for ``config`` that carries on from this one's state.

        For runtime parameter changes (forcing, damping, duration): the new stepper has
        the new config's forcing and damper, and this one's step index, angle, rate and
        status, so a run goes on from where it was.
        """
        successor = PendulumStepper(config, forcing)
        successor._step_index = self._step_index
        successor._angle, successor._rate = self._angle, self._rate
        successor._status, successor._message, successor._last = (
            self._status, self._message, self._last)
        return successor

    # -- state -------------------------------------------------------------------------
    @property
    def swing_angle_rad(self) -> float:
        """theta [rad]."""
        return self._angle

    @property
    def swing_rate_rad_s(self) -> float:
        """theta' [rad/s]."""
        return self._rate

    @property
    def yaw_angle_rad(self) -> float:
        """psi: 0, the yaw is locked here (free yaw: ``coupled_stepper``) [rad]."""
        return 0.0

    @property
    def yaw_rate_rad_s(self) -> float:
        """psi': 0 with the yaw locked [rad/s]."""
        return 0.0

    @property
    def lateral_offset_m(self) -> float:
        """Box-centre offset ``y = l sin(theta)`` [m]."""
        return self._length * math.sin(self._angle)

    @property
    def centre_position_m(self) -> tuple[float, float, float]:
        """Box centre ``(x, y, z) = (0, l sin(theta), -l cos(theta))`` from the pivot [m]
        (LoadState.centre_position_m)."""
        return (0.0, self._length * math.sin(self._angle), -self._length * math.cos(self._angle))

    @property
    def centre_velocity_m_s(self) -> tuple[float, float, float]:
        """Box-centre velocity ``(0, l cos(theta) theta', l sin(theta) theta')`` [m/s]."""
        return (0.0, self._length * math.cos(self._angle) * self._rate,
                self._length * math.sin(self._angle) * self._rate)

    @property
    def lateral_velocity_m_s(self) -> float:
        """``dy/dt = l cos(theta) theta'`` [m/s]."""
        return self._length * math.cos(self._angle) * self._rate

    def yaw_force_n(self, stiffness_n_per_m: float) -> float:
        """The yaw stand-in the next step would hold [N]."""
        return self.forcing.force_n(self.time_s, stiffness_n_per_m, self.lateral_velocity_m_s)

    # -- stepping ----------------------------------------------------------------------
    def _acceleration(self, angle: float, rate: float, force: float) -> float:
        return (-self._gravity_moment * math.sin(angle) - self._damping * rate
                + self._length * math.cos(angle) * force) * self._inverse_inertia

    def step(self, lateral_force_n: float, stiffness_n_per_m: float = 0.0) -> StepOutcome:
        """Advance one RK4 step with the wall force (and the yaw stand-in) held.

        Parameters
        ----------
        lateral_force_n : float
            Wall force on the load along +y at the current state [N].
        stiffness_n_per_m : float
            dF_wall/dy at the current state [N/m] (used by ``wall_derivative``).

        Returns
        -------
        StepOutcome
            Never raises: a non-finite input or result gives ``BLEW_UP``.
        """
        if self._status is not StepStatus.OK:
            assert self._last is not None, "a stopped stepper keeps its last outcome"
            return self._last
        wall = float(lateral_force_n)
        stiffness = float(stiffness_n_per_m)
        if not (math.isfinite(wall) and math.isfinite(stiffness)):
            return self._stop(StepStatus.BLEW_UP, wall, math.nan,
                              f"non-finite wall input at step {self._step_index}: "
                              f"lateral_force_n={wall!r}, stiffness_n_per_m={stiffness!r}")
        yaw = self.yaw_force_n(stiffness)
        force = wall + yaw
        dt = self._dt
        half = 0.5 * dt
        angle, rate = self._angle, self._rate
        k1a, k1r = rate, self._acceleration(angle, rate, force)
        k2a = rate + half * k1r
        k2r = self._acceleration(angle + half * k1a, k2a, force)
        k3a = rate + half * k2r
        k3r = self._acceleration(angle + half * k2a, k3a, force)
        k4a = rate + dt * k3r
        k4r = self._acceleration(angle + dt * k3a, k4a, force)
        new_angle = angle + dt / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        new_rate = rate + dt / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r)
        if not (math.isfinite(new_angle) and math.isfinite(new_rate) and math.isfinite(yaw)):
            return self._stop(StepStatus.BLEW_UP, wall, yaw,
                              f"the state became non-finite at step {self._step_index + 1} "
                              f"(t = {(self._step_index + 1) * dt:.6g} s): the run blew up")
        self._angle, self._rate = new_angle, new_rate
        self._step_index += 1
        offset = self._length * math.sin(new_angle)
        if abs(offset) >= self._max_offset:
            return self._stop(StepStatus.WALL_CONTACT, wall, yaw,
                              f"wall contact at t = {self.time_s:.6g} s: |y| = {abs(offset):.6g} m "
                              f"plus half the box width reaches half the tunnel width")
        self._last = StepOutcome(StepStatus.OK, self._step_index, self.time_s, new_angle,
                                 new_rate, wall, yaw)
        return self._last



@dataclass
class Trajectory:
    """One run, sampled at every step.

    Attributes
    ----------
    time_s, swing_angle_rad, swing_rate_rad_s : ndarray, shape (n,)
        States 0 .. n-1 (n - 1 steps were taken).
    wall_force_n, wall_stiffness_n_per_m, yaw_force_n : ndarray, shape (n,)
        Forces evaluated at each state (held over the step that starts there); NaN at
        the last state of a run that stopped.
    status : StepStatus
        How the run ended.
    message : str
        Why it stopped (empty for OK).
    config : ExperimentConfig
        The experiment.
    forcing : YawForcing
        The resolved yaw stand-in (the sine's frequency).
    """

    time_s: FloatArray
    swing_angle_rad: FloatArray
    swing_rate_rad_s: FloatArray
    wall_force_n: FloatArray
    wall_stiffness_n_per_m: FloatArray
    yaw_force_n: FloatArray
    status: StepStatus
    message: str
    config: ExperimentConfig
    forcing: YawForcing

    @property
    def ok(self) -> bool:
        """True when the run reached its duration."""
        return self.status is StepStatus.OK

    @property
    def lateral_offset_m(self) -> FloatArray:
        """``l sin(theta)`` [m]."""
        return self.config.centre_distance_m * np.sin(self.swing_angle_rad)

    @property
    def end_time_s(self) -> float:
        """Time of the last state [s]."""
        return float(self.time_s[-1])


def simulate(config: ExperimentConfig, *, wall_model: WallModel | None = None,
             forcing: YawForcing | None = None) -> Trajectory:
    """Run one experiment offline: the stepper fed by ``wall_model.evaluate``.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment (``step_count`` steps of ``dt_s``).
    wall_model : WallModel, optional
        Default ``make_wall_model(config.wall_model, config)``.
    forcing : YawForcing, optional
        Default :func:`resolve_forcing` of the config.

    Returns
    -------
    Trajectory
        Check ``status``: a wall contact or blow-up ends the arrays early.
    """
    walls = wall_model if wall_model is not None else make_wall_model(config.wall_model, config)
    stepper = PendulumStepper(config, forcing)
    count = config.step_count + 1
    angle = np.empty(count)
    rate = np.empty(count)
    wall_force = np.full(count, np.nan)
    stiffness = np.full(count, np.nan)
    yaw = np.full(count, np.nan)
    angle[0], rate[0] = stepper.swing_angle_rad, stepper.swing_rate_rad_s
    last = 0
    for index in range(config.step_count):
        result = walls.evaluate(stepper.swing_angle_rad)
        outcome = stepper.step(result.lateral_force_n, result.stiffness_n_per_m)
        wall_force[index] = result.lateral_force_n
        stiffness[index] = result.stiffness_n_per_m
        yaw[index] = outcome.yaw_force_n
        if outcome.step_index == index + 1:
            angle[index + 1], rate[index + 1] = outcome.swing_angle_rad, outcome.swing_rate_rad_s
            last = index + 1
        if outcome.status is not StepStatus.OK:
            break
    if stepper.status is StepStatus.OK:
        result = walls.evaluate(stepper.swing_angle_rad)
        wall_force[last] = result.lateral_force_n
        stiffness[last] = result.stiffness_n_per_m
        yaw[last] = stepper.yaw_force_n(result.stiffness_n_per_m)
    n = last + 1
    return Trajectory(
        time_s=np.arange(n, dtype=np.float64) * float(config.dt_s), swing_angle_rad=angle[:n],
        swing_rate_rad_s=rate[:n], wall_force_n=wall_force[:n],
        wall_stiffness_n_per_m=stiffness[:n], yaw_force_n=yaw[:n], status=stepper.status,
        message=stepper.message, config=config, forcing=stepper.forcing)


def total_energy_j(config: ExperimentConfig, swing_angle_rad: npt.ArrayLike,
                   swing_rate_rad_s: npt.ArrayLike,
                   wall_model: WallModel | None = None) -> FloatArray:
    """Kinetic + gravitational + the walls' potential energy [J]; arrays of one shape.

    The walls' potential ``V(y) = -int_0^y F dy`` is the model's own
    (:meth:`WallModel.potential_energy_j`); it is conserved only without damping or
    forcing.
    """
    walls = wall_model if wall_model is not None else make_wall_model(config.wall_model, config)
    angle = np.asarray(swing_angle_rad, dtype=float)
    offsets = config.centre_distance_m * np.sin(angle)
    potential = walls.potential_energy_j(offsets)
    return config.pendulum.mechanical_energy_j(angle, swing_rate_rad_s) + potential
