"""The trailing equilibrium: the pitch at which drag and weight balance in a steady stream.

At rest (phi = 0, all rates 0, yaw psi) the pitch equation is
``Q_theta = l (D cos theta + F_z sin theta) - m g l sin theta = 0``. With side walls only
(F_z = 0 and the blockage independent of the pitch) and no airload map the drag D is the
same at every pitch and ``theta = atan(D / W)`` exactly; otherwise it is solved (brentq).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.walls.spatial import SpatialWallModel
from slung_sim.physics.yaw.dynamics import YawConfig

#: The bracket's upper end short of pi/2 [rad].
_BRACKET_MARGIN_RAD: float = 1e-6
#: Steps of the scan that brackets the trailing angle between 0 and 90 deg.
_BRACKET_STEPS: int = 90


def _free(pitch: PitchConfig) -> PitchConfig:
    return dataclasses.replace(pitch, mode=PitchMode.FREE, initial_pitch_rad=0.0,
                               initial_pitch_rate_rad_s=0.0)


def _rest(pitch_rad: float, yaw_rad: float) -> SpatialState:
    return SpatialState(0.0, 0.0, pitch_rad, 0.0, yaw_rad, 0.0)


def trailing_pitch_rad(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                       yaw_rad: float = 0.0, walls: SpatialWallModel | None = None) -> float:
    """The steady trailing pitch at yaw ``yaw_rad`` and phi = 0 [rad] (0 with no stream)."""
    model = SpatialModel(config, yaw, _free(pitch), walls)
    return trailing_pitch_of(model, yaw_rad)


def trailing_pitch_of(model: SpatialModel, yaw_rad: float = 0.0) -> float:
    """:func:`trailing_pitch_rad` of a built model [rad]."""
    loads = model.loads(_rest(0.0, yaw_rad))
    drag = float(complex(loads.drag_force_n).real)
    if drag == 0.0:
        return 0.0
    if not model.walls.has_floor_and_ceiling and model.airload_map is None:
        return math.atan(drag / model.weight_n)

    def moment(theta: float) -> float:
        state = _rest(theta, yaw_rad)
        here = model.loads(state)
        return float(complex(here.drag_force_n * math.cos(theta)
                             + (here.vertical_force_n - model.weight_n) * math.sin(theta)).real)
    # Bracket the root by a scan toward 90 deg that stops where the box would reach a wall
    # (the floor and ceiling: past contact the loads are not defined).
    sign = math.copysign(1.0, drag)
    lower = 0.0
    for theta in np.linspace(0.0, 0.5 * math.pi - _BRACKET_MARGIN_RAD, _BRACKET_STEPS)[1:]:
        if model.contact_margin_m(_rest(sign * theta, yaw_rad)) <= 0.0:
            raise SlungSimError(f"the box reaches a wall before its trailing equilibrium at "
                                f"yaw {yaw_rad!r} rad (pitch {math.degrees(theta):.1f} deg; "
                                f"drag {drag!r} N, weight {model.weight_n!r} N)")
        if moment(sign * theta) * drag < 0.0:
            return float(brentq(moment, sign * lower, sign * theta, xtol=1e-15, rtol=1e-15,
                                maxiter=200))
        lower = theta
    raise SlungSimError(f"no trailing equilibrium short of 90 deg at yaw {yaw_rad!r} rad "
                        f"(drag {drag!r} N, weight {model.weight_n!r} N)")


def trailing_state(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                   yaw_rad: float = 0.0) -> SpatialState:
    """The trailing equilibrium as a state (phi = 0, rates 0)."""
    return _rest(trailing_pitch_rad(config, yaw, pitch, yaw_rad), yaw_rad)


def at_trailing_angle(config: ExperimentConfig, yaw: YawConfig,
                      pitch: PitchConfig) -> PitchConfig:
    """``pitch`` made free, starting at rest at the trailing angle of the initial yaw."""
    theta = trailing_pitch_rad(config, yaw, pitch, float(yaw.initial_yaw_rad))
    return dataclasses.replace(pitch, mode=PitchMode.FREE, initial_pitch_rad=theta,
                               initial_pitch_rate_rad_s=0.0)
