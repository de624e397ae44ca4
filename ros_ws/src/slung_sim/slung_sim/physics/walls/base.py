"""The wall models' contract: codes, geometry, the WallForce result and the WallModel base.

What every wall model shares and what a new one must provide (:class:`WallModel`'s
numbered list), apart from the models themselves (:mod:`slung_sim.physics.walls.models`),
so that a model built elsewhere (``section``, ``closed``) imports the base without a
cycle. The codes are WallForce.msg's MODEL_* constants.
"""
from __future__ import annotations

import abc
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray, FloatOrArray
from slung_sim.physics.walls.force_laws import (
    ForceAndStiffness,
)

#: Model codes, as in WallForce.msg.
MODEL_NONE: int = 0
MODEL_PAPER: int = 1
MODEL_IMAGES: int = 2
MODEL_IMAGES_TRUNCATED: int = 3
#: The box's own section, exact potential flow (walls_section); not yet in WallForce.msg.
MODEL_SECTION: int = 4
#: The closed rectangular section (walls.closed), locked yaw and pitch; not yet in
#: WallForce.msg.
MODEL_CLOSED: int = 5

#: Largest N accepted in ``images-N``.
MAX_IMAGE_COUNT: int = 100_000

_GAUSS_LEGENDRE = np.polynomial.legendre.leggauss(64)
_TRUNCATED_PATTERN = re.compile(r"^images-(\d+)$")


class WallSetup(Protocol):
    """What a wall model reads from a configuration (ExperimentConfig has it all).

    A Protocol rather than ExperimentConfig itself: presets.py builds on this module, so
    this module cannot import it without a cycle.
    """

    @property
    def tunnel_width_m(self) -> float: ...
    @property
    def box_length_m(self) -> float: ...
    @property
    def box_width_m(self) -> float: ...
    @property
    def box_height_m(self) -> float: ...
    @property
    def resolved_equivalent_radius_m(self) -> float: ...
    @property
    def freestream_speed_m_s(self) -> float: ...
    @property
    def air_density_kg_m3(self) -> float: ...
    @property
    def centre_distance_m(self) -> float: ...


#: Columns of :meth:`WallModel.kernel_coefficients`.
KERNEL_COEFFICIENT_COUNT: int = 5


def coefficient_rows(*columns: FloatOrArray) -> FloatArray:
    """Stack per-configuration constants (floats or arrays) into kernel rows."""
    arrays = np.broadcast_arrays(*[np.atleast_1d(np.asarray(c, dtype=float)) for c in columns])
    rows = np.zeros((arrays[0].size, KERNEL_COEFFICIENT_COUNT))
    for index, column in enumerate(arrays):
        rows[:, index] = column.ravel()
    return rows


def parse_wall_model_name(name: object) -> tuple[int, int]:
    """Check a wall-model name and return ``(model_code, image_count)``.

    Parameters
    ----------
    name : str
        ``"none"``, ``"paper"``, ``"images"``, ``"section"``, ``"closed"`` or
        ``"images-N"`` with N a positive even integer up to :data:`MAX_IMAGE_COUNT`.

    Returns
    -------
    tuple of int
        The WallForce.msg model code and the number of images (0 for the closed form
        and for ``none``; 2 for ``paper``).

    Raises
    ------
    SlungSimError
        For anything else, naming the value.
    """
    if not isinstance(name, str):
        raise SlungSimError(f"wall_model={name!r} must be a string: "
                            f"none|paper|images|images-N|section|closed")
    if name == "none":
        return MODEL_NONE, 0
    if name == "paper":
        return MODEL_PAPER, 2
    if name == "images":
        return MODEL_IMAGES, 0
    if name == "section":
        return MODEL_SECTION, 0
    if name == "closed":
        return MODEL_CLOSED, 0
    match = _TRUNCATED_PATTERN.match(name)
    if match:
        count = int(match.group(1))
        if count < 2 or count % 2 or count > MAX_IMAGE_COUNT:
            raise SlungSimError(
                f"wall_model={name!r}: N must be an even number of images from 2 to "
                f"{MAX_IMAGE_COUNT}, so that both walls get the same images")
        return MODEL_IMAGES_TRUNCATED, count
    raise SlungSimError(f"wall_model={name!r} is not one of "
                        f"none|paper|images|images-N|section|closed")


