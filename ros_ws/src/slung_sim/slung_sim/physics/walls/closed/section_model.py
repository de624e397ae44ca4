"""The closed rectangular test section as a 3-D wall model (:class:`ClosedSection`).

The box is its equivalent body (:mod:`.body`), its images fill the duct (:mod:`.images`),
their mean velocity over it is the lattice sum (:mod:`.lattice`), evaluated at run time
from the near images and a cached table (:mod:`.table`), compiled. The box centre sits
``box_rest_height_m`` above the floor at rest (0: mid-height) plus the ``rise`` the
caller gives. Frame: x downstream, y to port, z up, the duct's centre at y = z = 0.
Derivations and when the 2-D strip holds instead: docs/physics.md, "A closed test section".
"""
from __future__ import annotations

import math
from typing import Any, Protocol

import numba
import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.walls.closed.body import EquivalentBody, body_core
from slung_sim.physics.walls.closed.images import contact_margin_m
from slung_sim.physics.walls.closed.lattice import duct_sums, side_wall_sums
from slung_sim.physics.walls.closed.table import (
    DuctTable,
    cached_table,
    duct_spec,
    evaluate_sums,
)
from slung_sim.physics.walls.potential_yaw import SectionShape
from slung_sim.physics.walls.section.table import locked_force_and_stiffness
from slung_sim.physics.walls.spatial import SpatialWallLoads, SpatialWallModel

_body = numba.njit(cache=True, error_model="numpy")(body_core)
#: Complex step of :meth:`ClosedSection.lateral_stiffness_n_per_m` [m].
_COMPLEX_STEP_M: float = 1e-30


class ClosedSetup(Protocol):
    """What the closed section reads from a configuration (ExperimentConfig has it)."""

    @property
    def tunnel_width_m(self) -> float: ...
    @property
    def tunnel_height_m(self) -> float: ...
    @property
    def box_length_m(self) -> float: ...
    @property
    def box_width_m(self) -> float: ...
    @property
    def box_height_m(self) -> float: ...
    @property
    def freestream_speed_m_s(self) -> float: ...
    @property
    def air_density_kg_m3(self) -> float: ...


@numba.njit(cache=True, error_model="numpy")
def _closed_loads(y0, z0, yaw, xx, yy, reach_y, reach_z, width, height_tunnel,  # type: ignore[no-untyped-def]
                  height, finite_height, along, across, stream, rho):
    sxx, syy, sxx_y, syy_y, sxx_z, syy_z = evaluate_sums(
        y0, z0, xx, yy, reach_y, reach_z, width, height_tunnel, height, finite_height)
    # Mean velocity per unit 2-D dipole: g = S / (2 H).
    scale = 0.5 / height
    return _body(along, across, height, yaw, scale * sxx, scale * syy, scale * sxx_y,
                 scale * syy_y, scale * sxx_z, scale * syy_z, stream, rho)


def rest_centre_height_m(tunnel_height_m: float, box_rest_height_m: float,
                         box_height_m: float) -> float:
    """The box centre at rest above the duct's mid-height, z_rest [m] (see the module).

    Raises
    ------
    SlungSimError
        If the box at rest does not fit between the floor and the ceiling.
    """
    h = float(tunnel_height_m)
    if math.isinf(h):
        return 0.0
    z_rest = float(box_rest_height_m) - 0.5 * h if box_rest_height_m > 0.0 else 0.0
    if abs(z_rest) + 0.5 * box_height_m >= 0.5 * h:
        raise SlungSimError(
            f"box_rest_height_m={box_rest_height_m!r}: a box {box_height_m!r} m high centred "
            f"there does not fit between the floor and a ceiling {h!r} m above it")
    return z_rest


