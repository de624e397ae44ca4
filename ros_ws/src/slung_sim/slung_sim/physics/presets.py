"""Experiment configuration: ExperimentConfig, ROS 2 parameter files, presets, Froude scaling.

One flat set of parameters, each name carrying its unit, describes an experiment; the
same names are the nodes' ROS parameters and the keys of the ROS 2 parameter files in
``slung_sim/config/``. The parameters, their units and defaults, and how the presets'
sling length and wall_derivative gain were chosen: docs/physics.md, "Parameters".
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

from slung_sim.errors import SlungSimError
from slung_sim.parameter_files import read_parameter_file
from slung_sim.physics.pendulum import load as load_module
from slung_sim.physics.walls.base import parse_wall_model_name
from slung_sim.physics.walls.force_laws import default_equivalent_radius_m

PathLike = str | Path

#: Forcing names accepted by ``forcing``.
FORCING_NAMES = ("none", "sine", "wall_derivative")

#: Unit conversions.
FOOT_M: float = 0.3048
INCH_M: float = 0.0254
POUND_KG: float = 0.45359237
MPH_M_S: float = 0.44704

#: Froude scale factor of the CONEX model.
CONEX_SCALE_FACTOR: float = 11.0
#: Full-scale CONEX: 8 ft long (along the stream), 6 ft wide, 6 ft high, 4352 lb.
CONEX_FULL_SCALE = {
    "box_length_m": 8.0 * FOOT_M,
    "box_width_m": 6.0 * FOOT_M,
    "box_height_m": 6.0 * FOOT_M,
    "mass_kg": 4352.0 * POUND_KG,
}
#: The paper's simulated roll frequency in the 42-inch tunnel [rad/s].
PAPER_SIMULATED_FREQUENCY_RAD_S: float = 4.51
#: The roll frequency the paper measured on video in the 42-inch tunnel [rad/s].
MEASURED_FREQUENCY_42IN_RAD_S: float = 3.7
#: Georgia Tech 42-inch tunnel: 42 in = 1.0668 m wide (the paper). The paper gives the
#: width only; the section is 42 x 42 in (issue 22), so 1.0668 m high.
TUNNEL_42_INCH = {"tunnel_width_m": 1.0668, "tunnel_height_m": 1.0668}
#: John J. Harper 7 x 9 ft tunnel: 9 ft = 2.7432 m wide, 7 ft = 2.1336 m high.
TUNNEL_HARPER_7X9 = {"tunnel_width_m": 2.7432, "tunnel_height_m": 2.1336}
#: Freestream of the presets: 15 mph, where the paper saw the 42-inch swing set in.
PRESET_FREESTREAM_SPEED_M_S: float = 15.0 * MPH_M_S
#: ISA sea-level density [kg/m^3].
ISA_SEA_LEVEL_DENSITY_KG_M3: float = 1.225


class FroudeScaling:
    """Convert between full scale and a model built at 1/n (Froude similarity).

    Length scales as n, mass as n^3, frequency as 1/sqrt(n), velocity as sqrt(n)
    (and so time as sqrt(n), area as n^2, force as n^3, inertia as n^5; angles and
    accelerations are unchanged). ``to_model`` divides by ``n**exponent``.

    Parameters
    ----------
    scale_factor : float
        n > 0 (11 for the CONEX model).
    """

    EXPONENTS: ClassVar[dict[str, float]] = {
        "length": 1.0, "area": 2.0, "volume": 3.0, "mass": 3.0, "force": 3.0,
        "inertia": 5.0, "time": 0.5, "frequency": -0.5, "velocity": 0.5,
        "acceleration": 0.0, "angle": 0.0,
    }

    def __init__(self, scale_factor: float) -> None:
        if isinstance(scale_factor, bool) or not (
                isinstance(scale_factor, (int, float)) and math.isfinite(scale_factor)
                and scale_factor > 0.0):
            raise SlungSimError(f"scale_factor={scale_factor!r} must be a finite number > 0")
        self.scale_factor = float(scale_factor)

    def _factor(self, quantity: str) -> float:
        try:
            factor: float = self.scale_factor ** self.EXPONENTS[quantity]
        except KeyError:
            raise SlungSimError(f"quantity={quantity!r} is not one of "
                                f"{sorted(self.EXPONENTS)}") from None
        return factor

    def to_model(self, full_scale_value: float, quantity: str) -> float:
        """Full-scale value -> model value."""
        return full_scale_value / self._factor(quantity)

    def to_full(self, model_value: float, quantity: str) -> float:
        """Model value -> full-scale value."""
        return model_value * self._factor(quantity)


def conex_model_box(scale_factor: float = CONEX_SCALE_FACTOR) -> dict[str, float]:
    """The CONEX box (dimensions [m] and mass [kg]) Froude-scaled by 1/n."""
    scaling = FroudeScaling(scale_factor)
    return {name: scaling.to_model(value, "mass" if name == "mass_kg" else "length")
            for name, value in CONEX_FULL_SCALE.items()}


def _conex_sling_length_m() -> float:
    box = conex_model_box()
    return load_module.sling_length_for_frequency(
        PAPER_SIMULATED_FREQUENCY_RAD_S, box["box_width_m"], box["box_height_m"])


#: The Case 4/5 wall_derivative gain of the presets [s]: the 42-inch preset's matched gain
#: with the ``paper`` walls (docs/physics.md, "Parameters"; a test recomputes it).
PRESET_FORCING_GAIN_S: float = 0.0506888263

_FLOAT_DEFAULTS: dict[str, float] = {
    **conex_model_box(),
    "sling_length_m": _conex_sling_length_m(),
    "inertia_about_pivot_kg_m2": 0.0,
    "damping_n_m_s_per_rad": 0.0,
    "gravity_m_s2": load_module.STANDARD_GRAVITY_M_S2,
    **TUNNEL_42_INCH,
    "box_rest_height_m": 0.0,
    "freestream_speed_m_s": PRESET_FREESTREAM_SPEED_M_S,
    "air_density_kg_m3": ISA_SEA_LEVEL_DENSITY_KG_M3,
    "equivalent_radius_m": 0.0,
    "forcing_amplitude_n": 0.02,
    "forcing_frequency_rad_s": 0.0,
    "forcing_phase_rad": 0.5 * math.pi,
    "forcing_gain_s": PRESET_FORCING_GAIN_S,
    "initial_angle_rad": math.radians(30.0),
    "initial_rate_rad_s": 0.0,
    "dt_s": 0.001,
    "duration_s": 50.0,
}
_STRING_DEFAULTS: dict[str, str] = {"wall_model": "paper", "forcing": "none"}

#: Every parameter name, in file order.
PARAMETER_NAMES = tuple(_FLOAT_DEFAULTS) + tuple(_STRING_DEFAULTS)


def _check_float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SlungSimError(f"{name}={value!r} must be a number")
    number = float(value)
    if not math.isfinite(number):
        raise SlungSimError(f"{name}={number!r} must be finite")
    return number


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """One validated experiment; the fields are the parameters (docs/physics.md, "Parameters").

    Build it with :meth:`from_parameters` (validates) rather than the constructor.
    """

    box_length_m: float = _FLOAT_DEFAULTS["box_length_m"]
    box_width_m: float = _FLOAT_DEFAULTS["box_width_m"]
    box_height_m: float = _FLOAT_DEFAULTS["box_height_m"]
    mass_kg: float = _FLOAT_DEFAULTS["mass_kg"]
    sling_length_m: float = _FLOAT_DEFAULTS["sling_length_m"]
    inertia_about_pivot_kg_m2: float = 0.0
    damping_n_m_s_per_rad: float = 0.0
    gravity_m_s2: float = _FLOAT_DEFAULTS["gravity_m_s2"]
    tunnel_width_m: float = _FLOAT_DEFAULTS["tunnel_width_m"]
    tunnel_height_m: float = _FLOAT_DEFAULTS["tunnel_height_m"]
    box_rest_height_m: float = 0.0
    freestream_speed_m_s: float = _FLOAT_DEFAULTS["freestream_speed_m_s"]
    air_density_kg_m3: float = _FLOAT_DEFAULTS["air_density_kg_m3"]
    equivalent_radius_m: float = 0.0
    forcing_amplitude_n: float = _FLOAT_DEFAULTS["forcing_amplitude_n"]
    forcing_frequency_rad_s: float = 0.0
    forcing_phase_rad: float = _FLOAT_DEFAULTS["forcing_phase_rad"]
    forcing_gain_s: float = _FLOAT_DEFAULTS["forcing_gain_s"]
    initial_angle_rad: float = _FLOAT_DEFAULTS["initial_angle_rad"]
    initial_rate_rad_s: float = 0.0
    dt_s: float = _FLOAT_DEFAULTS["dt_s"]
    duration_s: float = _FLOAT_DEFAULTS["duration_s"]
    wall_model: str = _STRING_DEFAULTS["wall_model"]
    forcing: str = _STRING_DEFAULTS["forcing"]

    # -- construction ----------------------------------------------------------------
    @classmethod
    def from_parameters(cls, params: Mapping[str, Any]) -> ExperimentConfig:
        """Validate flat parameters (missing ones take the defaults).

        Raises
        ------
        SlungSimError
            For an unknown name, a wrong type, a non-finite or out-of-range value, or an
            inconsistent geometry, with a message naming the parameter and its value.
        """
        if not isinstance(params, Mapping):
            raise SlungSimError(f"parameters must be a mapping, not {type(params).__name__}")
        unknown = sorted(set(params) - set(PARAMETER_NAMES))
        if unknown:
            raise SlungSimError(f"unknown parameter(s) {unknown}; known: {list(PARAMETER_NAMES)}")
        values: dict[str, Any] = {}
        for name, default in _FLOAT_DEFAULTS.items():
            values[name] = _check_float(name, params.get(name, default))
        for name, text_default in _STRING_DEFAULTS.items():
            text = params.get(name, text_default)
            if not isinstance(text, str):
                raise SlungSimError(f"{name}={text!r} must be a string")
            values[name] = text.strip()
        _validate(values)
        return cls(**values)

    def to_parameters(self) -> dict[str, Any]:
        """The flat parameter dict (every name), as the nodes declare them."""
        return {name: getattr(self, name) for name in PARAMETER_NAMES}

    def replace(self, **changes: Any) -> ExperimentConfig:
        """A validated copy with some parameters changed."""
        return ExperimentConfig.from_parameters({**self.to_parameters(), **changes})

    # -- derived quantities ----------------------------------------------------------
    @property
    def centre_distance_m(self) -> float:
        """Pivot to box centre, l [m]."""
        return load_module.centre_distance_m(self.sling_length_m, self.box_height_m)

    @property
    def resolved_inertia_about_pivot_kg_m2(self) -> float:
        """I_P [kg m^2]: the given one, or from the geometry when 0."""
        if self.inertia_about_pivot_kg_m2 > 0.0:
            return self.inertia_about_pivot_kg_m2
        return load_module.inertia_about_pivot_kg_m2(
            self.mass_kg, self.box_width_m, self.box_height_m, self.centre_distance_m)

    @property
    def resolved_equivalent_radius_m(self) -> float:
        """Doublet radius a [m]: the given one, or ``sqrt(L w / pi)`` when 0."""
        if self.equivalent_radius_m > 0.0:
            return self.equivalent_radius_m
        return float(default_equivalent_radius_m(self.box_length_m, self.box_width_m))

    @property
    def pendulum(self) -> load_module.PendulumParameters:
        """The equation-of-motion parameters."""
        return load_module.PendulumParameters(
            mass_kg=self.mass_kg, centre_distance_m=self.centre_distance_m,
            inertia_about_pivot_kg_m2=self.resolved_inertia_about_pivot_kg_m2,
            damping_n_m_s_per_rad=self.damping_n_m_s_per_rad, gravity_m_s2=self.gravity_m_s2)

    @property
    def small_angle_frequency_rad_s(self) -> float:
        """``sqrt(m g l / I_P)`` [rad/s]."""
        return self.pendulum.small_angle_frequency_rad_s

    @property
    def reference_area_m2(self) -> float:
        """A_ref, the face that looks at a wall, ``L H`` [m^2]."""
        return self.box_length_m * self.box_height_m

    @property
    def planform_area_m2(self) -> float:
        """``L w`` [m^2]."""
        return self.box_length_m * self.box_width_m

    @property
    def flatness(self) -> float:
        """The paper's eq. 8, ``A_ref / planform = H / w`` [-]."""
        return self.reference_area_m2 / self.planform_area_m2

    @property
    def wall_model_code(self) -> int:
        """WallForce.msg MODEL_* code of ``wall_model``."""
        return parse_wall_model_name(self.wall_model)[0]

    @property
    def max_lateral_offset_m(self) -> float:
        """Largest |y| before the box touches a wall, ``h/2 - w/2`` [m]."""
        return 0.5 * (self.tunnel_width_m - self.box_width_m)

    @property
    def step_count(self) -> int:
        """Steps in a run, ``round(duration_s / dt_s)``."""
        return round(self.duration_s / self.dt_s)