@dataclass(frozen=True)
class WallForceResult:
    """What the walls do to the load at one swing angle; mirrors WallForce.msg.

    Attributes
    ----------
    lateral_force_n : float
        Lateral force on the load along +y [N].
    pivot_moment_n_m : float
        ``l cos(theta) F``, about +x, positive drives theta up [N m].
    positive_wall_force_n, negative_wall_force_n : float
        Parts of the force due to the images behind the +h/2 and -h/2 walls [N];
        they sum to ``lateral_force_n``.
    image_positions_m : ndarray, shape (n_images,)
        Lateral positions of the images used [m]; for the closed form, the nearest
        image behind each wall, negative-wall image first.
    blockage_velocity_ratio : float
        Solid-blockage ratio (U_local - U) / U at the body [-]; NaN if undefined.
    stiffness_n_per_m : float
        dF/dy [N/m]; positive near the centre (the walls are a negative spring).
    model_code : int
        WallForce.msg MODEL_* constant.
    model_name : str
        The name the model was made from.
    image_count : int
        Number of images summed; 0 for the closed form [-].
    lateral_offset_m : float
        The body-centre offset y the force was computed at [m].
    """

    lateral_force_n: float
    pivot_moment_n_m: float
    positive_wall_force_n: float
    negative_wall_force_n: float
    image_positions_m: FloatArray
    blockage_velocity_ratio: float
    stiffness_n_per_m: float
    model_code: int
    model_name: str
    image_count: int
    lateral_offset_m: float = 0.0


@dataclass(frozen=True)
class WallGeometry:
    """Inputs every wall model needs; floats, or arrays of one shape for a batch.

    Attributes
    ----------
    tunnel_width_m : float or ndarray
        h, wall to wall [m].
    box_length_m, box_width_m, box_height_m : float or ndarray
        L (along x), w (along y), H [m].
    equivalent_radius_m : float or ndarray
        a, the doublet's equivalent radius [m].
    freestream_speed_m_s : float or ndarray
        U [m/s].
    air_density_kg_m3 : float or ndarray
        rho [kg/m^3].
    centre_distance_m : float or ndarray
        l, pivot to box centre [m].
    tunnel_height_m : float or ndarray
        Floor to ceiling [m]; 0 = not known (only ``closed`` reads it).
    box_rest_height_m : float or ndarray
        Box centre above the floor at rest [m]; 0 = mid-height (only ``closed``).
    """

    tunnel_width_m: FloatOrArray
    box_length_m: FloatOrArray
    box_width_m: FloatOrArray
    box_height_m: FloatOrArray
    equivalent_radius_m: FloatOrArray
    freestream_speed_m_s: FloatOrArray
    air_density_kg_m3: FloatOrArray
    centre_distance_m: FloatOrArray
    tunnel_height_m: FloatOrArray = 0.0
    box_rest_height_m: FloatOrArray = 0.0

    @classmethod
    def from_config(cls, config: WallSetup) -> WallGeometry:
        """Take the geometry from an ExperimentConfig (or anything with its attributes)."""
        return cls(
            tunnel_width_m=float(config.tunnel_width_m),
            box_length_m=float(config.box_length_m),
            box_width_m=float(config.box_width_m),
            box_height_m=float(config.box_height_m),
            equivalent_radius_m=float(config.resolved_equivalent_radius_m),
            freestream_speed_m_s=float(config.freestream_speed_m_s),
            air_density_kg_m3=float(config.air_density_kg_m3),
            centre_distance_m=float(config.centre_distance_m),
            tunnel_height_m=float(getattr(config, "tunnel_height_m", 0.0)),
            box_rest_height_m=float(getattr(config, "box_rest_height_m", 0.0)),
        )

    @classmethod
    def stack(cls, configs: Sequence[WallSetup]) -> WallGeometry:
        """One geometry whose fields are arrays of shape (n_configs,), for a batch."""
        singles = [cls.from_config(config) for config in configs]
        return cls(**{item.name: np.array([getattr(single, item.name) for single in singles])
                      for item in fields(cls)})

    @property
    def doublet_strength_m3_s(self) -> FloatOrArray:
        """mu = U a^2 per unit span [m^3/s]."""
        return self.freestream_speed_m_s * self.equivalent_radius_m ** 2


class WallParts(NamedTuple):
    """The parts of the wall force at one offset that WallForce.msg carries."""

    #: Part due to the images behind the +h/2 wall [N].
    positive_wall_force_n: float
    #: Part due to the images behind the -h/2 wall [N].
    negative_wall_force_n: float
    #: Lateral positions of the images used [m].
    image_positions_m: FloatArray
    #: Solid-blockage ratio (U_local - U) / U at the body [-]; NaN if the model has none.
    blockage_velocity_ratio: float


