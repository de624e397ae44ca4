"""The box's planform section as a closed contour, discretized for the boundary integral.

A :class:`Section` (ellipse, sharp rectangle, rectangle with rounded corners) is cut
into segments (one periodic ellipse, or straight sides and corner arcs). Each segment is
sampled by the midpoint rule in a graded parameter that clusters the nodes toward its
ends (Kress's sigmoidal grading), so that corner singularities are integrated to high
order. Every node keeps its position as an *anchor* (the nearest segment end, exactly
shared by the neighbouring segment) plus a small *offset*, so that the distance between
two nodes near one corner is computed without cancellation. Derivation and convergence:
docs/physics.md, "Walls exact for the section".
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray

ComplexArray = np.ndarray

#: Fewest nodes on a rounded corner's quarter arc.
ARC_MINIMUM_NODES: int = 64

#: Default grading exponent p of the sigmoid ``v = u^p / (u^p + (1 - u)^p)``.
DEFAULT_GRADING: int = 8


class SectionShape(enum.Enum):
    """The planform section's shape."""

    ELLIPSE = "ellipse"
    RECTANGLE = "rectangle"


@dataclass(frozen=True)
class Section:
    """A section of length L along its own x axis and width w, centred at the origin.

    Attributes
    ----------
    shape : SectionShape
        ELLIPSE (semi-axes L/2, w/2) or RECTANGLE.
    length_m, width_m : float
        L and w [m].
    corner_radius_m : float
        Radius of the rectangle's rounded corners [m]; 0 = sharp. Must be < w/2 and < L/2.
    """

    shape: SectionShape
    length_m: float
    width_m: float
    corner_radius_m: float = 0.0

    def __post_init__(self) -> None:
        if not (self.length_m > 0.0 and self.width_m > 0.0
                and math.isfinite(self.length_m) and math.isfinite(self.width_m)):
            raise SlungSimError(f"section length_m={self.length_m!r}, width_m={self.width_m!r} "
                                f"must be finite and > 0")
        radius = self.corner_radius_m
        if not (math.isfinite(radius) and radius >= 0.0):
            raise SlungSimError(f"corner_radius_m={radius!r} must be finite and >= 0")
        if self.shape is SectionShape.ELLIPSE and radius > 0.0:
            raise SlungSimError("an ellipse has no corners: corner_radius_m must be 0")
        if radius >= 0.5 * min(self.length_m, self.width_m):
            raise SlungSimError(f"corner_radius_m={radius!r} must be below half the shorter "
                                f"side {0.5 * min(self.length_m, self.width_m)!r}")

    @property
    def area_m2(self) -> float:
        """S, exact [m^2]."""
        if self.shape is SectionShape.ELLIPSE:
            return 0.25 * math.pi * self.length_m * self.width_m
        return self.length_m * self.width_m - (4.0 - math.pi) * self.corner_radius_m ** 2

    def half_extent_m(self, yaw_rad: float) -> float:
        """Half the section's extent along y at yaw psi (how near the centre a wall may be) [m]."""
        s, c = abs(math.sin(yaw_rad)), abs(math.cos(yaw_rad))
        a, b = 0.5 * self.length_m, 0.5 * self.width_m
        if self.shape is SectionShape.ELLIPSE:
            return math.hypot(a * s, b * c)
        r = self.corner_radius_m
        return (a - r) * s + (b - r) * c + r


class Nodes(NamedTuple):
    """The discretized contour in the section's own frame (counterclockwise).

    Attributes
    ----------
    anchor, offset : complex ndarray, shape (n,)
        Node position = anchor + offset [m]; anchors are exact segment ends.
    tangent, normal : complex ndarray
        Unit tangent (counterclockwise) and outward normal ``-i tangent``.
    weight : ndarray
        Arc length per node, ``|dz/dt|`` for the node index t [m].
    dz_dt : complex ndarray
        dz per unit node index [m] (for spectral differentiation along the contour).
    curvature : ndarray
        Signed curvature [1/m] (positive for a convex arc).
    segment : ndarray of int
        Which segment each node lies on.
    straight : ndarray of bool
        Whether that segment is straight (its free-space kernel vanishes exactly).
    smooth : bool
        True for a single smooth periodic curve (the ellipse): spectral accuracy.
    """

    anchor: ComplexArray
    offset: ComplexArray
    tangent: ComplexArray
    normal: ComplexArray
    weight: FloatArray
    dz_dt: ComplexArray
    curvature: FloatArray
    segment: np.ndarray
    straight: np.ndarray
    smooth: bool

    @property
    def position(self) -> ComplexArray:
        """anchor + offset [m]."""
        result: ComplexArray = self.anchor + self.offset
        return result

    @property
    def node_count(self) -> int:
        """Number of nodes."""
        return int(self.weight.size)


