"""The yaw parameters as declared ROS parameters, for the simulator and wall_aero.

Both nodes declare the same set (``slung_sim.physics.yaw.parameters``), read-only, from
the same parameter file, and build the same YawConfig from it.
"""
from __future__ import annotations

from typing import Any

from rclpy.node import Node

from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.physics.yaw.parameters import (
    YAW_NON_NEGATIVE_PARAMETERS,
    YAW_PARAMETER_CHOICES,
    YAW_PARAMETERS,
    yaw_config_from_parameters,
)
from slung_sim.ros_common.parameters import ParameterSpec, declare_parameters

#: The yaw parameters' specs (all structural: a run's degrees of freedom do not change).
YAW_SPECS: tuple[ParameterSpec, ...] = tuple(
    ParameterSpec(name, default, description, read_only=True,
                  minimum=0.0 if name in YAW_NON_NEGATIVE_PARAMETERS else None,
                  choices=YAW_PARAMETER_CHOICES.get(name, ()))
    for name, (default, description) in YAW_PARAMETERS.items())


def declare_yaw_parameters(node: Node) -> tuple[YawConfig, dict[str, Any]]:
    """Declare the yaw parameters; return the validated YawConfig and the raw values.

    Raises
    ------
    SlungSimError
        With ``yaw_config_from_parameters``' reason (a bad map, an inconsistent sling).
    """
    values = declare_parameters(node, YAW_SPECS)
    return yaw_config_from_parameters(values), values