class WallModel(abc.ABC):
    """Base of the wall models: the walls' force on the load at a lateral offset.

    A subclass must provide:

    1. ``code``, a class attribute: its WallForce.msg ``MODEL_*`` constant, also the key
       of its compiled law in ``batch_kernel.WALL_LAWS``.
    2. ``force_and_stiffness(lateral_offset_m) -> (F, dF/dy)``: the lateral force [N]
       along +y and its derivative [N/m] at body offset(s) y [m]. A float offset with a
       float geometry gives floats (the stepper's hot loop: no numpy there); arrays
       broadcast against the geometry's arrays (a batch). It must not raise for any
       offset inside the tunnel.
    3. ``_details(lateral_offset_m) -> WallParts`` at one float offset: the force split
       by wall (the parts sum to F), the image positions and the blockage ratio.
    4. ``kernel_coefficients()`` if its force law takes more than the tunnel width: the
       law's arguments after the offset, one row per configuration, in the order the
       compiled law in batch_kernel.py reads them.
    5. Optionally ``potential_energy_j(lateral_offset_m)`` in closed form; the default
       integrates ``force_and_stiffness`` by Gauss-Legendre quadrature.

    :meth:`evaluate` (the WallForce message) and :meth:`evaluate_many` are built on these
    and are not overridden. The physics of each model: docs/physics.md, "Wall models".

    Parameters
    ----------
    geometry : WallGeometry
        Floats for :meth:`evaluate`; arrays of one shape also work with
        :meth:`force_and_stiffness` and :meth:`evaluate_many` (the batch stepper).
    name : str
        The model's name (as parsed by :func:`parse_wall_model_name`).
    """

    code: int = MODEL_NONE

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        self.geometry = geometry
        self.name = name
        self.image_count = parse_wall_model_name(name)[1]

    # -- vectorized core -------------------------------------------------------------
    @abc.abstractmethod
    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        """Lateral force F [N] and dF/dy [N/m] at body offset(s) y; broadcasts."""

    def kernel_coefficients(self) -> FloatArray:
        """The force law's constants, one row per configuration, for batch_kernel.

        Returns
        -------
        ndarray, shape (n_configs, KERNEL_COEFFICIENT_COUNT)
            The law's arguments after the offset, in order, zero-padded.
        """
        return coefficient_rows(self.geometry.tunnel_width_m)

    @abc.abstractmethod
    def _details(self, lateral_offset_m: float) -> WallParts:
        """The force split by wall, the image positions and the blockage at one offset."""

    def evaluate_many(self, swing_angle_rad: FloatOrArray) -> ForceAndStiffness:
        """Vectorized ``(lateral_force_n, stiffness_n_per_m)`` at swing angles [rad]."""
        return self.force_and_stiffness(self.geometry.centre_distance_m * np.sin(swing_angle_rad))

    # -- scalar, message-shaped ------------------------------------------------------
    def evaluate(self, swing_angle_rad: float) -> WallForceResult:
        """Everything WallForce.msg carries, at one swing angle.

        Parameters
        ----------
        swing_angle_rad : float
            theta [rad]; the body centre is at ``y = l sin(theta)``.

        Raises
        ------
        SlungSimError
            If the angle is not finite or puts the body centre outside the tunnel.
        """
        angle = float(swing_angle_rad)
        if not math.isfinite(angle):
            raise SlungSimError(f"swing_angle_rad={swing_angle_rad!r} is not finite")
        length = float(self.geometry.centre_distance_m)
        offset = length * math.sin(angle)
        half_width = 0.5 * float(self.geometry.tunnel_width_m)
        if abs(offset) >= half_width:
            raise SlungSimError(
                f"swing_angle_rad={angle!r} puts the load centre at y={offset!r} m, outside "
                f"the tunnel walls at +-{half_width!r} m")
        force_value, stiffness = self.force_and_stiffness(offset)
        force = float(force_value)
        positive, negative, positions, blockage = self._details(offset)
        return WallForceResult(
            lateral_force_n=force,
            pivot_moment_n_m=length * math.cos(angle) * force,
            positive_wall_force_n=float(positive),
            negative_wall_force_n=float(negative),
            image_positions_m=np.asarray(positions, dtype=float),
            blockage_velocity_ratio=float(blockage),
            stiffness_n_per_m=float(stiffness),
            model_code=self.code,
            model_name=self.name,
            image_count=self.image_count,
            lateral_offset_m=offset,
        )

    def potential_energy_j(self, lateral_offset_m: npt.ArrayLike) -> FloatOrArray:
        """The walls' potential ``V(y) = -int_0^y F dy`` [J]; broadcasts over y.

        By 64-point Gauss-Legendre quadrature here: F is analytic on [0, y] for any body
        that does not touch a wall, so the rule is accurate to rounding.
        """
        y = np.asarray(lateral_offset_m, dtype=float)
        nodes, weights = _GAUSS_LEGENDRE
        points = 0.5 * y[..., None] * (nodes + 1.0)
        force, _ = self.force_and_stiffness(points)
        value: FloatArray = -0.5 * y * np.sum(weights * force, axis=-1)
        return float(value) if value.ndim == 0 else value

    def _nearest_images(self, offset: float) -> FloatArray:
        width = float(self.geometry.tunnel_width_m)
        return np.array([-width - offset, width - offset])
