"""The pitch parameters as declared ROS parameters, for the simulator and wall_aero.

Both nodes declare the same set (``slung_sim.physics.spatial.parameters``), read-only,
from the same parameter file, and build the same PitchConfig from it, as they do for
the yaw (``ros_common.yaw_parameters``). ``pitch_mode: locked`` (the default) is the
planar model with yaw bit for bit; ``free`` makes the sling's fore-aft angle a degree of
freedom (the simulator steps ``physics.spatial``'s SpatialStepper, wall_aero answers with
``spatial_wall_loads``).
"""
from __future__ import annotations

import math
from typing import Any

from rclpy.node import Node

from slung_sim.physics.spatial.parameters import PITCH_PARAMETERS, pitch_config_from_parameters
from slung_sim.ros_common.parameters import ParameterSpec, declare_parameters

#: The pitch parameters' ranges ``(minimum, maximum)``, by name: a trailing angle is
#: within a quarter turn of the vertical; the coefficients and the damper are >= 0.
PITCH_RANGES: dict[str, tuple[float | None, float | None]] = {
    'drag_coefficient': (0.0, 100.0),
    'initial_pitch_rad': (-0.5 * math.pi, 0.5 * math.pi),
    'initial_pitch_rate_rad_s': (-1000.0, 1000.0),
    'pitch_damping_n_m_s_per_rad': (0.0, None),
}

#: Choices of the string pitch parameters.
PITCH_CHOICES: dict[str, tuple[str, ...]] = {'pitch_mode': ('locked', 'free')}

#: The pitch parameter names, in file order.
PITCH_PARAMETER_NAMES: tuple[str, ...] = tuple(PITCH_PARAMETERS)

#: The pitch parameters' specs (all structural: a run's degrees of freedom do not change).
PITCH_SPECS: tuple[ParameterSpec, ...] = tuple(
    ParameterSpec(name, default, description, read_only=True,
                  minimum=PITCH_RANGES.get(name, (None, None))[0],
                  maximum=PITCH_RANGES.get(name, (None, None))[1],
                  choices=PITCH_CHOICES.get(name, ()))
    for name, (default, description) in PITCH_PARAMETERS.items())


def declare_pitch_parameters(node: Node) -> tuple[Any, dict[str, Any]]:
    """Declare the pitch parameters; return the validated PitchConfig and the raw values.

    Raises
    ------
    SlungSimError
        With ``pitch_config_from_parameters``' reason.
    """
    values = declare_parameters(node, PITCH_SPECS)
    return pitch_config_from_parameters(values), values

