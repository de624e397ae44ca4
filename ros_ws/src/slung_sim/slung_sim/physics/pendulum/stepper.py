"""What the simulator node steps: a fixed-step integrator, its outcome and its status.

:class:`FixedStepper` is the contract of
:class:`~slung_sim.physics.pendulum.integrate.PendulumStepper` (yaw locked) and
:class:`~slung_sim.physics.yaw.stepper.CoupledStepper` (yaw free), so the node and its
loops hold either the same way.
"""
from __future__ import annotations

import abc
import enum
from dataclasses import dataclass


class StepStatus(enum.IntEnum):
    """How a step or a run ended."""

    OK = 0
    WALL_CONTACT = 1
    BLEW_UP = 2

    @property
    def label(self) -> str:
        """``ok``, ``wall_contact`` or ``blew_up``."""
        return self.name.lower()


@dataclass(frozen=True)
class StepOutcome:
    """The result of one ``step``.

    Attributes
    ----------
    status : StepStatus
        OK, WALL_CONTACT or BLEW_UP.
    step_index : int
        Index of the state after the step [-].
    time_s : float
        ``step_index * dt_s`` [s].
    swing_angle_rad, swing_rate_rad_s : float
        State after the step (the last finite one after a blow-up).
    wall_force_n, yaw_force_n : float
        The forces held over the step [N] (``yaw_force_n``: the locked yaw's stand-in;
        0 with yaw free, whose yaw moment is in the state).
    message : str
        Why the run stopped; empty while OK.
    """

    status: StepStatus
    step_index: int
    time_s: float
    swing_angle_rad: float
    swing_rate_rad_s: float
    wall_force_n: float
    yaw_force_n: float
    message: str = ""


class FixedStepper(abc.ABC):
    """A fixed-step integrator with the loads held over each step. A subclass provides

    1. ``reset()``: back to the initial state, setting ``_step_index = 0``,
       ``_status = StepStatus.OK``, ``_message = ""`` and ``_last = None``;
    2. ``step(lateral_force_n, stiffness_n_per_m, ...)``: one step, returning a
       :class:`StepOutcome` and never raising (a stopped stepper returns its last
       outcome; :meth:`_stop` records a stop);
    3. ``swing_angle_rad``, ``swing_rate_rad_s``, ``yaw_angle_rad``, ``yaw_rate_rad_s``
       and ``lateral_offset_m``: the state now;
    4. ``_dt``, the step [s], set before ``reset()``.

    Shared here: the step count, the time, the status and why it stopped.
    """

    _dt: float
    _step_index: int
    _status: StepStatus
    _message: str
    _last: StepOutcome | None

    @abc.abstractmethod
    def reset(self) -> None:
        """Back to the initial state, step 0, status OK."""

    @property
    def step_index(self) -> int:
        """Steps taken since the start [-]."""
        return self._step_index

    @property
    def time_s(self) -> float:
        """``step_index * dt_s`` [s]."""
        return self._step_index * self._dt

    @property
    def status(self) -> StepStatus:
        """OK until the run stops."""
        return self._status

    @property
    def message(self) -> str:
        """Why the run stopped; empty while OK."""
        return self._message

    @property
    @abc.abstractmethod
    def swing_angle_rad(self) -> float:
        """theta [rad]."""

    @property
    @abc.abstractmethod
    def swing_rate_rad_s(self) -> float:
        """theta' [rad/s]."""

    @property
    @abc.abstractmethod
    def yaw_angle_rad(self) -> float:
        """psi [rad]."""

    @property
    @abc.abstractmethod
    def yaw_rate_rad_s(self) -> float:
        """psi' [rad/s]."""

    @property
    @abc.abstractmethod
    def lateral_offset_m(self) -> float:
        """Box-centre offset ``y = l sin(theta)`` [m]."""

    def _stop(self, status: StepStatus, wall_n: float, yaw_n: float,
              message: str) -> StepOutcome:
        """Record that the run stopped, and return that outcome."""
        self._status = status
        self._message = message
        self._last = StepOutcome(status, self._step_index, self.time_s, self.swing_angle_rad,
                                 self.swing_rate_rad_s, wall_n, yaw_n, message)
        return self._last
