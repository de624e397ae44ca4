"""Wall aerodynamics: the lateral force the tunnel walls put on the swinging load.

:func:`make_wall_model` makes one of the models by name: ``none`` (code 0), ``paper``
(code 1, the paper's model as written), ``images`` (code 2, the exact infinite image
series of a 2-D doublet between parallel walls, in closed form), ``images-N`` (code 3,
its first N images), ``section`` (code 4, the box's own section between the walls) and
``closed`` (code 5, the closed rectangular section in 3-D: side walls, floor and
ceiling; :mod:`slung_sim.physics.walls.closed`). The codes are WallForce.msg's MODEL_*
constants (4 and 5 not yet there). The force laws
themselves are in :mod:`slung_sim.physics.walls.force_laws`, shared with the batch kernel.
Frame, signs, the equivalent radius and every derivation: docs/physics.md, "Wall models".
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields
from typing import cast

import numpy as np
import numpy.typing as npt
import scipy.special

from slung_sim.physics.arrays import FloatArray, FloatOrArray
from slung_sim.physics.walls.base import (
    MODEL_CLOSED,
    MODEL_IMAGES,
    MODEL_IMAGES_TRUNCATED,
    MODEL_NONE,
    MODEL_PAPER,
    MODEL_SECTION,
    WallGeometry,
    WallModel,
    WallParts,
    WallSetup,
    coefficient_rows,
    parse_wall_model_name,
)
from slung_sim.physics.walls.closed.section_model import (
    ClosedLawSet,
    ClosedLockedLaw,
    ClosedSetup,
    make_closed_section,
)
from slung_sim.physics.walls.force_laws import (
    ForceAndStiffness,
    image_positions_m,
    image_series_force_and_stiffness,
    paper_force_and_stiffness,
    truncated_images_force_and_stiffness,
)
from slung_sim.physics.walls.section.wall_model import SectionLaw


class NoWalls(WallModel):
    """``none``: no walls, no force, no blockage."""

    code = MODEL_NONE

    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        zero = np.zeros_like(np.asarray(lateral_offset_m, dtype=float))
        return (zero, zero) if zero.ndim else (0.0, 0.0)

    def _details(self, lateral_offset_m: float) -> WallParts:
        return WallParts(0.0, 0.0, np.empty(0), 0.0)

    def potential_energy_j(self, lateral_offset_m: npt.ArrayLike) -> FloatOrArray:
        zero = np.zeros_like(np.asarray(lateral_offset_m, dtype=float))
        return zero if zero.ndim else 0.0


class PaperWalls(WallModel):
    """``paper``: face dynamic pressures from a doublet and two mirror doublets."""

    code = MODEL_PAPER

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        super().__init__(geometry, name)
        # Constants of the formulas, computed once (arrays of them for a batch).
        self._k = geometry.doublet_strength_m3_s
        self._half_box = 0.5 * geometry.box_width_m
        self._own = geometry.freestream_speed_m_s + self._k / (self._half_box * self._half_box)
        self._half_rho_area = 0.5 * geometry.air_density_kg_m3 * geometry.box_length_m \
            * geometry.box_height_m

    def _face_terms(self, c: float) -> list[FloatOrArray]:
        """k/d^2 from each image at each face (see :func:`paper_force_and_stiffness`)."""
        k, half_box = self._k, self._half_box
        toward_positive = self.geometry.tunnel_width_m - 2.0 * c
        toward_negative = self.geometry.tunnel_width_m + 2.0 * c
        return [k / distance ** 2 for distance in (
            toward_positive - half_box, toward_positive + half_box,
            toward_negative + half_box, toward_negative - half_box)]

    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        return paper_force_and_stiffness(lateral_offset_m, self.geometry.tunnel_width_m,
                                         self._half_box, self._k, self._own,
                                         self._half_rho_area)

    def kernel_coefficients(self) -> FloatArray:
        return coefficient_rows(self.geometry.tunnel_width_m, self._half_box, self._k,
                                 self._own, self._half_rho_area)

    def _details(self, lateral_offset_m: float) -> WallParts:
        pp, pm, np_, nm = self._face_terms(lateral_offset_m)
        v_sum = 2.0 * self._own + pp + np_ + pm + nm
        positive = self._half_rho_area * v_sum * (pp - pm)
        negative = self._half_rho_area * v_sum * (np_ - nm)
        return WallParts(float(positive), float(negative),
                         self._nearest_images(lateral_offset_m), math.nan)

_ZETA_3: float = float(scipy.special.zeta(3.0))


class ImageSeriesWalls(WallModel):
    """``images``: the infinite image series in closed form, Lagally force."""

    code = MODEL_IMAGES

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        super().__init__(geometry, name)
        h = geometry.tunnel_width_m
        # H pi rho mu^2, and the force and stiffness coefficients, computed once.
        self._span_scale = geometry.box_height_m * math.pi * geometry.air_density_kg_m3 \
            * geometry.doublet_strength_m3_s ** 2
        self._pi_over_h = math.pi / h
        self._force_coefficient = self._span_scale * math.pi ** 3 / (2.0 * h ** 3)
        self._stiffness_coefficient = self._span_scale * math.pi ** 4 / (2.0 * h ** 4)
        self._scalar = isinstance(h, float)

    def _scale(self) -> tuple[FloatOrArray, FloatOrArray]:
        return self._span_scale, self.geometry.tunnel_width_m

    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        # math for one float (the stepper's hot loop), numpy for arrays (the batch).
        argument = self._pi_over_h * lateral_offset_m
        if self._scalar and isinstance(lateral_offset_m, float) and isinstance(argument, float):
            tangent: FloatOrArray = math.tan(argument)
        else:
            tangent = np.tan(argument)
        return image_series_force_and_stiffness(tangent, self._force_coefficient,
                                                self._stiffness_coefficient)

    def kernel_coefficients(self) -> FloatArray:
        return coefficient_rows(self._pi_over_h, self._force_coefficient,
                                 self._stiffness_coefficient)

    def blockage_velocity_ratio(self, lateral_offset_m: FloatOrArray) -> FloatOrArray:
        """(pi^2 a^2 / (4 h^2)) (1/3 + sec^2(pi c / h)) [-]; broadcasts."""
        g = self.geometry
        h = g.tunnel_width_m
        x = math.pi * lateral_offset_m / h
        if isinstance(lateral_offset_m, float) and isinstance(h, float) and isinstance(x, float):
            cosine: FloatOrArray = math.cos(x)
        else:
            cosine = np.cos(x)
        return (math.pi ** 2 * g.equivalent_radius_m ** 2 / (4.0 * h ** 2)) \
            * (1.0 / 3.0 + 1.0 / cosine ** 2)

    def wall_parts(self, lateral_offset_m: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray]:
        """(F_+, F_-) [N], the series split by wall (Hurwitz zeta); broadcasts."""
        span_scale, h = self._scale()
        coefficient = span_scale / (2.0 * h ** 3)
        ratio = lateral_offset_m / h
        # -psi''(q) / 2 = sum_{n>=0} (n + q)^-3 is the Hurwitz zeta function zeta(3, q).
        positive = coefficient * (_ZETA_3 + scipy.special.zeta(3.0, 0.5 - ratio))
        negative = -coefficient * (_ZETA_3 + scipy.special.zeta(3.0, 0.5 + ratio))
        return positive, negative

    def _details(self, lateral_offset_m: float) -> WallParts:
        positive, negative = self.wall_parts(lateral_offset_m)
        return WallParts(float(positive), float(negative), self._nearest_images(lateral_offset_m),
                         float(self.blockage_velocity_ratio(lateral_offset_m)))

    def potential_energy_j(self, lateral_offset_m: npt.ArrayLike) -> FloatOrArray:
        span_scale, h = self._scale()
        value = -span_scale * math.pi ** 2 * np.tan(math.pi * np.asarray(lateral_offset_m) / h) \
            ** 2 / (4.0 * h ** 2)
        return float(value) if np.ndim(value) == 0 else value


class TruncatedImageWalls(WallModel):
    """``images-N``: the first N images summed term by term."""

    code = MODEL_IMAGES_TRUNCATED

    def _pair_constant(self) -> FloatOrArray:
        g = self.geometry
        return 4.0 * math.pi * g.air_density_kg_m3 * g.doublet_strength_m3_s ** 2 * g.box_height_m

    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        return truncated_images_force_and_stiffness(
            lateral_offset_m, self.geometry.tunnel_width_m, self._pair_constant(),
            self.image_count)

    def kernel_coefficients(self) -> FloatArray:
        return coefficient_rows(self.geometry.tunnel_width_m, self._pair_constant())

    def _details(self, lateral_offset_m: float) -> WallParts:
        c = float(lateral_offset_m)
        positions = image_positions_m(c, self.geometry.tunnel_width_m, self.image_count)
        distances = positions - c
        terms = self._pair_constant() / distances ** 3
        positive = float(np.sum(terms[distances > 0.0]))
        negative = float(np.sum(terms[distances < 0.0]))
        blockage = float(np.sum(self.geometry.equivalent_radius_m ** 2 / distances ** 2))
        return WallParts(positive, negative, positions, blockage)


class SectionWalls(WallModel):
    """``section``: the box's rectangular section between the walls, exact potential flow.

    The force is ``pi rho U^2 H dG/dc`` at yaw 0 from the section's table (built once
    per geometry and cached; :mod:`slung_sim.physics.walls.section`); the potential is
    the base class's quadrature of F. The force is not split by wall (NaN parts) and
    there are no images to list; the blockage is the table's.
    """

    code = MODEL_SECTION

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        super().__init__(geometry, name)
        g = geometry
        self.law = SectionLaw(g.tunnel_width_m, g.box_length_m, g.box_width_m, g.box_height_m,
                              g.freestream_speed_m_s, g.air_density_kg_m3)

    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        return self.law.force_and_stiffness(lateral_offset_m)

    def kernel_coefficients(self) -> FloatArray:
        return coefficient_rows(*self.law.kernel_columns())

    def _details(self, lateral_offset_m: float) -> WallParts:
        return WallParts(math.nan, math.nan, np.empty(0),
                         self.law.blockage_velocity_ratio(lateral_offset_m))


class ClosedWalls(WallModel):
    """``closed``: side walls, floor and ceiling; the box upright, yaw 0, at rest height.

    The lateral force of :class:`~slung_sim.physics.walls.closed.section_model.ClosedSection`
    at the swing's offset with ``rise = 0`` and yaw 0, held as the ``section`` model's
    compiled series (:class:`~slung_sim.physics.walls.closed.section_model.ClosedLockedLaw`,
    within 1e-10 of the section's force up to 1e-4 w of contact), so that the stepper and
    a batch run the same arithmetic; the potential is the section's own. The box's rise
    with the swing and the vertical force belong to the 3-D model (physics/spatial). The
    force is not split by wall (NaN parts) and there are no images to list.
    """

    code = MODEL_CLOSED

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        super().__init__(geometry, name)
        columns = {item.name: np.atleast_1d(np.asarray(getattr(geometry, item.name), dtype=float))
                   for item in fields(WallGeometry)}
        shape = np.shape(geometry.tunnel_width_m)
        count = int(np.prod(shape)) if shape else 1
        broadcast = {key: np.broadcast_to(value, (count,)) for key, value in columns.items()}
        self.sections = [make_closed_section(cast(ClosedSetup, _GeometryRow(
            {key: float(value[i]) for key, value in broadcast.items()}))) for i in range(count)]
        self.law = ClosedLawSet([ClosedLockedLaw(section) for section in self.sections])
        self._shape = shape

    def force_and_stiffness(self, lateral_offset_m: FloatOrArray) -> ForceAndStiffness:
        laws = self.law.laws
        if not self._shape and isinstance(lateral_offset_m, float):
            return laws[0].force_and_stiffness(lateral_offset_m)
        offsets = np.asarray(lateral_offset_m, dtype=float)
        index = np.arange(len(laws)).reshape(self._shape)
        offsets, index = np.broadcast_arrays(offsets, index)
        force = np.empty(offsets.shape)
        stiffness = np.empty(offsets.shape)
        for at in np.ndindex(offsets.shape):
            force[at], stiffness[at] = laws[int(index[at])].force_and_stiffness(
                float(offsets[at]))
        return force, stiffness

    def kernel_coefficients(self) -> FloatArray:
        return coefficient_rows(*self.law.kernel_columns())

    def _details(self, lateral_offset_m: float) -> WallParts:
        loads = self.sections[0].loads(float(lateral_offset_m), 0.0, 0.0)
        return WallParts(math.nan, math.nan, np.empty(0),
                         float(np.real(loads.blockage_velocity_ratio)))

    def potential_energy_j(self, lateral_offset_m: npt.ArrayLike) -> FloatOrArray:
        y = np.asarray(lateral_offset_m, dtype=float)
        section = self.sections[0]
        value = np.array([float(np.real(section.loads(float(v), 0.0, 0.0).potential_j))
                          for v in y.ravel()]).reshape(y.shape)
        return float(value) if value.ndim == 0 else value


class _GeometryRow:
    """One configuration's WallGeometry fields as attributes (for make_closed_section)."""

    def __init__(self, values: dict[str, float]) -> None:
        self.__dict__.update(values)


_MODEL_CLASSES: dict[int, type[WallModel]] = {
    MODEL_NONE: NoWalls,
    MODEL_PAPER: PaperWalls,
    MODEL_IMAGES: ImageSeriesWalls,
    MODEL_IMAGES_TRUNCATED: TruncatedImageWalls,
    MODEL_SECTION: SectionWalls,
    MODEL_CLOSED: ClosedWalls,
}


def _model_class(code: int) -> type[WallModel]:
    return _MODEL_CLASSES[code]


def make_wall_model(name: str, config: WallSetup | WallGeometry) -> WallModel:
    """Make the wall model called ``name`` for one configuration.

    Parameters
    ----------
    name : str
        ``none``, ``paper``, ``images``, ``images-N``, ``section`` (the first use of
        ``section`` for a geometry builds its table, minutes, then reads it from the cache)
        or ``closed`` (needs ``tunnel_height_m`` > 0; its table takes about a second).
    config : ExperimentConfig or WallGeometry
        Where the tunnel, box and flow come from.

    Returns
    -------
    WallModel
        Call ``evaluate(swing_angle_rad)`` for a :class:`WallForceResult`.
    """
    code, _ = parse_wall_model_name(name)
    geometry = config if isinstance(config, WallGeometry) else WallGeometry.from_config(config)
    return _model_class(code)(geometry, name)


def make_batch_wall_model(name: str, configs: Sequence[WallSetup]) -> WallModel:
    """The wall model ``name`` over many configurations at once (array geometry)."""
    code, _ = parse_wall_model_name(name)
    return _model_class(code)(WallGeometry.stack(configs), name)
