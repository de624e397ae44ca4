"""The box's 3-D far field: an equivalent body, and its strength in the duct's images.

Decision (issue 22): the box is a line of horizontal dipoles along the sling (z) axis
over its height H. Its strength per length is the 2-D section dipole the project already
uses (:func:`slung_sim.physics.walls.potential_yaw.section_added_mass`: the section's
added-mass tensor, rotated with yaw) scaled, in the body's axes, by a 3-D factor
``kappa_i`` (i = along the length L, across it):

``kappa_i = (1 + k_i^3D) / (1 + k_i^2D)``,

the 3-D dipole per unit volume of the ellipsoid with the box's axis ratios (semi-axes
proportional to L, w, H; added-mass coefficient ``k_i = alpha_i / (2 - alpha_i)``, Lamb's
``alpha_i = (2/3) a_1 a_2 a_3 R_D(a_j^2, a_k^2, a_i^2)``, Carlson's R_D) over the 2-D
dipole per unit area of its elliptic mid-section (``k_1^2D = a_2/a_1``). It is the
ellipsoid's dipole over (its mid-section's 2-D dipole x its equivalent length V / S =
4 a_3 / 3), so that kappa -> 1 as the box is stretched along z and the 2-D strip limit
is exact (with the full length 2 a_3 it would tend to 2/3: the ellipsoid tapers).
Sphere: kappa = 3/4. The volume does not enter: kappa depends on the axis ratios alone.

In the duct the line answers the line-averaged local stream (one uniform strength: a
Galerkin projection, symmetric, so the loads derive from one potential):
``mu = T3 (U e_x + G mu)``, ``G = diag(g_u, g_v)`` the images' mean velocity per unit
dipole (:mod:`.lattice`), ``T3 = R diag(kappa_1 P_1, kappa_2 P_2) R^T / (2 pi)``,
``P_i = m_ii / rho + S``. Loads (per body; ``V = -pi rho U H mu_x``):
``F_y = pi rho H (dg_u/dy mu_x^2 + dg_v/dy mu_y^2) = -dV/dy`` (and F_z with d/dz),
``N = 2 pi rho H (mu_x v - mu_y u) = -dV/dpsi`` (the Munk moment of the 3-D body,
free air included, as :func:`~slung_sim.physics.walls.potential_yaw.section_flow`),
blockage ``g_u mu_x / U``. The vertical dipole the images' vertical velocity would induce
is left out (second order in the blockage).
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import scipy.special

from slung_sim.errors import SlungSimError
from slung_sim.physics.walls.potential_yaw import (
    SectionAddedMass,
    SectionShape,
    section_added_mass,
)


class ThreeDFactors(NamedTuple):
    """kappa along the box's length and across it [-]."""

    along: float
    across: float


def ellipsoid_alphas(a1: float, a2: float, a3: float) -> tuple[float, float, float]:
    """Lamb's alpha_i of the ellipsoid with semi-axes a_i (they sum to 2)."""
    product = a1 * a2 * a3
    rd = scipy.special.elliprd
    return (float(2.0 / 3.0 * product * rd(a2 * a2, a3 * a3, a1 * a1)),
            float(2.0 / 3.0 * product * rd(a1 * a1, a3 * a3, a2 * a2)),
            float(2.0 / 3.0 * product * rd(a1 * a1, a2 * a2, a3 * a3)))


def three_d_factors(length_m: float, width_m: float, height_m: float) -> ThreeDFactors:
    """kappa_i of a box L x w x H (its equivalent ellipsoid's axis ratios); see the module."""
    if not (length_m > 0.0 and width_m > 0.0 and height_m > 0.0):
        raise SlungSimError(f"box {length_m!r} x {width_m!r} x {height_m!r} m: sides must be > 0")
    alpha1, alpha2, _ = ellipsoid_alphas(length_m, width_m, height_m)
    total = length_m + width_m
    return ThreeDFactors(2.0 * length_m / ((2.0 - alpha1) * total),
                         2.0 * width_m / ((2.0 - alpha2) * total))


class BodyLoads(NamedTuple):
    """The equivalent body's loads (see the module): forces [N], moment [N m], V [J]."""

    dipole_x_m3_s: complex
    dipole_y_m3_s: complex
    lateral_force_n: complex
    vertical_force_n: complex
    yaw_moment_n_m: complex
    potential_j: complex
    blockage_velocity_ratio: complex