def _grading(count: int, power: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Midpoint nodes u, the graded v(u), 1 - v(u) (accurate near 1) and dv/du."""
    u = (np.arange(count) + 0.5) / count
    up, dn = u ** power, (1.0 - u) ** power
    total = up + dn
    v = up / total
    one_minus_v = dn / total
    dv = power * (u * (1.0 - u)) ** (power - 1) / total ** 2
    return u, v, one_minus_v, dv


class _Segment(NamedTuple):
    start: complex
    end: complex
    centre: complex  # arc centre (unused for a line)
    radius: float  # 0 for a line
    start_angle: float
    sweep: float


def _segments(section: Section) -> list[_Segment]:
    a, b, r = 0.5 * section.length_m, 0.5 * section.width_m, section.corner_radius_m
    if r == 0.0:
        corners = [complex(a, -b), complex(a, b), complex(-a, b), complex(-a, -b)]
        return [_Segment(corners[k], corners[(k + 1) % 4], 0j, 0.0, 0.0, 0.0) for k in range(4)]
    segments: list[_Segment] = []
    # Arc centres, counterclockwise from the downstream-starboard corner.
    centres = [complex(a - r, -(b - r)), complex(a - r, b - r), complex(-(a - r), b - r),
               complex(-(a - r), -(b - r))]
    start_angles = [-0.5 * math.pi, 0.0, 0.5 * math.pi, math.pi]
    points = []
    for centre, angle in zip(centres, start_angles):
        begin = centre + r * complex(math.cos(angle), math.sin(angle))
        finish = centre + r * complex(math.cos(angle + 0.5 * math.pi),
                                      math.sin(angle + 0.5 * math.pi))
        points.append((begin, finish))
    for k in range(4):
        begin, finish = points[k]
        segments.append(_Segment(begin, finish, centres[k], r, start_angles[k], 0.5 * math.pi))
        segments.append(_Segment(finish, points[(k + 1) % 4][0], 0j, 0.0, 0.0, 0.0))
    return segments


def discretize(section: Section, node_count: int, grading: int = DEFAULT_GRADING) -> Nodes:
    """Nodes on the section's contour.

    Parameters
    ----------
    section : Section
        The shape.
    node_count : int
        Total nodes (the ellipse: exactly this many; polygons: split over the segments
        in proportion to their length, at least 8 a side and
        :data:`ARC_MINIMUM_NODES` or a twelfth of node_count a corner arc).
    grading : int
        p of the sigmoidal grading toward the segment ends (ignored for the ellipse).
    """
    if node_count < 8:
        raise SlungSimError(f"node_count={node_count!r} must be >= 8")
    if section.shape is SectionShape.ELLIPSE:
        a, b = 0.5 * section.length_m, 0.5 * section.width_m
        t = 2.0 * math.pi * np.arange(node_count) / node_count
        z = a * np.cos(t) + 1j * b * np.sin(t)
        dz = (-a * np.sin(t) + 1j * b * np.cos(t)) * (2.0 * math.pi / node_count)
        speed = np.abs(dz)
        tangent = dz / speed
        curvature = a * b / (a * a * np.sin(t) ** 2 + b * b * np.cos(t) ** 2) ** 1.5
        zeros = np.zeros(node_count, dtype=complex)
        return Nodes(zeros, z, tangent, -1j * tangent, speed, dz, curvature,
                     np.zeros(node_count, dtype=int), np.zeros(1, dtype=bool), True)
    segments = _segments(section)
    lengths = np.array([abs(s.end - s.start) if s.radius == 0.0 else s.radius * s.sweep
                        for s in segments])
    # Each arc turns a quarter: it needs its own nodes however short it is.
    minimum = np.array([max(ARC_MINIMUM_NODES, node_count // 12) if s.radius > 0.0 else 8
                        for s in segments])
    counts = np.maximum(minimum, np.round(node_count * lengths / lengths.sum()).astype(int))
    parts: list[tuple[ComplexArray, ...]] = []
    curvatures, indices = [], []
    for index, (segment, count) in enumerate(zip(segments, counts)):
        _, v, one_minus_v, dv = _grading(int(count), grading)
        near_start = v < 0.5
        du = 1.0 / count
        if segment.radius == 0.0:
            chord = segment.end - segment.start
            offset = np.where(near_start, v * chord, -one_minus_v * chord)
            tangent = np.full(count, chord / abs(chord))
            dz = chord * dv * du
            curvature = np.zeros(count)
        else:
            r, theta0, sweep = segment.radius, segment.start_angle, segment.sweep
            delta = np.where(near_start, v * sweep, -one_minus_v * sweep)
            base = np.where(near_start, theta0, theta0 + sweep)
            offset = r * np.exp(1j * base) * 2j * np.sin(0.5 * delta) * np.exp(0.5j * delta)
            theta = theta0 + v * sweep
            tangent = 1j * np.exp(1j * theta)
            dz = tangent * r * sweep * dv * du
            curvature = np.full(count, 1.0 / r)
        anchor = np.where(near_start, segment.start, segment.end)
        parts.append((anchor.astype(complex), offset.astype(complex), tangent.astype(complex),
                      dz.astype(complex)))
        curvatures.append(curvature)
        indices.append(np.full(count, index))
    anchor, offset, tangent, dz = (np.concatenate([p[k] for p in parts]) for k in range(4))
    straight = np.array([s.radius == 0.0 for s in segments])
    return Nodes(anchor, offset, tangent, -1j * tangent, np.abs(dz), dz,
                 np.concatenate(curvatures), np.concatenate(indices), straight, False)