#: Parameters that must be > 0.
POSITIVE_PARAMETERS: tuple[str, ...] = (
    "box_length_m", "box_width_m", "box_height_m", "mass_kg", "sling_length_m",
    "gravity_m_s2", "tunnel_width_m", "air_density_kg_m3", "dt_s", "duration_s")
#: Parameters that must be >= 0 (0 means "not known" or "derive it", see the table).
NON_NEGATIVE_PARAMETERS: tuple[str, ...] = (
    "inertia_about_pivot_kg_m2", "damping_n_m_s_per_rad", "tunnel_height_m",
    "box_rest_height_m", "freestream_speed_m_s", "equivalent_radius_m", "forcing_frequency_rad_s")


def _validate(v: dict[str, Any]) -> None:
    for name in POSITIVE_PARAMETERS:
        if v[name] <= 0.0:
            raise SlungSimError(f"{name}={v[name]!r} must be > 0")
    for name in NON_NEGATIVE_PARAMETERS:
        if v[name] < 0.0:
            raise SlungSimError(f"{name}={v[name]!r} must be >= 0")
    if v["box_width_m"] >= v["tunnel_width_m"]:
        raise SlungSimError(f"box_width_m={v['box_width_m']!r} does not fit in "
                            f"tunnel_width_m={v['tunnel_width_m']!r}")
    if 0.0 < v["tunnel_height_m"] <= v["box_height_m"]:
        raise SlungSimError(f"box_height_m={v['box_height_m']!r} does not fit in "
                            f"tunnel_height_m={v['tunnel_height_m']!r}")
    rest = v["box_rest_height_m"]
    if rest > 0.0 and v["tunnel_height_m"] > 0.0 and not (
            0.5 * v["box_height_m"] < rest < v["tunnel_height_m"] - 0.5 * v["box_height_m"]):
        raise SlungSimError(
            f"box_rest_height_m={rest!r} puts the box (box_height_m={v['box_height_m']!r}) "
            f"through the floor or the ceiling of tunnel_height_m={v['tunnel_height_m']!r}")
    if v["wall_model"] == "closed" and v["tunnel_height_m"] <= 0.0:
        raise SlungSimError("wall_model=closed needs tunnel_height_m > 0 (floor to ceiling); "
                            "tunnel_height_m=0.0 means not known: set it, or use a 2-D wall "
                            "model")
    centre = load_module.centre_distance_m(v["sling_length_m"], v["box_height_m"])
    geometric_minimum = v["mass_kg"] * centre ** 2
    if 0.0 < v["inertia_about_pivot_kg_m2"] < geometric_minimum:
        raise SlungSimError(
            f"inertia_about_pivot_kg_m2={v['inertia_about_pivot_kg_m2']!r} is below m l^2 = "
            f"{geometric_minimum!r}, impossible for a body whose centre is {centre!r} m "
            f"from the pivot")
    if v["duration_s"] < v["dt_s"]:
        raise SlungSimError(f"duration_s={v['duration_s']!r} is shorter than dt_s={v['dt_s']!r}")
    if abs(v["initial_angle_rad"]) >= 0.5 * math.pi:
        raise SlungSimError(f"initial_angle_rad={v['initial_angle_rad']!r} must be within "
                            f"+-pi/2 (the load below the pivot)")
    offset = centre * math.sin(v["initial_angle_rad"])
    gap = 0.5 * (v["tunnel_width_m"] - v["box_width_m"])
    if abs(offset) >= gap:
        raise SlungSimError(
            f"initial_angle_rad={v['initial_angle_rad']!r} puts the box in the wall: its centre "
            f"is at y={offset:.6g} m, beyond the {gap:.6g} m a box {v['box_width_m']!r} m wide "
            f"has in a tunnel {v['tunnel_width_m']!r} m wide")
    parse_wall_model_name(v["wall_model"])
    if v["forcing"] not in FORCING_NAMES:
        raise SlungSimError(f"forcing={v['forcing']!r} is not one of {'|'.join(FORCING_NAMES)}")


