"""The boundary-integral (Nystrom) solution of a section in a stream between two walls.

The perturbation potential is a single layer of sources on the section's contour with
the channel's Neumann Green's function
``G = (1/2 pi) [log|sinh(alpha (z - zeta))| + log|cosh(alpha (z - conj zeta))|]``,
``alpha = pi / (2 h)``, walls at ``y = +-h/2`` (free air: ``G = log|z - zeta| / 2 pi``).
It has no circulation. The source density solves the second-kind equation
``sigma/2 + K' sigma = -U . n``. The loads follow by Lagally's theorem from the images'
velocity at the sources (a smooth integral, also at sharp corners); the surface pressure
and Blasius's contour integral are the independent checks. Derivations and the
definitions shared with the point-dipole models: docs/physics.md, "Walls exact for the
section".
"""
from __future__ import annotations

import math
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.walls.section.contour import ComplexArray, Nodes


def _coth_series_coefficients(count: int) -> tuple[float, ...]:
    """c_n of ``coth v - 1/v = sum_{n>=1} c_n v^(2n-1)``, ``c_n = 4^n B_2n / (2n)!`` (exact)."""
    bernoulli: list[Fraction] = []
    row: list[Fraction] = []
    for m in range(2 * count + 1):  # Akiyama-Tanigawa
        row.append(Fraction(1, m + 1))
        for j in range(m, 0, -1):
            row[j - 1] = j * (row[j - 1] - row[j])
        bernoulli.append(row[0])
    return tuple(float(Fraction(4) ** n * bernoulli[2 * n] / math.factorial(2 * n))
                 for n in range(1, count + 1))


#: Up to this |alpha u| the regular part of coth is summed from its series (16 terms:
#: the ratio of successive terms is (v / pi)^2).
_SERIES_LIMIT = 0.8
_COTH_SERIES = _coth_series_coefficients(16)


def regular_coth(alpha: float, u: ComplexArray) -> ComplexArray:
    """``alpha coth(alpha u) - 1/u``: the periodic images of a unit source at u = 0.

    From its Laurent series near 0 (no cancellation), directly further out.
    """
    v = alpha * np.asarray(u, dtype=complex)
    magnitude = np.abs(v)
    largest = min(float(np.max(magnitude, initial=0.0)), _SERIES_LIMIT)
    # Terms until (|v| / pi)^(2n) is below rounding.
    terms = len(_COTH_SERIES) if largest <= 0.0 else min(
        len(_COTH_SERIES), 2 + math.ceil(-18.0 / (2.0 * math.log10(largest / math.pi))))
    v2 = v * v
    series = np.full_like(v, _COTH_SERIES[terms - 1])
    for coefficient in _COTH_SERIES[terms - 2::-1]:
        series = series * v2 + coefficient
    series = series * v
    small = magnitude < _SERIES_LIMIT
    if not np.all(small):
        safe = np.where(small, 1.0, v)
        series = np.where(small, series, 1.0 / np.tanh(safe) - 1.0 / safe)
    result: ComplexArray = alpha * series
    return result


def reflected_tanh(alpha: float, points: ComplexArray, sources: ComplexArray) -> ComplexArray:
    """``alpha tanh(alpha (z - conj zeta))`` for every point and source, shape (n_z, n_zeta).

    By ``tanh(a - b) = (tanh a - tanh b) / (1 - tanh a tanh b)``: 2n tanh, not n^2.
    """
    t_point = np.tanh(alpha * np.asarray(points, dtype=complex))[:, None]
    t_source = np.conj(np.tanh(alpha * np.asarray(sources, dtype=complex)))[None, :]
    result: ComplexArray = alpha * (t_point - t_source) / (1.0 - t_point * t_source)
    return result


class State(NamedTuple):
    """Where the section is: centre offset c [m] toward the +h/2 wall, yaw psi [rad]."""

    offset_m: float
    yaw_rad: float


