"""The pitch degree of freedom's parameters: PitchConfig and its flat ROS parameters.

``pitch_mode: locked`` (the default) is today's roll-yaw model bit for bit; ``free``
adds the sling's second angle (pitch, trailing downstream) with drag along the relative
wind. The names, units and defaults: :data:`PITCH_PARAMETERS` (docs/physics.md, "Roll,
pitch and yaw").
"""
from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from slung_sim.errors import SlungSimError

#: C_D of a box facing the stream on its frontal area: a cube's 1.05 (Hoerner,
#: Fluid-Dynamic Drag, 1965, ch. 3); an assumption, not measured for the CONEX model.
DEFAULT_DRAG_COEFFICIENT: float = 1.05


class PitchMode(enum.StrEnum):
    """``locked``: theta = 0, today's model bit for bit; ``free``: theta is a degree of
    freedom driven by drag."""

    LOCKED = "locked"
    FREE = "free"


#: Each pitch parameter's default and description (with its unit), in file order.
PITCH_PARAMETERS: dict[str, tuple[Any, str]] = {
    "pitch_mode": ("locked", "locked: theta = 0, the roll-yaw model alone (bit for bit); "
                             "free: the load also swings along the stream, driven by drag "
                             "[-]."),
    "drag_coefficient": (DEFAULT_DRAG_COEFFICIENT,
                         "C_D on the frontal area box_width_m x box_height_m at yaw 0, "
                         "applied to the projected area H (w|cos psi| + L|sin psi|); an "
                         "airload map's C_D(psi) replaces it [-]."),
    "initial_pitch_rad": (0.0, "theta at t = 0, positive trailing downstream [rad]."),
    "initial_pitch_rate_rad_s": (0.0, "theta' at t = 0 [rad/s]."),
    "pitch_damping_n_m_s_per_rad": (0.0, "Linear pitch damper [N m s/rad]."),
}

#: The pitch parameter names, in file order.
PITCH_PARAMETER_NAMES: tuple[str, ...] = tuple(PITCH_PARAMETERS)

#: Choices of the string parameters.
PITCH_PARAMETER_CHOICES: dict[str, tuple[str, ...]] = {
    "pitch_mode": tuple(mode.value for mode in PitchMode)}


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise SlungSimError(f"{name}={value!r} must be a finite number")
    return float(value)


@dataclass(frozen=True)
class PitchConfig:
    """The pitch degree of freedom's parameters (beside an ExperimentConfig and YawConfig).

    Attributes
    ----------
    mode : PitchMode
        ``locked`` (theta = 0, today's model exactly) or ``free``.
    drag_coefficient : float
        C_D [-] on ``w H`` at yaw 0, applied to ``H (w |cos psi| + L |sin psi|)``.
    initial_pitch_rad, initial_pitch_rate_rad_s : float
        theta and theta' at t = 0 [rad], [rad/s]; |theta| < pi/2.
    pitch_damping_n_m_s_per_rad : float
        Linear damper on theta' [N m s/rad].
    """

    mode: PitchMode = PitchMode.LOCKED
    drag_coefficient: float = DEFAULT_DRAG_COEFFICIENT
    initial_pitch_rad: float = 0.0
    initial_pitch_rate_rad_s: float = 0.0
    pitch_damping_n_m_s_per_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in tuple(PitchMode):
            raise SlungSimError(f"pitch_mode={self.mode!r} must be one of "
                                f"{list(PITCH_PARAMETER_CHOICES['pitch_mode'])}")
        object.__setattr__(self, "mode", PitchMode(self.mode))
        for name in ("drag_coefficient", "pitch_damping_n_m_s_per_rad"):
            if _finite(name, getattr(self, name)) < 0.0:
                raise SlungSimError(f"{name}={getattr(self, name)!r} must be >= 0")
        rate = _finite("initial_pitch_rate_rad_s", self.initial_pitch_rate_rad_s)
        angle = _finite("initial_pitch_rad", self.initial_pitch_rad)
        if not abs(angle) < 0.5 * math.pi:
            raise SlungSimError(f"initial_pitch_rad={angle!r} must be in (-pi/2, pi/2): the "
                                f"sling's angles are singular at pi/2")
        if self.locked and (angle != 0.0 or rate != 0.0):
            changed = [name for name, value in (("initial_pitch_rad", angle),
                                                ("initial_pitch_rate_rad_s", rate))
                       if value != 0.0]
            raise SlungSimError(f"pitch_mode=locked holds theta = 0, but {', '.join(changed)} "
                                f"is set: use pitch_mode:=free")

    @property
    def locked(self) -> bool:
        """True for ``pitch_mode: locked``."""
        return self.mode is PitchMode.LOCKED


def pitch_config_from_parameters(values: Mapping[str, Any]) -> PitchConfig:
    """Validate flat pitch parameters (missing ones take the defaults) into a PitchConfig.

    Raises
    ------
    SlungSimError
        For an unknown name, a wrong type or a bad value (one line naming it).
    """
    unknown = sorted(set(values) - set(PITCH_PARAMETER_NAMES))
    if unknown:
        raise SlungSimError(f"unknown pitch parameter(s) {unknown}; known: "
                            f"{list(PITCH_PARAMETER_NAMES)}")
    merged = {name: values.get(name, default) for name, (default, _) in PITCH_PARAMETERS.items()}
    mode = merged.pop("pitch_mode")
    if mode not in PITCH_PARAMETER_CHOICES["pitch_mode"]:
        raise SlungSimError(f"pitch_mode={mode!r} must be one of "
                            f"{list(PITCH_PARAMETER_CHOICES['pitch_mode'])}")
    numbers = {name: _finite(name, value) for name, value in merged.items()}
    return PitchConfig(mode=PitchMode(mode), **numbers)


def pitch_parameters(pitch: PitchConfig) -> dict[str, Any]:
    """The flat parameters of a PitchConfig, in file order."""
    return {"pitch_mode": pitch.mode.value, "drag_coefficient": pitch.drag_coefficient,
            "initial_pitch_rad": pitch.initial_pitch_rad,
            "initial_pitch_rate_rad_s": pitch.initial_pitch_rate_rad_s,
            "pitch_damping_n_m_s_per_rad": pitch.pitch_damping_n_m_s_per_rad}