class ClosedSection(SpatialWallModel):
    """Side walls, floor and ceiling (or side walls only): the equivalent body's loads.

    Parameters
    ----------
    tunnel_width_m, tunnel_height_m : float
        b and h [m]; ``h = inf``: the side walls alone (the same 3-D body, for the
        with/without floor and ceiling comparison).
    box_length_m, box_width_m, box_height_m : float
        L, w, H [m].
    freestream_speed_m_s, air_density_kg_m3 : float
        U [m/s], rho [kg/m^3].
    rest_height_m : float
        z_rest, the box centre at rest above mid-height [m].
    shape : SectionShape or str
        The planform section of the 2-D dipole.
    three_d : bool
        False: kappa = 1 (the strip's strength per length; for checks).
    """

    def __init__(self, tunnel_width_m: float, tunnel_height_m: float, box_length_m: float,
                 box_width_m: float, box_height_m: float, freestream_speed_m_s: float,
                 air_density_kg_m3: float, rest_height_m: float = 0.0,
                 shape: SectionShape | str = SectionShape.RECTANGLE, *,
                 three_d: bool = True) -> None:
        self.tunnel_width_m = float(tunnel_width_m)
        self.tunnel_height_m = float(tunnel_height_m)
        if not (self.tunnel_height_m > 0.0):
            raise SlungSimError(
                f"wall_model=closed needs tunnel_height_m > 0 (floor to ceiling), not "
                f"{tunnel_height_m!r} (0 = not known)")
        self.box = (float(box_length_m), float(box_width_m), float(box_height_m))
        self.body = EquivalentBody(*self.box, shape, three_d=three_d)
        self.stream_m_s = float(freestream_speed_m_s)
        self.rho = float(air_density_kg_m3)
        self.rest_height_m = float(rest_height_m)
        if not math.isinf(self.tunnel_height_m) and \
                abs(self.rest_height_m) + 0.5 * self.box[2] >= 0.5 * self.tunnel_height_m:
            raise SlungSimError(f"rest_height_m={rest_height_m!r}: the box does not fit "
                                f"between floor and ceiling")
        self.table: DuctTable = cached_table(duct_spec(
            self.tunnel_width_m, self.tunnel_height_m, self.box[2],
            0.5 * min(self.box[0], self.box[1])))
        self._reference = 0.0
        self._reference = complex(self._raw(0.0, 0.0, 0.0)[5]).real

    @property
    def has_floor_and_ceiling(self) -> bool:
        return not math.isinf(self.tunnel_height_m)

    def _raw(self, lateral_offset_m: complex, rise_m: complex, yaw_rad: complex
             ) -> tuple[Any, ...]:
        args: tuple[Any, ...] = (lateral_offset_m, self.rest_height_m + rise_m, yaw_rad)
        if any(isinstance(a, complex) or getattr(a, "imag", 0.0) != 0.0 for a in args):
            args = tuple(complex(a) for a in args)
        else:
            args = tuple(float(a) for a in args)
        t = self.table
        s = t.spec
        return tuple(_closed_loads(args[0], args[1], args[2], t.xx, t.yy, s.lateral_reach_m,
                                   s.vertical_reach_m, s.tunnel_width_m, t.height_for_kernel,
                                   s.height_m, t.finite_height, self.body.along_m2,
                                   self.body.across_m2, self.stream_m_s, self.rho))

    def loads(self, lateral_offset_m: complex, rise_m: complex,
              yaw_rad: complex) -> SpatialWallLoads:
        """The loads at a position (:class:`~slung_sim.physics.walls.spatial.SpatialWallModel`)."""
        _, _, force_y, force_z, moment, potential, blockage = self._raw(
            lateral_offset_m, rise_m, yaw_rad)
        return SpatialWallLoads(force_y, force_z, moment, potential - self._reference,
                                blockage)

    def dipole_m3_s(self, lateral_offset_m: complex, rise_m: complex,
                    yaw_rad: complex) -> tuple[complex, complex]:
        """The body's (mu_x, mu_y), its 2-D-equivalent dipole per length [m^3/s]."""
        raw = self._raw(lateral_offset_m, rise_m, yaw_rad)
        return raw[0], raw[1]

    def dipole_per_stream_m2(self, lateral_offset_m: float, rise_m: float = 0.0,
                             yaw_rad: float = 0.0) -> float:
        """G = mu_x / U [m^2] (independent of U: V = -pi rho U^2 H G), real arguments."""
        t = self.table
        s = t.spec
        raw = _closed_loads(float(lateral_offset_m), self.rest_height_m + float(rise_m),
                            float(yaw_rad), t.xx, t.yy, s.lateral_reach_m, s.vertical_reach_m,
                            s.tunnel_width_m, t.height_for_kernel, s.height_m, t.finite_height,
                            self.body.along_m2, self.body.across_m2, 1.0, self.rho)
        return float(raw[0])

    def lateral_stiffness_n_per_m(self, lateral_offset_m: float, rise_m: float = 0.0,
                                  yaw_rad: float = 0.0) -> float:
        """dF_y/dy [N/m] at a real position (complex step: exact to rounding)."""
        stepped = self._raw(complex(lateral_offset_m, _COMPLEX_STEP_M), complex(rise_m),
                            complex(yaw_rad))
        return float(stepped[2].imag / _COMPLEX_STEP_M)

    def contact_margin_m(self, lateral_offset_m: float, rise_m: float, yaw_rad: float) -> float:
        return contact_margin_m(lateral_offset_m, self.rest_height_m + rise_m, yaw_rad,
                                *self.box, self.tunnel_width_m, self.tunnel_height_m)

    def direct_sums(self, lateral_offset_m: float, rise_m: float) -> tuple[float, float]:
        """(S_xx, S_yy) from the Bessel-K series directly, no table (slow; for checks)."""
        y = np.array([float(lateral_offset_m)])
        z = np.array([self.rest_height_m + float(rise_m)])
        if math.isinf(self.tunnel_height_m):
            sxx, syy = side_wall_sums(y, self.tunnel_width_m, self.box[2])
        else:
            sxx, syy = duct_sums(y, z, self.tunnel_width_m, self.tunnel_height_m, self.box[2])
        return float(sxx[0]), float(syy[0])