class Solution(NamedTuple):
    """The solved flow at one state, per unit span (multiply by the span H).

    Attributes
    ----------
    nodes : Nodes
        The discretized contour (section frame).
    position : complex ndarray
        Node positions in the tunnel frame, ``i c + e^{i psi} (anchor + offset)`` [m].
    normal : complex ndarray
        Outward normals in the tunnel frame.
    source_m2_s : ndarray
        Source strength per node, ``sigma * ds`` [m^2/s].
    image_velocity : complex ndarray
        ``u - i v`` of the images (the walls) at each node [m/s].
    stream : complex
        Free-stream velocity ``U_x + i U_y`` [m/s].
    offset_m, yaw_rad, tunnel_width_m : float
        The state and h (inf = free air).
    """

    nodes: Nodes
    position: ComplexArray
    normal: ComplexArray
    source_m2_s: FloatArray
    image_velocity: ComplexArray
    stream: complex
    offset_m: float
    yaw_rad: float
    tunnel_width_m: float

    @property
    def centre(self) -> complex:
        """The section centre ``i c`` [m]."""
        return 1j * self.offset_m

    @property
    def dipole_m3_s(self) -> complex:
        """mu = mu_x + i mu_y, ``-(1/2 pi) sum m (zeta - i c)``: far field ``mu / (z - i c)``."""
        arm = self.position - self.centre
        return complex(-np.sum(self.source_m2_s * arm) / (2.0 * math.pi))

    def lagally_force_n_per_m(self, air_density_kg_m3: float) -> complex:
        """``F_x + i F_y`` [N/m]: ``-rho sum m (U + V_images)`` (own sources cancel in pairs)."""
        velocity = np.conj(self.stream + self.image_velocity)
        return complex(-air_density_kg_m3 * np.sum(self.source_m2_s * velocity))

    def lagally_moment_n_m_per_m(self, air_density_kg_m3: float) -> float:
        """Yaw moment about the centre, about +z [N m/m]: ``sum r x (-rho m (U + V_images))``."""
        force = -air_density_kg_m3 * self.source_m2_s * np.conj(self.stream + self.image_velocity)
        arm = self.position - self.centre
        return float(np.sum(np.imag(np.conj(arm) * force)))

    def image_velocity_at(self, point: complex) -> complex:
        """``u - i v`` of the images at a point inside the channel [m/s]."""
        if math.isinf(self.tunnel_width_m):
            return 0j
        alpha = 0.5 * math.pi / self.tunnel_width_m
        kernel = regular_coth(alpha, point - self.position) \
            + alpha * np.tanh(alpha * (point - np.conj(self.position)))
        return complex(np.sum(self.source_m2_s * kernel) / (2.0 * math.pi))

    def blockage_velocity_ratio(self) -> float:
        """(u_local - U) / U: the images' streamwise velocity at the centre over U [-]."""
        speed = abs(self.stream)
        if speed == 0.0:
            return 0.0
        return float(np.real(self.image_velocity_at(self.centre) * self.stream) / speed ** 2)

    def velocity(self, points: ComplexArray) -> ComplexArray:
        """``u - i v`` of the whole flow at points off the contour [m/s]."""
        z = np.asarray(points, dtype=complex)[..., None]
        if math.isinf(self.tunnel_width_m):
            kernel = 1.0 / (z - self.position)
        else:
            alpha = 0.5 * math.pi / self.tunnel_width_m
            kernel = alpha / np.tanh(alpha * (z - self.position)) \
                + alpha * np.tanh(alpha * (z - np.conj(self.position)))
        result: ComplexArray = np.conj(self.stream) + np.sum(
            self.source_m2_s * kernel, axis=-1) / (2.0 * math.pi)
        return result

    def wall_flux_m2_s(self, wall_sign: float, half_length_m: float,
                       count: int = 4001) -> float:
        """Flux through the wall ``y = wall_sign h/2`` over ``|x| < half_length_m`` [m^2/s]."""
        x = np.linspace(-half_length_m, half_length_m, count)
        v = -np.imag(self.velocity(x + 0.5j * wall_sign * self.tunnel_width_m))
        return float(np.trapezoid(np.abs(v), x))

    def blasius_n_per_m(self, air_density_kg_m3: float, contour_radius_m: float,
                        count: int = 512) -> tuple[complex, float]:
        """Force ``F_x + i F_y`` [N/m] and moment about the centre [N m/m] by Blasius's
        theorem on a circle about the centre in the fluid (trapezoidal rule)."""
        theta = 2.0 * math.pi * np.arange(count) / count
        ring = contour_radius_m * np.exp(1j * theta)
        q = self.velocity(self.centre + ring)
        dz = 1j * ring * (2.0 * math.pi / count)
        force_conj = 0.5j * air_density_kg_m3 * np.sum(q * q * dz)
        moment = float(np.real(-0.5 * air_density_kg_m3 * np.sum(ring * q * q * dz)))
        return complex(np.conj(force_conj)), moment

    def surface_velocity(self) -> ComplexArray:
        """``u - i v`` on the contour, exterior limit (smooth periodic contours only) [m/s].

        Plemelj: the principal value of the Cauchy integral with the singularity
        subtracted (its diagonal from a spectral derivative), plus ``sigma/2 conj(n)``.
        """
        nodes = self.nodes
        if not nodes.smooth:
            raise SlungSimError("surface_velocity needs a smooth periodic contour (the ellipse)")
        rotation = complex(math.cos(self.yaw_rad), math.sin(self.yaw_rad))
        dz = nodes.dz_dt * rotation
        sigma = self.source_m2_s / nodes.weight
        g = sigma * np.conj(dz / np.abs(dz))
        n = g.size
        wavenumber = np.fft.fftfreq(n, 1.0 / n)
        if n % 2 == 0:
            wavenumber[n // 2] = 0.0
        # d g / d(node index): the index runs over one period n.
        dg = np.fft.ifft(1j * wavenumber * (2.0 * math.pi / n) * np.fft.fft(g))
        z = self.position
        difference = z[None, :] - z[:, None]
        np.fill_diagonal(difference, 1.0)
        terms = (g[None, :] - g[:, None]) * dz[None, :] / difference
        np.fill_diagonal(terms, 0.0)
        smooth_part = terms.sum(axis=1) + dg
        cauchy = -(smooth_part + 1j * math.pi * g)
        result: ComplexArray = np.conj(self.stream) + cauchy / (2.0 * math.pi) \
            + 0.5 * sigma * np.conj(self.normal) + self.image_velocity
        return result

    def pressure_integral_n_per_m(self, air_density_kg_m3: float) -> tuple[complex, float]:
        """Force [N/m] and moment [N m/m] from ``-int p n ds``, ``p = -rho |V|^2 / 2``."""
        speed_sq = np.abs(self.surface_velocity()) ** 2
        w = self.nodes.weight
        arm = self.position - self.centre
        force = 0.5 * air_density_kg_m3 * np.sum(speed_sq * self.normal * w)
        moment = 0.5 * air_density_kg_m3 * np.sum(speed_sq * np.imag(np.conj(arm) * self.normal)
                                                  * w)
        return complex(force), float(moment)


class SectionSolver:
    """Solves the section's flow at many states; the free-space kernel is built once.

    Parameters
    ----------
    nodes : Nodes
        From :func:`slung_sim.physics.walls.section.contour.discretize`.
    tunnel_width_m : float
        h, wall to wall [m]; ``math.inf`` = free air.
    """

    def __init__(self, nodes: Nodes, tunnel_width_m: float) -> None:
        if not (tunnel_width_m > 0.0):
            raise SlungSimError(f"tunnel_width_m={tunnel_width_m!r} must be > 0")
        self.nodes = nodes
        self.tunnel_width_m = float(tunnel_width_m)
        # Differences in the section frame, exact near a shared corner (anchor + offset).
        difference = (nodes.anchor[:, None] - nodes.anchor[None, :]) \
            + (nodes.offset[:, None] - nodes.offset[None, :])
        np.fill_diagonal(difference, 1.0)
        self._difference = difference
        free = np.real(nodes.normal[:, None] / difference) / (2.0 * math.pi)
        if not nodes.smooth:
            same_line = (nodes.segment[:, None] == nodes.segment[None, :]) \
                & nodes.straight[nodes.segment][:, None]
            free[same_line] = 0.0
        np.fill_diagonal(free, nodes.curvature / (4.0 * math.pi))
        self._free_matrix = free * nodes.weight[None, :] + 0.5 * np.eye(nodes.node_count)

    def solve(self, state: State, stream: complex = 1.0 + 0j) -> Solution:
        """The flow with the section at ``state`` in a stream ``U_x + i U_y`` [m/s].

        Raises
        ------
        SlungSimError
            If the section does not lie strictly between the walls.
        """
        nodes = self.nodes
        rotation = complex(math.cos(state.yaw_rad), math.sin(state.yaw_rad))
        position = 1j * state.offset_m + rotation * nodes.position
        normal = rotation * nodes.normal
        h = self.tunnel_width_m
        matrix = self._free_matrix
        images = None
        if not math.isinf(h):
            if np.max(np.abs(position.imag)) >= 0.5 * h:
                raise SlungSimError(f"the section at c={state.offset_m!r} m, "
                                    f"psi={state.yaw_rad!r} rad crosses a wall at +-{0.5 * h!r} m")
            alpha = 0.5 * math.pi / h
            images = regular_coth(alpha, rotation * self._difference) \
                + reflected_tanh(alpha, position, position)
            np.fill_diagonal(images, alpha * np.tanh(2j * alpha * position.imag))
            matrix = matrix + np.real(normal[:, None] * images) / (2.0 * math.pi) \
                * nodes.weight[None, :]
        rhs = -np.real(np.conj(stream) * normal)
        sigma = np.linalg.solve(matrix, rhs)
        source = sigma * nodes.weight
        image_velocity = np.zeros(nodes.node_count, dtype=complex) if images is None \
            else images @ source / (2.0 * math.pi)
        return Solution(nodes, position, normal, source, image_velocity, complex(stream),
                        float(state.offset_m), float(state.yaw_rad), h)
