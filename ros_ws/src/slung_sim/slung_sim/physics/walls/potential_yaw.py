"""Potential flow of the yawed box section between the tunnel walls.

The 2-D planform section (length L, width w) at yaw psi, centre offset c, in a stream U:
its far-field dipole from the added-mass tensor (exact for an ellipse, tabulated for a
rectangle), the dipole's images in the two walls, the dipole's response to the local
(blocked) flow, the Lagally wall force, the Munk yaw moment with the walls' share, and
the potential they derive from. Derivations: docs/physics.md, "Yaw: potential flow".
Every function accepts complex arguments (complex-step derivatives).
"""
from __future__ import annotations

import enum
import math
from typing import NamedTuple, cast

import numpy as np
from scipy.interpolate import PchipInterpolator

from slung_sim.errors import SlungSimError

#: Added-mass coefficient C_A of a rectangular section, added mass per unit span
#: ``C_A rho pi a^2``, against ``a / b``: 2a is the side across the motion, 2b the side
#: along it. DNV-RP-C205 (2010), "Environmental conditions and environmental loads",
#: Appendix A, Table A-1 (after Wendel 1956). ``a / b -> inf`` is the flat plate (1.0).
RECTANGLE_ADDED_MASS_TABLE: tuple[tuple[float, float], ...] = (
    (0.1, 2.23), (0.2, 1.98), (0.5, 1.70), (1.0, 1.51), (2.0, 1.36), (5.0, 1.21),
    (10.0, 1.14))
RECTANGLE_TABLE_SOURCE: str = ("DNV-RP-C205 (2010), Appendix A, Table A-1 "
                               "(rectangular sections, after Wendel 1956)")

_LOG_RATIO_TABLE = PchipInterpolator(
    np.log([row[0] for row in RECTANGLE_ADDED_MASS_TABLE]),
    [row[1] for row in RECTANGLE_ADDED_MASS_TABLE])


class SectionShape(enum.Enum):
    """The planform section the flow sees."""

    ELLIPSE = "ellipse"
    RECTANGLE = "rectangle"

    @classmethod
    def parse(cls, name: str) -> SectionShape:
        """``ellipse`` or ``rectangle``; SlungSimError otherwise."""
        try:
            return cls(name)
        except ValueError:
            raise SlungSimError(f"section={name!r} is not one of "
                                f"{'|'.join(s.value for s in cls)}") from None


def rectangle_added_mass_coefficient(across_over_along: float) -> float:
    """C_A of :data:`RECTANGLE_ADDED_MASS_TABLE` at ``a / b`` (monotone cubic in log a/b).

    Raises
    ------
    SlungSimError
        Outside the table (0.1 to 10): the table gives no value there.
    """
    ratio = float(across_over_along)
    low, high = RECTANGLE_ADDED_MASS_TABLE[0][0], RECTANGLE_ADDED_MASS_TABLE[-1][0]
    if not (low <= ratio <= high):
        raise SlungSimError(f"rectangle side ratio a/b={ratio!r} is outside the added-mass "
                            f"table's {low} to {high} ({RECTANGLE_TABLE_SOURCE})")
    return float(_LOG_RATIO_TABLE(math.log(ratio)))


class SectionAddedMass(NamedTuple):
    """Translational added mass of the section per unit span and density [m^2].

    Attributes
    ----------
    along_m2 : float
        m_11 / rho, motion along the length axis.
    across_m2 : float
        m_22 / rho, motion across it (larger for a long section).
    area_m2 : float
        The section's area S.
    """

    along_m2: float
    across_m2: float
    area_m2: float


def section_added_mass(shape: SectionShape, length_m: float, width_m: float) -> SectionAddedMass:
    """Added mass of an ellipse (semi-axes L/2, w/2; exact) or an L x w rectangle (table)."""
    if not (length_m > 0.0 and width_m > 0.0):
        raise SlungSimError(f"section length_m={length_m!r}, width_m={width_m!r} must be > 0")
    half_length, half_width = 0.5 * length_m, 0.5 * width_m
    if shape is SectionShape.ELLIPSE:
        return SectionAddedMass(math.pi * half_width ** 2, math.pi * half_length ** 2,
                                math.pi * half_length * half_width)
    along = rectangle_added_mass_coefficient(width_m / length_m) * math.pi * half_width ** 2
    across = rectangle_added_mass_coefficient(length_m / width_m) * math.pi * half_length ** 2
    return SectionAddedMass(along, across, length_m * width_m)


class DipoleTensor(NamedTuple):
    """T = (R diag(m_11, m_22) R^T / rho + S I) / (2 pi) at one yaw [m^2]; mu = T u."""

    xx: complex
    xy: complex
    yy: complex


def dipole_tensor(added: SectionAddedMass, yaw_rad: complex) -> DipoleTensor:
    """The tensor mapping the local stream (u, v) [m/s] to the dipole (mu_x, mu_y) [m^3/s]."""
    cos_yaw, sin_yaw = np.cos(yaw_rad), np.sin(yaw_rad)
    scale = 1.0 / (2.0 * math.pi)
    return DipoleTensor(
        xx=scale * (added.along_m2 * cos_yaw ** 2 + added.across_m2 * sin_yaw ** 2
                    + added.area_m2),
        xy=scale * (added.along_m2 - added.across_m2) * sin_yaw * cos_yaw,
        yy=scale * (added.along_m2 * sin_yaw ** 2 + added.across_m2 * cos_yaw ** 2
                    + added.area_m2))