class ClosedLockedLaw:
    """The locked (yaw 0, rest height) lateral law in the ``section`` model's compiled form.

    ``F = pi rho U^2 H dG/dc`` with G (:meth:`ClosedSection.dipole_per_stream_m2`) as the
    even Chebyshev series in ``x / x_max``, ``x = (2/pi) asin(c / C)``, C = ``(b - w)/2``,
    that :func:`~slung_sim.physics.walls.section.table.locked_force_and_stiffness` (and
    the batch kernel's section path) evaluates: the stepper and a batch then run the
    very same arithmetic. ``kernel_columns``/``kernel_table`` have SectionLaw's layout.
    """

    #: Even Chebyshev terms of the series.
    TERMS: int = 40

    def __init__(self, section: ClosedSection) -> None:
        _, width, height = section.box
        self.contact_m = 0.5 * (section.tunnel_width_m - width)
        gap = 1e-4 * width  # G is smooth up to contact: the series reaches it
        self.x_max = (2.0 / math.pi) * math.asin(1.0 - gap / self.contact_m)
        count = self.TERMS
        xi = np.cos(math.pi * (np.arange(2 * count) + 0.5) / (2 * count))[:count]
        offsets = self.contact_m * np.sin(0.5 * math.pi * self.x_max * xi)
        values = np.array([section.dipole_per_stream_m2(float(c)) for c in offsets])
        vander = np.polynomial.chebyshev.chebvander(xi, 2 * count - 1)[:, ::2]
        self.row: FloatArray = np.ascontiguousarray(np.linalg.solve(vander, values))
        self.pressure_span_n_per_m = math.pi * section.rho * section.stream_m_s ** 2 * height

    def force_and_stiffness(self, offset_m: float) -> tuple[float, float]:
        """(F [N], dF/dc [N/m]) at a real offset, from the series."""
        force, stiffness = locked_force_and_stiffness(
            float(offset_m), self.pressure_span_n_per_m, self.contact_m, self.x_max, self.row)
        return float(force), float(stiffness)


class ClosedLawSet:
    """The locked laws of many configurations, in SectionLaw's batch layout."""

    def __init__(self, laws: list[ClosedLockedLaw]) -> None:
        self.laws = laws

    def kernel_columns(self) -> tuple[FloatArray, ...]:
        """c0..c3 of the compiled section law: pi rho U^2 H, C(0), x_max, the row index."""
        return (np.array([law.pressure_span_n_per_m for law in self.laws]),
                np.array([law.contact_m for law in self.laws]),
                np.array([law.x_max for law in self.laws]),
                np.arange(len(self.laws), dtype=float))

    def kernel_table(self) -> FloatArray:
        """The laws' series, one row per configuration (zero-padded)."""
        width = max(law.row.size for law in self.laws)
        rows = np.zeros((len(self.laws), width))
        for index, law in enumerate(self.laws):
            rows[index, :law.row.size] = law.row
        return rows


def _section_name(yaw: object) -> str:
    if yaw is None:
        return SectionShape.RECTANGLE.value
    if isinstance(yaw, (str, SectionShape)):
        return SectionShape.parse(str(getattr(yaw, "value", yaw))).value
    return str(getattr(yaw, "section", SectionShape.RECTANGLE.value))


def make_closed_section(config: ClosedSetup, yaw: object = None, *,
                        floor_and_ceiling: bool = True, three_d: bool = True) -> ClosedSection:
    """The closed section of a configuration.

    Parameters
    ----------
    config : ExperimentConfig
        Tunnel (``tunnel_width_m``, ``tunnel_height_m`` > 0), ``box_rest_height_m``
        (0: mid-height), box, stream, density.
    yaw : YawConfig, str or None
        Its ``section`` (``rectangle``, ``ellipse``) shapes the 2-D dipole; None: rectangle.
    floor_and_ceiling : bool
        False: the side walls alone (the same 3-D body; tunnel_height_m then unused).
    three_d : bool
        False: kappa = 1.

    Raises
    ------
    SlungSimError
        tunnel_height_m 0 (not known) with the floor and ceiling, or a box that does not fit.
    """
    height = float(config.tunnel_height_m) if floor_and_ceiling else math.inf
    if floor_and_ceiling and not height > 0.0:
        raise SlungSimError(
            "wall_model=closed needs tunnel_height_m > 0 (floor to ceiling); it is "
            f"{config.tunnel_height_m!r} (0 = not known): set it, or use a 2-D wall model")
    rest = rest_centre_height_m(height, float(getattr(config, "box_rest_height_m", 0.0)),
                                float(config.box_height_m))
    return ClosedSection(float(config.tunnel_width_m), height, float(config.box_length_m),
                         float(config.box_width_m), float(config.box_height_m),
                         float(config.freestream_speed_m_s), float(config.air_density_kg_m3),
                         rest, _section_name(yaw), three_d=three_d)
