"""Yaw stand-ins: the out-of-phase lateral forces of the paper's Cases 3 and 4.

:class:`YawForcing` is one resolved stand-in (``none``, ``sine``, ``wall_derivative``);
:func:`make_forcing` builds it from an ExperimentConfig. This module is a leaf of
physics/: a sine "at the free swing's frequency" (``forcing_frequency_rad_s = 0``) needs
that frequency handed in, which :func:`slung_sim.physics.pendulum.integrate.resolve_forcing`
finds. The models, their units and the exact derivative: docs/physics.md, "Yaw stand-ins".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from slung_sim.errors import SlungSimError

if TYPE_CHECKING:
    from slung_sim.physics.presets import ExperimentConfig

FORCING_NONE: int = 0
FORCING_SINE: int = 1
FORCING_WALL_DERIVATIVE: int = 2
_CODES = {"none": FORCING_NONE, "sine": FORCING_SINE, "wall_derivative": FORCING_WALL_DERIVATIVE}


@dataclass(frozen=True)
class YawForcing:
    """A resolved yaw stand-in (the sine frequency already found).

    A stand-in is a law ``F_yaw(t, dF_wall/dy, dy/dt)`` held over each step. A new one
    must provide:

    1. its name and a ``FORCING_*`` code in ``_CODES``, and the name in
       ``presets.FORCING_NAMES`` (which validates the ``forcing`` parameter);
    2. its parameters as fields here, read from the config in :func:`make_forcing`;
    3. its branch in :meth:`force_n`, using only the time, the WallForce message's
       stiffness and the stepper's lateral velocity (what a node graph has);
    4. the same law in the batch stepper (its inputs in ``batch.pendulum.simulate_batch``, the
       force in ``batch_kernel._lateral_force``), so that ``simulate_batch`` agrees with
       ``simulate``.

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


def make_forcing(config: ExperimentConfig,
                 free_swing_frequency_rad_s: float | None = None) -> YawForcing:
    """The resolved yaw stand-in of an ExperimentConfig.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; its ``forcing*`` parameters are used.
    free_swing_frequency_rad_s : float, optional
        The free swing's frequency [rad/s], used by a sine whose
        ``forcing_frequency_rad_s`` is 0 (and only then).

    Raises
    ------
    SlungSimError
        For a sine at frequency 0 without ``free_swing_frequency_rad_s``.
    """
    if config.forcing == "sine":
        frequency = config.forcing_frequency_rad_s
        if frequency == 0.0:
            if free_swing_frequency_rad_s is None:
                raise SlungSimError(
                    "forcing_frequency_rad_s=0 asks for the free swing's frequency: pass "
                    "free_swing_frequency_rad_s, or use integrate.resolve_forcing(config)")
            frequency = free_swing_frequency_rad_s
        return YawForcing("sine", amplitude_n=config.forcing_amplitude_n,
                          frequency_rad_s=frequency, phase_rad=config.forcing_phase_rad)
    if config.forcing == "wall_derivative":
        return YawForcing("wall_derivative", gain_s=config.forcing_gain_s)
    return YawForcing("none")
