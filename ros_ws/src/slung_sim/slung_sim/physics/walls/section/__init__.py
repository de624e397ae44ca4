"""Walls exact for the box's own section: a boundary-integral solution in the channel.

Modules
-------
contour
    ``Section`` (ellipse, rectangle, rounded corners) and its graded discretization.
solver
    ``SectionSolver``: the Nystrom solution with the channel's Green's function; Lagally,
    Blasius and surface-pressure loads, the images' velocity, the far-field dipole.
loads
    ``section_loads`` (force, moment, blockage, dipole, potential) and ``free_added_mass``,
    with the point-dipole model's definitions and signs.
table
    The loads from one potential as a cached Chebyshev table over offset and yaw, and
    the compiled evaluation the nodes, runs and batches use.
wall_model
    ``SectionWalls``, the ``section`` wall model (locked yaw) behind ``make_wall_model``.

Derivations and the convergence study: docs/physics.md, "Walls exact for the section".
"""
