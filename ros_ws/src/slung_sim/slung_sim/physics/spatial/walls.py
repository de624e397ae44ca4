"""The walls for the 3-D load: the 2-D strip models as a SpatialWallModel, and the factory.

:class:`StripWalls` answers :class:`~slung_sim.physics.walls.spatial.SpatialWallModel`
with the potential flow :class:`~slung_sim.physics.yaw.dynamics.CoupledModel` uses for a
free yaw, evaluated at the box centre's lateral offset c: the section table for
``wall_model: section``, else the yawed section's dipole and its images in the two side
walls (``paper``, ``images``, ``images-N``: the paper's face formula has no yaw), or free
air (``none``). The strip has no floor or ceiling: the vertical force is 0 and the loads
do not depend on the rise. ``closed`` is helper "closed"'s
``slung_sim.physics.walls.closed.make_closed_section`` (imported when asked for).
"""
from __future__ import annotations

import importlib
import math
from typing import cast

from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.walls.potential_yaw import section_flow
from slung_sim.physics.walls.spatial import SpatialWallLoads, SpatialWallModel
from slung_sim.physics.yaw.dynamics import CoupledModel, YawConfig

#: The closed section's module and factory (helper "closed"), imported lazily.
CLOSED_SECTION_MODULE: str = "slung_sim.physics.walls.closed"
CLOSED_SECTION_FACTORY: str = "make_closed_section"


class StripWalls(SpatialWallModel):
    """The side walls only (a 2-D strip), as CoupledModel's potential flow at offset c.

    Parameters
    ----------
    config : ExperimentConfig
        Box, tunnel width, stream; ``wall_model`` any of the 2-D ones.
    yaw : YawConfig
        Its ``section`` (the added-mass dipole) and airload map (the section table has
        none: the same SlungSimError as CoupledModel's).
    """

    def __init__(self, config: ExperimentConfig, yaw: YawConfig) -> None:
        self.coupled = CoupledModel(config, yaw.__class__(
            section=yaw.section, airload_map=yaw.airload_map))
        model = self.coupled
        self.stream_m_s = model.stream_m_s
        self.tunnel_width_m = model.tunnel_width_m
        self._table = model.section_table
        self._scale: float
        self._reference: complex
        if self._table is not None:
            self._scale = math.pi * model.rho * model.stream_m_s ** 2 * model.span_m
            self._reference = -self._scale * self._table.evaluate(0.0, 0.0).dipole_per_stream_m2
        else:
            self._scale = model.span_m
            self._reference = model.span_m * section_flow(
                model.added_mass, 0.0, 0.0, self.tunnel_width_m, self.stream_m_s,
                model.rho).potential_j_per_m

    @property
    def has_floor_and_ceiling(self) -> bool:
        """False: side walls only."""
        return False

    def loads(self, lateral_offset_m: complex, rise_m: complex,
              yaw_rad: complex) -> SpatialWallLoads:
        """CoupledModel's potential-flow loads at offset c and yaw psi (the rise is unused)."""
        if self.stream_m_s == 0.0:
            return SpatialWallLoads(0.0, 0.0, 0.0, 0.0, 0.0)
        if self._table is not None:
            g, slope_c, slope_psi, _, blockage = self._table.evaluate_complex(
                lateral_offset_m, yaw_rad)
            scale = self._scale
            return SpatialWallLoads(scale * slope_c, 0.0, scale * slope_psi,
                                    -scale * g - self._reference, blockage)
        model = self.coupled
        flow = section_flow(model.added_mass, yaw_rad, lateral_offset_m, self.tunnel_width_m,
                            self.stream_m_s, model.rho)
        span = self._scale
        return SpatialWallLoads(span * flow.force_y_n_per_m, 0.0, span * flow.moment_n_m_per_m,
                                span * flow.potential_j_per_m - self._reference,
                                flow.blockage_velocity_ratio)

    def local_wind_m_s(self, lateral_offset_m: complex,
                       yaw_rad: complex) -> tuple[complex, complex]:
        """The local (blocked) flow (u, v) at the box [m/s], as CoupledModel's airload map
        sees it (the section table has no cross-flow: it takes no map)."""
        model = self.coupled
        flow = section_flow(model.added_mass, yaw_rad, lateral_offset_m, self.tunnel_width_m,
                            self.stream_m_s, model.rho)
        return flow.local_u_m_s, flow.local_v_m_s

    def contact_margin_m(self, lateral_offset_m: float, rise_m: float, yaw_rad: float) -> float:
        """Today's rule: ``W/2 - (L |sin psi| + w |cos psi|)/2 - |c|`` [m] (inf in free air)."""
        if math.isinf(self.tunnel_width_m):
            return math.inf
        return 0.5 * self.tunnel_width_m - self.coupled.half_extent_m(yaw_rad) \
            - abs(lateral_offset_m)


def make_spatial_walls(config: ExperimentConfig, yaw: YawConfig) -> SpatialWallModel:
    """The SpatialWallModel for ``config.wall_model`` (``closed``: helper "closed"'s)."""
    if config.wall_model == "closed":
        module = importlib.import_module(CLOSED_SECTION_MODULE)
        return cast(SpatialWallModel, getattr(module, CLOSED_SECTION_FACTORY)(config, yaw))
    return StripWalls(config, yaw)

