"""What the walls give a load that swings in three dimensions: the contract of a 3-D wall model.

The roll-pitch-yaw model (:mod:`slung_sim.physics.spatial`) asks a wall model for the
potential-flow loads on the box at its lateral offset, its rise above its rest height
and its yaw; the stream, the density and the box come with the model. The 2-D strip
models (side walls only) and the closed rectangular test section (side walls, floor
and ceiling) both answer it. Derivations: docs/physics.md, "A closed test section".
"""
from __future__ import annotations

import abc
from typing import NamedTuple


class SpatialWallLoads(NamedTuple):
    """The walls' potential-flow loads on the box at one position.

    Attributes
    ----------
    lateral_force_n : complex
        Force on the box along +y (toward the port wall) [N].
    vertical_force_n : complex
        Force on the box along +z (up) [N]; 0 for a model with no floor or ceiling.
    yaw_moment_n_m : complex
        Moment about the sling (z) axis, positive increasing the yaw angle [N m].
    potential_j : complex
        The loads' potential V [J] (``F_y = -dV/dy``, ``F_z = -dV/dz``,
        ``N = -dV/dpsi``), 0 at the reference position (centred, at rest height, yaw 0).
    blockage_velocity_ratio : complex
        Solid blockage at the box, ``(U_local - U) / U`` [-].
    """

    lateral_force_n: complex
    vertical_force_n: complex
    yaw_moment_n_m: complex
    potential_j: complex
    blockage_velocity_ratio: complex


class SpatialWallModel(abc.ABC):
    """The contract of a wall model for the load in three dimensions.

    A subclass must provide:

    1. ``loads(lateral_offset_m, rise_m, yaw_rad)``: the :class:`SpatialWallLoads` at a
       box centre ``lateral_offset_m`` from the tunnel's centre plane (+y), ``rise_m``
       above its rest height (+z) and at yaw ``yaw_rad``. The arguments may be complex
       (complex-step derivatives): the loads must be analytic in them, computed with
       numpy (not ``math``), and equal the real evaluation for real arguments.
    2. ``contact_margin_m(lateral_offset_m, rise_m, yaw_rad)``: the smallest distance
       from the box to a wall [m], negative past contact (real arguments).
    3. ``has_floor_and_ceiling``: whether ``vertical_force_n`` can be non-zero.
    """

    @abc.abstractmethod
    def loads(self, lateral_offset_m: complex, rise_m: complex,
              yaw_rad: complex) -> SpatialWallLoads:
        """The walls' loads at a position (see the class docstring)."""

    @abc.abstractmethod
    def contact_margin_m(self, lateral_offset_m: float, rise_m: float, yaw_rad: float) -> float:
        """Smallest box-to-wall distance [m], negative past contact."""

    @property
    @abc.abstractmethod
    def has_floor_and_ceiling(self) -> bool:
        """True for a closed section (the vertical force is modelled)."""