# -- parameter files -----------------------------------------------------------------
def load_parameter_file(path: PathLike) -> dict[str, Any]:
    """Read a ROS 2 parameter file and return its flat parameters.

    The ``<node or /**>: ros__parameters:`` wrapper is stripped; when several node
    sections are present they are merged in file order. Only the names of
    :data:`PARAMETER_NAMES` are accepted.

    Raises
    ------
    SlungSimError
        If the file is missing, is not YAML, lacks the wrapper, or has an unknown name.
    """
    return read_parameter_file(path, PARAMETER_NAMES, SlungSimError)


def format_parameter_file(params: Mapping[str, Any], header: str = "") -> str:
    """A ROS 2 parameter file (``/**: ros__parameters:``) for flat parameters.

    Floats keep a decimal point and full precision, so ROS types them as doubles.
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += ["/**:", "  ros__parameters:"]
    for name, value in params.items():
        if isinstance(value, str):
            lines.append(f"    {name}: '{value}'")
        else:
            lines.append(f"    {name}: {float(value)!r}")
    return "\n".join(lines) + "\n"


def _config_directories() -> list[Path]:
    """Where presets may live: the installed share dir, then the source tree."""
    directories: list[Path] = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        # Not installed, or no AMENT_PREFIX_PATH (a plain source checkout).
        with contextlib.suppress(PackageNotFoundError, LookupError, OSError, ValueError):
            directories.append(Path(get_package_share_directory("slung_sim")) / "config")
    except ImportError:
        pass
    module_dir = Path(__file__).resolve().parent
    # Source tree: ros_ws/src/slung_sim/slung_sim/physics/presets.py -> ros_ws/src/slung_sim/config
    directories.append(module_dir.parents[1] / "config")
    # Installed without an ament index: <prefix>/lib/pythonX.Y/site-packages/slung_sim/physics
    for parent in module_dir.parents:
        if parent.name == "lib":
            directories.append(parent.parent / "share" / "slung_sim" / "config")
            break
    return directories


def preset_path(name: str) -> Path:
    """Path of ``config/<name>.yaml`` (installed share dir first, then the source tree).

    Raises
    ------
    SlungSimError
        If no such preset exists, naming the places searched and the presets found.
    """
    if not isinstance(name, str) or not name or "/" in name:
        raise SlungSimError(f"preset name={name!r} must be a bare file stem such as 'conex_42in'")
    stem = name[:-5] if name.endswith(".yaml") else name
    directories = _config_directories()
    for directory in directories:
        candidate = directory / f"{stem}.yaml"
        if candidate.is_file():
            return candidate
    available = sorted({p.stem for d in directories if d.is_dir() for p in d.glob("*.yaml")})
    raise SlungSimError(f"preset {name!r} not found in {[str(d) for d in directories]}; "
                        f"available: {available}")


def load_preset(name_or_path: PathLike) -> ExperimentConfig:
    """An ExperimentConfig from a preset name (``conex_42in``) or a parameter-file path."""
    candidate = Path(name_or_path)
    path = candidate if candidate.suffix == ".yaml" and candidate.is_file() \
        else preset_path(str(name_or_path))
    return ExperimentConfig.from_parameters(load_parameter_file(path))


def preset_parameters(tunnel: Mapping[str, float]) -> dict[str, Any]:
    """The presets' parameters, built in Python: the CONEX model in ``tunnel``.

    ``preset_parameters(TUNNEL_42_INCH)`` and ``preset_parameters(TUNNEL_HARPER_7X9)``
    are what ``conex_42in.yaml`` and ``conex_harper_7x9.yaml`` hold.
    """
    return {**_FLOAT_DEFAULTS, **_STRING_DEFAULTS, **tunnel}
