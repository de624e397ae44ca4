"""Yaw stand-ins: the out-of-phase lateral forces of the paper's Cases 3 and 4.

The paper models the side force that a yawing box would feel by a lateral force
F_yaw [N] at the box centre, added to the wall force in the equation of motion
(moment ``l cos(theta) F_yaw``). Chosen by ``forcing``:

``none``
    F_yaw = 0.
``sine`` (Case 3, the paper's eq. 7)
    ``F_yaw = forcing_amplitude_n * sin(forcing_frequency_rad_s * t + forcing_phase_rad)``
    with amplitude [N], frequency [rad/s], phase [rad]. A frequency of 0 means the free
    swing's: the dominant frequency, by FFT (:func:`analysis.dominant_frequency_rad_s`),
    of the undamped, wall-free, unforced run from the same start (Case 1). The default
    phase pi/2 makes the force a cosine, in phase with a swing released from rest: it
    does no net work at first and the response grows in quadrature, as at resonance.
``wall_derivative`` (Case 4)
    ``F_yaw = forcing_gain_s * dF_wall/dt``, the paper's derivative block on the wall
    force; gain [s] so that [N] = [s] x [N/s]. The derivative is taken exactly by the
    chain rule from what a WallForce message and the stepper's own state carry:

        dF_wall/dt = (dF_wall/dy) * dy/dt,  dy/dt = l cos(theta) theta'.

    Near the centre dF/dy > 0, so F_yaw is in phase with the lateral velocity: a
    negative damper of ``gain * dF/dy`` [N s/m], 90 degrees out of phase with the wall
    force itself, which is in phase with y.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

from slung_sim.errors import SlungSimError

FORCING_NONE: int = 0
FORCING_SINE: int = 1
FORCING_WALL_DERIVATIVE: int = 2
_CODES = {"none": FORCING_NONE, "sine": FORCING_SINE, "wall_derivative": FORCING_WALL_DERIVATIVE}


@dataclass(frozen=True)
class YawForcing:
    """A resolved yaw stand-in (the sine frequency already found).

    Attributes
    ----------
    kind : str
        ``none``, ``sine`` or ``wall_derivative``.
    amplitude_n : float
        Sine amplitude [N].
    frequency_rad_s : float
        Sine frequency [rad/s] (never 0 once resolved for a sine).
    phase_rad : float
        Sine phase [rad].
    gain_s : float
        wall_derivative gain [s].
    """

    kind: str
    amplitude_n: float = 0.0
    frequency_rad_s: float = 0.0
    phase_rad: float = 0.0
    gain_s: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in _CODES:
            raise SlungSimError(f"forcing={self.kind!r} is not one of {'|'.join(_CODES)}")

    @property
    def code(self) -> int:
        """FORCING_* code."""
        return _CODES[self.kind]

    def force_n(self, time_s: float, stiffness_n_per_m: float,
                lateral_velocity_m_s: float) -> float:
        """F_yaw [N] at one instant.

        Parameters
        ----------
        time_s : float
            t [s] (used by ``sine``).
        stiffness_n_per_m : float
            dF_wall/dy [N/m] (used by ``wall_derivative``).
        lateral_velocity_m_s : float
            dy/dt of the box centre [m/s] (used by ``wall_derivative``).
        """
        if self.kind == "sine":
            return self.amplitude_n * math.sin(self.frequency_rad_s * time_s + self.phase_rad)
        if self.kind == "wall_derivative":
            return self.gain_s * stiffness_n_per_m * lateral_velocity_m_s
        return 0.0


@functools.lru_cache(maxsize=256)
def _free_swing_frequency_cached(config: Any) -> float:
    from slung_sim.physics.analysis import dominant_frequency_rad_s
    from slung_sim.physics.integrate import simulate
    trajectory = simulate(config)
    if not trajectory.ok:
        raise SlungSimError(f"the free swing used to find forcing_frequency_rad_s ended with "
                            f"{trajectory.status.label}: {trajectory.message}")
    frequency = dominant_frequency_rad_s(trajectory.time_s, trajectory.swing_angle_rad)
    if not math.isfinite(frequency):
        raise SlungSimError("forcing_frequency_rad_s=0 asks for the free swing's frequency, "
                            "but the free swing has too few cycles in duration_s="
                            f"{config.duration_s!r} to find it")
    return frequency


def free_swing_frequency_rad_s(config: Any) -> float:
    """Dominant frequency [rad/s] of the free swing (Case 1) from the config's start.

    The run is the config with no walls, no forcing and no damping, over its own
    ``duration_s`` and ``dt_s``; the result is cached per configuration.
    """
    free = config.replace(wall_model="none", forcing="none", damping_n_m_s_per_rad=0.0)
    return _free_swing_frequency_cached(free)


def make_forcing(config: Any) -> YawForcing:
    """The resolved yaw stand-in of an ExperimentConfig."""
    if config.forcing == "sine":
        frequency = config.forcing_frequency_rad_s
        if frequency == 0.0:
            frequency = free_swing_frequency_rad_s(config)
        return YawForcing("sine", amplitude_n=config.forcing_amplitude_n,
                          frequency_rad_s=frequency, phase_rad=config.forcing_phase_rad)
    if config.forcing == "wall_derivative":
        return YawForcing("wall_derivative", gain_s=config.forcing_gain_s)
    return YawForcing("none")