class SectionFlow(NamedTuple):
    """The section's flow at one state, per unit span.

    Attributes
    ----------
    dipole_x_m3_s, dipole_y_m3_s : complex
        mu = mu_x + i mu_y: far field ``mu / (z - i c)`` of the complex potential.
    local_u_m_s, local_v_m_s : complex
        Stream plus the images' velocity at the section centre.
    force_y_n_per_m : complex
        Lagally force of the images, along +y [N/m].
    moment_n_m_per_m : complex
        Yaw moment about the section centre, about +z [N m / m].
    potential_j_per_m : complex
        ``-pi rho U mu_x`` [J/m]: force = -dV/dc, moment = -dV/dpsi.
    blockage_velocity_ratio : complex
        ``(u_local - U) / U`` [-].
    """

    dipole_x_m3_s: complex
    dipole_y_m3_s: complex
    local_u_m_s: complex
    local_v_m_s: complex
    force_y_n_per_m: complex
    moment_n_m_per_m: complex
    potential_j_per_m: complex
    blockage_velocity_ratio: complex


def image_gains(offset_m: complex, tunnel_width_m: float) -> tuple[complex, complex, complex]:
    """(g_u, g_v, tan x): the images' velocity at the body is ``(g_u mu_x, g_v mu_y)``.

    ``g_u = alpha^2 (1/3 + sec^2 x)``, ``g_v = alpha^2 (sec^2 x - 1/3)``,
    ``alpha = pi / (2 h)``, ``x = pi c / h``; zero for free air (``h = inf``).
    """
    if math.isinf(tunnel_width_m):
        return 0.0, 0.0, 0.0
    alpha_sq = (0.5 * math.pi / tunnel_width_m) ** 2
    tangent = np.tan(math.pi * offset_m / tunnel_width_m)
    sec_sq = 1.0 + tangent * tangent
    return alpha_sq * (1.0 / 3.0 + sec_sq), alpha_sq * (sec_sq - 1.0 / 3.0), tangent


def section_flow(added: SectionAddedMass, yaw_rad: complex, offset_m: complex,
                 tunnel_width_m: float, stream_m_s: float,
                 air_density_kg_m3: float) -> SectionFlow:
    """Solve the dipole in its own images' flow and return force, moment and potential.

    The dipole answers the local stream: ``mu = T (U e_x + G mu)`` with
    ``G = diag(g_u, g_v)``, a 2 x 2 linear system. ``tunnel_width_m = inf`` is free air.
    """
    tensor = dipole_tensor(added, yaw_rad)
    gain_u, gain_v, tangent = image_gains(offset_m, tunnel_width_m)
    a11 = 1.0 - tensor.xx * gain_u
    a12 = -tensor.xy * gain_v
    a21 = -tensor.xy * gain_u
    a22 = 1.0 - tensor.yy * gain_v
    rhs_x, rhs_y = tensor.xx * stream_m_s, tensor.xy * stream_m_s
    determinant = a11 * a22 - a12 * a21
    mu_x = (a22 * rhs_x - a12 * rhs_y) / determinant
    mu_y = (a11 * rhs_y - a21 * rhs_x) / determinant
    u = stream_m_s + gain_u * mu_x
    v = gain_v * mu_y
    rho = air_density_kg_m3
    if math.isinf(tunnel_width_m):
        force = 0.0 * mu_x
    else:
        alpha = 0.5 * math.pi / tunnel_width_m
        force = 4.0 * math.pi * rho * alpha ** 3 * (1.0 + tangent * tangent) * tangent \
            * (mu_x * mu_x + mu_y * mu_y)
    moment = -2.0 * math.pi * rho * (u * mu_y - v * mu_x)
    potential = -math.pi * rho * stream_m_s * mu_x
    blockage = (u - stream_m_s) / stream_m_s if stream_m_s != 0.0 else 0.0 * u
    return SectionFlow(mu_x, mu_y, u, v, force, moment, potential, blockage)


def complex_potential(z: np.ndarray, dipole: complex, offset_m: float, tunnel_width_m: float,
                      stream_m_s: float) -> np.ndarray:
    """w(z) of the stream, the dipole at ``i c`` and all its images (for checks and plots).

    ``w = U z + mu alpha coth(alpha (z - i c)) + conj(mu) alpha tanh(alpha (z + i c))``:
    the periodic images ``c + 2 n h`` carry mu, the reflected ones ``(2n + 1) h - c``
    carry its conjugate. Free air: ``U z + mu / (z - i c)``.
    """
    if math.isinf(tunnel_width_m):
        return stream_m_s * z + dipole / (z - 1j * offset_m)
    alpha = 0.5 * math.pi / tunnel_width_m
    return cast(np.ndarray, stream_m_s * z + dipole * alpha / np.tanh(alpha * (z - 1j * offset_m))
                + np.conj(dipole) * alpha * np.tanh(alpha * (z + 1j * offset_m)))


def complex_velocity(z: np.ndarray, dipole: complex, offset_m: float, tunnel_width_m: float,
                     stream_m_s: float) -> np.ndarray:
    """dw/dz = u - i v of :func:`complex_potential`."""
    if math.isinf(tunnel_width_m):
        return stream_m_s - dipole / (z - 1j * offset_m) ** 2
    alpha = 0.5 * math.pi / tunnel_width_m
    return cast(np.ndarray,
                stream_m_s - dipole * alpha ** 2 / np.sinh(alpha * (z - 1j * offset_m)) ** 2
                + np.conj(dipole) * alpha ** 2 / np.cosh(alpha * (z + 1j * offset_m)) ** 2)
