"""The yaw degree of freedom as flat parameters: the nodes' ROS parameters and file keys.

A :class:`~slung_sim.physics.yaw.dynamics.YawConfig` is built from these names, each
carrying its unit, so the simulator and wall_aero (which must agree) read the same
parameter file. ``yaw_mode: locked`` (the default) is the existing pendulum exactly.
The table of names, units and defaults: docs/nodes.md, "Yaw parameters".
"""
from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from slung_sim.errors import SlungSimError
from slung_sim.physics.walls.potential_yaw import SectionShape
from slung_sim.physics.yaw.airload_map import load_airload_map
from slung_sim.physics.yaw.dynamics import FourLegSling, YawConfig


class YawMode(enum.StrEnum):
    """``locked``: psi = 0, the existing model bit for bit; ``free``: psi is a degree of
    freedom with potential-flow (or airload-map) yaw loads."""

    LOCKED = "locked"
    FREE = "free"


#: Each yaw parameter's default and description (with its unit), in file order.
YAW_PARAMETERS: dict[str, tuple[Any, str]] = {
    "yaw_mode": ("locked", "locked: psi = 0, the pendulum alone (bit for bit); free: the "
                           "box yaws about the sling axis with potential-flow loads [-]."),
    "yaw_inertia_kg_m2": (0.0, "Yaw inertia about the sling axis; 0 = the uniform box's "
                               "m (L^2 + w^2)/12 [kg m^2]."),
    "sling_yaw_stiffness_n_m_per_rad": (0.0, "Linear sling yaw spring; 0 with no four-leg "
                                             "sling = a rigid link on a swivel [N m/rad]."),
    "yaw_damping_n_m_s_per_rad": (0.0, "Linear yaw damper [N m s/rad]."),
    "four_leg_top_radius_m": (0.0, "Four-leg sling: radius of the legs' upper ends about "
                                   "the sling axis; 0 = one apex [m]."),
    "four_leg_bottom_radius_m": (0.0, "Four-leg sling: radius of the legs' lower ends (the "
                                      "box's top corners); 0 = no four-leg sling [m]."),
    "four_leg_height_m": (0.0, "Four-leg sling: height of the upper ends above the lower "
                               "ones, untwisted [m]."),
    "yaw_section": ("rectangle", "Section for the added mass: rectangle (tabulated) or "
                                 "ellipse (exact) [-]."),
    "initial_yaw_rad": (0.0, "psi at t = 0 [rad]."),
    "initial_yaw_rate_rad_s": (0.0, "psi' at t = 0 [rad/s]."),
    "airload_map_file": ("", "Quasi-steady airload map CSV (yaw deg, C_Y, C_N, C_D); empty "
                             "= potential flow alone [-]."),
}

#: The yaw parameter names, in file order.
YAW_PARAMETER_NAMES: tuple[str, ...] = tuple(YAW_PARAMETERS)

#: Choices of the string parameters.
YAW_PARAMETER_CHOICES: dict[str, tuple[str, ...]] = {
    "yaw_mode": tuple(mode.value for mode in YawMode),
    "yaw_section": tuple(shape.value for shape in SectionShape),
}

#: Parameters that must be >= 0.
YAW_NON_NEGATIVE_PARAMETERS: tuple[str, ...] = (
    "yaw_inertia_kg_m2", "sling_yaw_stiffness_n_m_per_rad", "yaw_damping_n_m_s_per_rad",
    "four_leg_top_radius_m", "four_leg_bottom_radius_m", "four_leg_height_m")


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise SlungSimError(f"{name}={value!r} must be a finite number")
    return float(value)


