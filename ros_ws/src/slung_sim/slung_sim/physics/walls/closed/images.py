"""The 3-D image system of the equivalent body in the closed rectangular section.

The tunnel's cross-section is ``|y| <= b/2`` (side walls) by ``|z| <= h/2`` (floor and
ceiling), x along the stream. The body is a vertical segment (centre ``(y0, z0)``,
height H) of horizontal dipoles of density ``q' = (q_x, q_y)`` (:mod:`.body`). No flux
through a wall (Neumann) makes each reflection flip the dipole's normal component: in
a side wall q_y, in the floor or ceiling q_z (zero here, so a horizontal dipole keeps its
moment there). The doubly infinite images are

``y_m = m b + (-1)^m y0``, ``z_n = n h + (-1)^n z0``, moment ``(q_x, (-1)^m q_y)``,

each a segment of height H (a reflection in z mirrors it onto itself). Their mean
velocity over the body is the lattice sum of :mod:`.lattice`. This module lists them and
gives the velocity they induce anywhere, for the no-flux check and for plots.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from slung_sim.physics.arrays import FloatArray

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(48)


class ImageSet(NamedTuple):
    """Segments of dipoles: centres, moments per length, the common height."""

    #: Lateral positions y [m], shape (n,).
    y_m: FloatArray
    #: Vertical centres z [m], shape (n,).
    z_m: FloatArray
    #: Dipole density along x (any unit per length), shape (n,).
    qx: FloatArray
    #: Dipole density along y, shape (n,).
    qy: FloatArray
    #: Segment height H [m].
    height_m: float


def image_set(y0: float, z0: float, qx: float, qy: float, tunnel_width_m: float,
              tunnel_height_m: float, height_m: float, m_range: range, n_range: range,
              *, include_body: bool = True) -> ImageSet:
    """The body (m = n = 0) and its images over the given orders (h = inf: n_range ignored)."""
    ys, zs, mxs, mys = [], [], [], []
    rows = [0] if math.isinf(tunnel_height_m) else list(n_range)
    for m in m_range:
        for n in rows:
            if m == 0 and n == 0 and not include_body:
                continue
            ys.append(m * tunnel_width_m + (-1) ** (m % 2) * y0)
            zs.append(z0 if math.isinf(tunnel_height_m)
                      else n * tunnel_height_m + (-1) ** (n % 2) * z0)
            mxs.append(qx)
            mys.append((-1) ** (m % 2) * qy)
    return ImageSet(np.array(ys), np.array(zs), np.array(mxs), np.array(mys), float(height_m))


def segment_velocity(images: ImageSet, points: FloatArray) -> FloatArray:
    """Velocity ``(u, v, w)`` the segments induce at points ``(x, y, z)`` (shape (k, 3)).

    Each segment is integrated by 48-point Gauss-Legendre over its height, each node a
    point dipole ``q'`` with velocity ``(3 (q . r) r / r^2 - q) / (4 pi r^3)``
    (potential ``q . r / (4 pi r^3)``).
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    half = 0.5 * images.height_m
    node_z = images.z_m[:, None] + half * _NODES[None, :]
    weight = half * _WEIGHTS[None, :]
    velocity = np.zeros_like(points)
    for index, point in enumerate(points):
        rx = point[0] + 0.0 * node_z
        ry = point[1] - images.y_m[:, None] + 0.0 * node_z
        rz = point[2] - node_z
        r2 = rx * rx + ry * ry + rz * rz
        r = np.sqrt(r2)
        dot = images.qx[:, None] * rx + images.qy[:, None] * ry
        common = weight / (4.0 * math.pi * r2 * r)
        velocity[index, 0] = np.sum(common * (3.0 * dot * rx / r2 - images.qx[:, None]))
        velocity[index, 1] = np.sum(common * (3.0 * dot * ry / r2 - images.qy[:, None]))
        velocity[index, 2] = np.sum(common * (3.0 * dot * rz / r2))
    return velocity


def contact_margin_m(lateral_offset_m: float, centre_height_m: float, yaw_rad: float,
                     box_length_m: float, box_width_m: float, box_height_m: float,
                     tunnel_width_m: float, tunnel_height_m: float) -> float:
    """Smallest box-to-wall distance [m] (the box upright, yawed), negative past contact.

    Lateral: ``b/2 - |y0| - (L |sin psi| + w |cos psi|)/2``; vertical:
    ``h/2 - |z0| - H/2`` (inf with no floor and ceiling).
    """
    half_span = 0.5 * (box_length_m * abs(math.sin(yaw_rad))
                       + box_width_m * abs(math.cos(yaw_rad)))
    lateral = 0.5 * tunnel_width_m - abs(lateral_offset_m) - half_span
    if math.isinf(tunnel_height_m):
        return lateral
    vertical = 0.5 * tunnel_height_m - abs(centre_height_m) - 0.5 * box_height_m
    return min(lateral, vertical)
