"""The closed rectangular test section: side walls, floor and ceiling, in three dimensions.

Modules
-------
lattice
    Lattice sums: the point lattice (Bessel-K series, Ewald, the square's closed form) and
    the equivalent body's segment kernels and duct sums.
images
    The 3-D image system (no flux through the four walls) and its velocity field.
body
    The equivalent body: a line of dipoles over the box height, its 3-D factor kappa,
    its strength in the images' flow and its loads.
table
    The run-time sums: the near images exact plus a cached Chebyshev table (compiled).
section_model
    ``ClosedSection`` (a ``walls.spatial.SpatialWallModel``) and ``make_closed_section``.

Derivations: docs/physics.md, "A closed test section".
"""
from slung_sim.physics.walls.closed.section_model import (
    ClosedSection,
    make_closed_section,
)

__all__ = ["ClosedSection", "make_closed_section"]
