"""The section's loads and added mass from the boundary-integral solution, per unit span.

The definitions and signs are those of :mod:`slung_sim.physics.walls.potential_yaw` (the
point-dipole model), so that either model can stand in for the other: lateral force
along +y, yaw moment about +z at the centre, blockage = the images' streamwise velocity
at the centre over U, dipole mu with far field ``mu / (z - i c)``, and the potential
``V = -pi rho U mu_x`` from which the loads derive (checked, docs/physics.md).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from slung_sim.physics.walls.potential_yaw import SectionAddedMass
from slung_sim.physics.walls.section.contour import Section, discretize
from slung_sim.physics.walls.section.solver import SectionSolver, State


class SectionLoads(NamedTuple):
    """The loads at one state in a stream U along +x, per unit span.

    Attributes
    ----------
    lateral_force_n_per_m : float
        Along +y (toward the +h/2 wall) [N/m]; the walls' force (free air: 0).
    drag_n_per_m : float
        Along +x [N/m]; 0 in potential flow without circulation (a check).
    yaw_moment_n_m_per_m : float
        About +z at the section centre [N m/m].
    blockage_velocity_ratio : float
        ``(u_local - U) / U``, u_local = U + the images' u at the centre [-].
    dipole_m3_s : complex
        mu = mu_x + i mu_y [m^3/s].
    potential_j_per_m : float
        ``-pi rho U mu_x`` [J/m]: the loads are ``-dV/dc`` and ``-dV/dpsi``.
    """

    lateral_force_n_per_m: float
    drag_n_per_m: float
    yaw_moment_n_m_per_m: float
    blockage_velocity_ratio: float
    dipole_m3_s: complex
    potential_j_per_m: float


def section_loads(solver: SectionSolver, state: State, stream_m_s: float,
                  air_density_kg_m3: float) -> SectionLoads:
    """Solve at ``state`` in a stream U along +x and return its loads (Lagally)."""
    solution = solver.solve(state, complex(stream_m_s))
    force = solution.lagally_force_n_per_m(air_density_kg_m3)
    dipole = solution.dipole_m3_s
    return SectionLoads(force.imag, force.real,
                        solution.lagally_moment_n_m_per_m(air_density_kg_m3),
                        solution.blockage_velocity_ratio(), dipole,
                        -math.pi * air_density_kg_m3 * stream_m_s * dipole.real)


def free_added_mass(section: Section, node_count: int = 800) -> SectionAddedMass:
    """The section's translational added mass per unit span and density, free air [m^2].

    From the dipole of a unit stream along and across the section (Taylor's relation
    ``2 pi mu = (m / rho + S) U``): m_11 along the length axis, m_22 across it.
    """
    solver = SectionSolver(discretize(section, node_count), math.inf)
    along = solver.solve(State(0.0, 0.0), 1.0 + 0j).dipole_m3_s.real
    across = solver.solve(State(0.0, 0.0), 1j).dipole_m3_s.imag
    area = section.area_m2
    return SectionAddedMass(2.0 * math.pi * along - area, 2.0 * math.pi * across - area, area)