def yaw_config_from_parameters(values: Mapping[str, Any],
                               base_directory: Path | None = None) -> YawConfig:
    """Validate flat yaw parameters (missing ones take the defaults) into a YawConfig.

    ``airload_map_file`` is read here (a relative path from ``base_directory``, else
    the working directory), so a bad map stops the node at start with its reason.

    Raises
    ------
    SlungSimError
        For an unknown name, a wrong type or value, an inconsistent four-leg sling, or
        an airload map that does not load (its own message).
    """
    unknown = sorted(set(values) - set(YAW_PARAMETER_NAMES))
    if unknown:
        raise SlungSimError(f"unknown yaw parameter(s) {unknown}; known: "
                            f"{list(YAW_PARAMETER_NAMES)}")
    merged = {name: values.get(name, default) for name, (default, _) in YAW_PARAMETERS.items()}
    for name, choices in YAW_PARAMETER_CHOICES.items():
        if merged[name] not in choices:
            raise SlungSimError(f"{name}={merged[name]!r} must be one of {list(choices)}")
    numbers = {name: _number(name, merged[name]) for name, (default, _) in
               YAW_PARAMETERS.items() if isinstance(default, float)}
    locked = merged["yaw_mode"] == YawMode.LOCKED
    top, bottom, height = (numbers["four_leg_top_radius_m"],
                           numbers["four_leg_bottom_radius_m"], numbers["four_leg_height_m"])
    four_leg = None
    if bottom > 0.0 or height > 0.0 or top > 0.0:
        if not (bottom > 0.0 and height > 0.0):
            raise SlungSimError(
                f"four_leg_bottom_radius_m={bottom!r} and four_leg_height_m={height!r}: a "
                f"four-leg sling needs both > 0 (all three 0 = no four-leg sling)")
        four_leg = FourLegSling(top, bottom, height)
    map_file = merged["airload_map_file"]
    if not isinstance(map_file, str):
        raise SlungSimError(f"airload_map_file={map_file!r} must be a path (a string)")
    airload = None
    if map_file:
        path = Path(map_file).expanduser()
        if not path.is_absolute() and base_directory is not None:
            path = base_directory / path
        airload = load_airload_map(path)
    if locked:
        changed = [name for name in ("initial_yaw_rad", "initial_yaw_rate_rad_s")
                   if numbers[name] != 0.0] + (["airload_map_file"] if map_file else [])
        if changed:
            raise SlungSimError(f"yaw_mode=locked holds psi = 0, but {', '.join(changed)} "
                                f"is set: use yaw_mode:=free")
    return YawConfig(
        locked=locked, yaw_inertia_kg_m2=numbers["yaw_inertia_kg_m2"],
        sling_yaw_stiffness_n_m_per_rad=numbers["sling_yaw_stiffness_n_m_per_rad"],
        yaw_damping_n_m_s_per_rad=numbers["yaw_damping_n_m_s_per_rad"],
        four_leg_sling=four_leg, section=str(merged["yaw_section"]),
        initial_yaw_rad=numbers["initial_yaw_rad"],
        initial_yaw_rate_rad_s=numbers["initial_yaw_rate_rad_s"], airload_map=airload)


def yaw_parameters(yaw: YawConfig, airload_map_file: str = "") -> dict[str, Any]:
    """The flat parameters of a YawConfig (``airload_map_file`` names its map's file)."""
    legs = yaw.four_leg_sling or FourLegSling(0.0, 0.0, 0.0)
    if yaw.airload_map is not None and not airload_map_file:
        raise SlungSimError("this YawConfig has an airload map: name its file")
    return {
        "yaw_mode": (YawMode.LOCKED if yaw.locked else YawMode.FREE).value,
        "yaw_inertia_kg_m2": yaw.yaw_inertia_kg_m2,
        "sling_yaw_stiffness_n_m_per_rad": yaw.sling_yaw_stiffness_n_m_per_rad,
        "yaw_damping_n_m_s_per_rad": yaw.yaw_damping_n_m_s_per_rad,
        "four_leg_top_radius_m": legs.top_radius_m,
        "four_leg_bottom_radius_m": legs.bottom_radius_m,
        "four_leg_height_m": legs.vertical_height_m,
        "yaw_section": yaw.section,
        "initial_yaw_rad": yaw.initial_yaw_rad,
        "initial_yaw_rate_rad_s": yaw.initial_yaw_rate_rad_s,
        "airload_map_file": airload_map_file,
    }