class EquivalentBody:
    """The line of dipoles standing for the box (see the module).

    Parameters
    ----------
    length_m, width_m, height_m : float
        L (along x at yaw 0), w, H [m].
    shape : SectionShape or str
        The planform section of the 2-D dipole (``rectangle``: tabulated; ``ellipse``).
    three_d : bool
        False: kappa = 1 (the 2-D strip's strength per length; for checks).
    """

    def __init__(self, length_m: float, width_m: float, height_m: float,
                 shape: SectionShape | str = SectionShape.RECTANGLE, *,
                 three_d: bool = True) -> None:
        parsed = shape if isinstance(shape, SectionShape) else SectionShape.parse(shape)
        self.shape = parsed
        self.height_m = float(height_m)
        self.added_mass: SectionAddedMass = section_added_mass(parsed, length_m, width_m)
        self.kappa = three_d_factors(length_m, width_m, height_m) if three_d \
            else ThreeDFactors(1.0, 1.0)
        area = self.added_mass.area_m2
        #: kappa_i P_i [m^2]: the body-axis polarizabilities per length.
        self.along_m2 = self.kappa.along * (self.added_mass.along_m2 + area)
        self.across_m2 = self.kappa.across * (self.added_mass.across_m2 + area)

    def polarizabilities(self) -> tuple[float, float]:
        """(kappa_1 P_1, kappa_2 P_2) [m^2]."""
        return self.along_m2, self.across_m2

    def solve(self, gains: tuple[complex, ...], yaw_rad: complex, stream_m_s: float,
              air_density_kg_m3: float) -> BodyLoads:
        """The loads from the images' gains ``(g_u, g_v, dg_u/dy, dg_v/dy, dg_u/dz, dg_v/dz)``."""
        g = gains
        return body_loads(self.along_m2, self.across_m2, self.height_m, yaw_rad, g[0], g[1],
                          g[2], g[3], g[4], g[5], stream_m_s, air_density_kg_m3)


def body_loads(along_m2: complex, across_m2: complex, height_m: float, yaw_rad: complex,
               g_u: complex, g_v: complex, gu_y: complex, gv_y: complex, gu_z: complex,
               gv_z: complex, stream_m_s: float, rho: float) -> BodyLoads:
    """Solve ``mu = T3 (U e_x + G mu)`` and return the loads (complex-safe)."""
    return BodyLoads(*body_core(along_m2, across_m2, height_m, yaw_rad, g_u, g_v, gu_y, gv_y,
                                gu_z, gv_z, stream_m_s, rho))


def body_core(along_m2: Any, across_m2: Any, height_m: float, yaw_rad: Any, g_u: Any,
              g_v: Any, gu_y: Any, gv_y: Any, gu_z: Any, gv_z: Any, stream_m_s: float,
              rho: float) -> tuple[Any, ...]:
    """:func:`body_loads` as a plain tuple, plain arithmetic (numba compiles it as is)."""
    cos_yaw, sin_yaw = np.cos(yaw_rad), np.sin(yaw_rad)
    scale = 0.5 / math.pi
    txx = scale * (along_m2 * cos_yaw * cos_yaw + across_m2 * sin_yaw * sin_yaw)
    txy = scale * (along_m2 - across_m2) * sin_yaw * cos_yaw
    tyy = scale * (along_m2 * sin_yaw * sin_yaw + across_m2 * cos_yaw * cos_yaw)
    a11 = 1.0 - txx * g_u
    a12 = -txy * g_v
    a21 = -txy * g_u
    a22 = 1.0 - tyy * g_v
    rhs_x, rhs_y = txx * stream_m_s, txy * stream_m_s
    determinant = a11 * a22 - a12 * a21
    mu_x = (a22 * rhs_x - a12 * rhs_y) / determinant
    mu_y = (a11 * rhs_y - a21 * rhs_x) / determinant
    u = stream_m_s + g_u * mu_x
    v = g_v * mu_y
    span = math.pi * rho * height_m
    force_y = span * (gu_y * mu_x * mu_x + gv_y * mu_y * mu_y)
    force_z = span * (gu_z * mu_x * mu_x + gv_z * mu_y * mu_y)
    moment = 2.0 * span * (mu_x * v - mu_y * u)
    potential = -span * stream_m_s * mu_x
    blockage = g_u * mu_x / stream_m_s if stream_m_s != 0.0 else 0.0 * u
    return mu_x, mu_y, force_y, force_z, moment, potential, blockage
