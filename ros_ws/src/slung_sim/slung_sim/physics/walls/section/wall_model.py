"""The ``section`` wall model's locked-yaw force law over one or many configurations.

:class:`SectionLaw` holds each configuration's table (:mod:`.table`) and gives the force
and stiffness at yaw 0, the blockage and the batch kernel's constants;
:class:`slung_sim.physics.walls.models.SectionWalls` is the WallModel built on it.
"""
from __future__ import annotations

import math

import numpy as np

from slung_sim.physics.arrays import FloatArray, FloatOrArray
from slung_sim.physics.walls.section.table import (
    SectionTable,
    box_table_spec,
    cached_table,
    locked_force_and_stiffness,
)


class SectionLaw:
    """F = pi rho U^2 H dG/dc at yaw 0, and dF/dc, from each configuration's table.

    Parameters
    ----------
    tunnel_width_m, box_length_m, box_width_m, box_height_m, freestream_speed_m_s,
    air_density_kg_m3 : float or ndarray
        One configuration (floats) or many (arrays of one shape).
    """

    def __init__(self, tunnel_width_m: FloatOrArray, box_length_m: FloatOrArray,
                 box_width_m: FloatOrArray, box_height_m: FloatOrArray,
                 freestream_speed_m_s: FloatOrArray, air_density_kg_m3: FloatOrArray) -> None:
        columns = np.broadcast_arrays(*[np.atleast_1d(np.asarray(v, dtype=float)) for v in (
            tunnel_width_m, box_length_m, box_width_m)])
        self.shape = np.shape(tunnel_width_m)
        self.tables: list[SectionTable] = [
            cached_table(box_table_spec(length, width, tunnel))
            for tunnel, length, width in zip(*(column.ravel() for column in columns))]
        self.pressure_span_n_per_m = math.pi * air_density_kg_m3 * freestream_speed_m_s ** 2 \
            * box_height_m
        self.contact_m = np.array([t.contact_offset_m(0.0) for t in self.tables])
        self.x_max = np.array([t.x_max for t in self.tables])
        self.scalar = isinstance(tunnel_width_m, float)

    def force_and_stiffness(self, offset_m: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray]:
        """(F [N], dF/dy [N/m]) at offset(s) y; floats for one configuration and a float."""
        if self.scalar and isinstance(offset_m, float):
            table = self.tables[0]
            return locked_force_and_stiffness(offset_m, float(self.pressure_span_n_per_m),
                                              float(self.contact_m[0]), table.x_max,
                                              table.locked_row)
        index = np.arange(len(self.tables)).reshape(self.shape)
        offsets, pressure, index = np.broadcast_arrays(
            np.asarray(offset_m, dtype=float), np.asarray(self.pressure_span_n_per_m), index)
        force = np.empty(offsets.shape)
        stiffness = np.empty(offsets.shape)
        for at in np.ndindex(offsets.shape):
            table = self.tables[int(index[at])]
            force[at], stiffness[at] = locked_force_and_stiffness(
                float(offsets[at]), float(pressure[at]), table.contact_offset_m(0.0),
                table.x_max, table.locked_row)
        return force, stiffness

    def blockage_velocity_ratio(self, offset_m: float) -> float:
        """The first configuration's blockage at yaw 0 [-]."""
        return self.tables[0].evaluate(offset_m, 0.0).blockage_velocity_ratio

    def kernel_columns(self) -> tuple[FloatOrArray, ...]:
        """c0..c3 of the compiled law: pi rho U^2 H, C(0), x_max, the table's row index."""
        return (self.pressure_span_n_per_m, self.contact_m, self.x_max,
                np.arange(len(self.tables), dtype=float))

    def kernel_table(self) -> FloatArray:
        """The tables' yaw-0 series, one row per configuration (zero-padded)."""
        width = max(t.locked_row.size for t in self.tables)
        rows = np.zeros((len(self.tables), width))
        for i, table in enumerate(self.tables):
            rows[i, :table.locked_row.size] = table.locked_row
        return rows
