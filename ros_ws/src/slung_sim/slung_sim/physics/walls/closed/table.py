"""The duct's lattice sums at run time: the near images exact, the rest a cached table.

The sums ``S_xx = sum' J_xx``, ``S_yy = sum' (-1)^m J_yy`` (:mod:`.lattice`) split into

* the images with ``|m|, |n| <= 1`` (the only ones that come close as the box nears a
  wall or a corner), in closed form with their exact slopes (:func:`near_sums`), and
* the remainder, analytic over the whole admissible box position (its nearest
  singularity lies a wall-to-wall distance away), held as a tensor Chebyshev series in
  ``(y0 / Y, z0 / Z)`` (Y, Z the largest admissible offsets), even in both (the duct's
  symmetry), fitted once per geometry at Chebyshev nodes from the Bessel-K series
  (:func:`~.lattice.duct_sums`; side walls only: :func:`~.lattice.side_wall_sums`) and
  kept in memory (:func:`cached_table`; a build takes well under a second for a
  42-inch or 7 x 9 ft section).

Never a brute-force lattice sum at run time: :func:`evaluate_sums` is compiled (numba)
and takes floats or complex numbers (complex step).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.walls.closed.lattice import (
    duct_sums,
    near_image_sums,
    side_kernels,
    side_wall_sums,
    stacked_kernels,
)

_stacked = numba.njit(cache=True, error_model="numpy")(stacked_kernels)
_side = numba.njit(cache=True, error_model="numpy")(side_kernels)


@dataclass(frozen=True)
class DuctSpec:
    """What a table is built for (its cache key).

    Attributes
    ----------
    tunnel_width_m, tunnel_height_m : float
        b, h [m]; h = inf: side walls only.
    height_m : float
        H, the body's height [m].
    lateral_reach_m, vertical_reach_m : float
        Y, Z: the table covers ``|y0| <= Y``, ``|z0| <= Z`` [m].
    lateral_terms, vertical_terms : int
        Chebyshev nodes along y and z.
    """

    tunnel_width_m: float
    tunnel_height_m: float
    height_m: float
    lateral_reach_m: float
    vertical_reach_m: float
    lateral_terms: int = 28
    vertical_terms: int = 28


def duct_spec(tunnel_width_m: float, tunnel_height_m: float, height_m: float,
              smallest_half_side_m: float) -> DuctSpec:
    """The spec covering every position of a box whose narrowest half-side is given.

    More nodes along the longer side, where the remainder's nearest singularities come
    relatively closer (about 28 per side ratio).
    """
    b, h = float(tunnel_width_m), float(tunnel_height_m)
    reach_y = 0.5 * b - float(smallest_half_side_m)
    if not reach_y > 0.0:
        raise SlungSimError(f"a box {2.0 * smallest_half_side_m!r} m across does not fit "
                            f"between side walls {b!r} m apart")
    if math.isinf(h):
        return DuctSpec(b, h, float(height_m), reach_y, 1.0, 28, 1)
    reach_z = max(0.5 * (h - height_m), 1e-6 * h)
    ratio = h / b
    return DuctSpec(b, h, float(height_m), reach_y, reach_z,
                    math.ceil(28 * max(1.0, 1.0 / ratio)), math.ceil(28 * max(1.0, ratio)))


class DuctTable:
    """The remainder's Chebyshev coefficients for one :class:`DuctSpec`."""

    def __init__(self, spec: DuctSpec, xx: FloatArray, yy: FloatArray) -> None:
        self.spec = spec
        self.xx = np.ascontiguousarray(xx, dtype=float)
        self.yy = np.ascontiguousarray(yy, dtype=float)
        self.finite_height = not math.isinf(spec.tunnel_height_m)
        self.height_for_kernel = spec.tunnel_height_m if self.finite_height else 0.0

    def sums(self, y0: float | complex, z0: float | complex) -> tuple[Any, ...]:
        """(S_xx, S_yy, dS_xx/dy0, dS_yy/dy0, dS_xx/dz0, dS_yy/dz0) at one position."""
        s = self.spec
        if isinstance(y0, complex) or isinstance(z0, complex):
            y0, z0 = complex(y0), complex(z0)
        else:
            y0, z0 = float(y0), float(z0)
        return tuple(evaluate_sums(y0, z0, self.xx, self.yy, s.lateral_reach_m,
                                   s.vertical_reach_m, s.tunnel_width_m, self.height_for_kernel,
                                   s.height_m, self.finite_height))


def _chebyshev_nodes(count: int) -> FloatArray:
    return np.cos(math.pi * (np.arange(count) + 0.5) / count)


def remainder_values(spec: DuctSpec, y0: FloatArray, z0: FloatArray) -> tuple[FloatArray,
                                                                               FloatArray]:
    """The far images' sums (all images but the near ones) at real positions, directly."""
    b, h, big_h = spec.tunnel_width_m, spec.tunnel_height_m, spec.height_m
    if math.isinf(h):
        total_xx, total_yy = side_wall_sums(y0, b, big_h)
    else:
        total_xx, total_yy = duct_sums(y0, z0, b, h, big_h)
    near_xx, near_yy = near_image_sums(y0, z0, b, h, big_h)
    return total_xx - near_xx, total_yy - near_yy


def build_table(spec: DuctSpec) -> DuctTable:
    """Fit the remainder at the Chebyshev nodes (discrete orthogonality), odd terms zeroed."""
    xi = _chebyshev_nodes(spec.lateral_terms)
    zeta = _chebyshev_nodes(spec.vertical_terms)
    y_grid, z_grid = np.meshgrid(spec.lateral_reach_m * xi, spec.vertical_reach_m * zeta,
                                 indexing="ij")
    if math.isinf(spec.tunnel_height_m):
        z_grid = np.zeros_like(z_grid)
    values = remainder_values(spec, y_grid.ravel(), z_grid.ravel())
    vy = np.polynomial.chebyshev.chebvander(xi, spec.lateral_terms - 1)
    vz = np.polynomial.chebyshev.chebvander(zeta, spec.vertical_terms - 1)
    weight_y = np.full(spec.lateral_terms, 2.0 / spec.lateral_terms)
    weight_y[0] *= 0.5
    weight_z = np.full(spec.vertical_terms, 2.0 / spec.vertical_terms)
    weight_z[0] *= 0.5
    coefficients = []
    for value in values:
        grid = value.reshape(spec.lateral_terms, spec.vertical_terms)
        c = weight_y[:, None] * (vy.T @ grid @ vz) * weight_z[None, :]
        c[1::2, :] = 0.0
        c[:, 1::2] = 0.0
        coefficients.append(c)
    return DuctTable(spec, coefficients[0], coefficients[1])


@functools.lru_cache(maxsize=32)
def cached_table(spec: DuctSpec) -> DuctTable:
    """:func:`build_table`, once per spec in this process."""
    return build_table(spec)


# -- compiled evaluation ------------------------------------------------------------------
@numba.njit(cache=True, error_model="numpy")
def _chebyshev_rows(xi, count):  # type: ignore[no-untyped-def]
    """T_n(xi) and T_n'(xi) for n < count (float or complex xi)."""
    t = np.zeros(count) * xi
    dt = np.zeros(count) * xi
    t[0] = 1.0
    if count > 1:
        t[1] = xi
        dt[1] = 1.0
    for n in range(1, count - 1):
        t[n + 1] = 2.0 * xi * t[n] - t[n - 1]
        dt[n + 1] = 2.0 * t[n] + 2.0 * xi * dt[n] - dt[n - 1]
    return t, dt


@numba.njit(cache=True, error_model="numpy")
def near_sums(y0, z0, width, height_tunnel, height, finite_height):  # type: ignore[no-untyped-def]
    """The |m|, |n| <= 1 images' sums and slopes, as :meth:`DuctTable.sums` orders them."""
    zero = 0.0 * (y0 + z0)
    sxx, syy, sxx_y, syy_y, sxx_z, syy_z = zero, zero, zero, zero, zero, zero
    for m in (-1.0, 1.0):
        dy = m * width - 2.0 * y0
        p = dy * dy
        dp_dy = -4.0 * dy
        jxx, jyy, dxx, dyy = _side(p, height)
        sxx = sxx + jxx
        syy = syy - jyy
        sxx_y = sxx_y + dxx * dp_dy
        syy_y = syy_y - dyy * dp_dy
    if finite_height:
        for n in (-1.0, 1.0):
            u = height_tunnel - 2.0 * n * z0
            du_dz = -2.0 * n
            for m in (-1.0, 0.0, 1.0):
                dy = m * width - 2.0 * y0
                p = dy * dy if m != 0.0 else zero
                dp_dy = -4.0 * dy if m != 0.0 else zero
                sign = -1.0 if m != 0.0 else 1.0
                jxx, jyy, dxx_p, dyy_p, dxx_u, dyy_u = _stacked(p, u, height)
                sxx = sxx + jxx
                syy = syy + sign * jyy
                sxx_y = sxx_y + dxx_p * dp_dy
                syy_y = syy_y + sign * dyy_p * dp_dy
                sxx_z = sxx_z + dxx_u * du_dz
                syy_z = syy_z + sign * dyy_u * du_dz
    return sxx, syy, sxx_y, syy_y, sxx_z, syy_z


@numba.njit(cache=True, error_model="numpy")
def evaluate_sums(y0, z0, xx, yy, reach_y, reach_z, width, height_tunnel,  # type: ignore[no-untyped-def]
                  height, finite_height):
    """Near images plus the table: (S_xx, S_yy, their d/dy0, their d/dz0)."""
    sxx, syy, sxx_y, syy_y, sxx_z, syy_z = near_sums(y0, z0, width, height_tunnel, height,
                                                     finite_height)
    ty, dty = _chebyshev_rows(y0 / reach_y, xx.shape[0])
    tz, dtz = _chebyshev_rows(z0 / reach_z, xx.shape[1])
    for j in range(0, xx.shape[0], 2):
        for k in range(0, xx.shape[1], 2):
            a, b = xx[j, k], yy[j, k]
            both = ty[j] * tz[k]
            sxx = sxx + a * both
            syy = syy + b * both
            slope_y = dty[j] * tz[k] / reach_y
            sxx_y = sxx_y + a * slope_y
            syy_y = syy_y + b * slope_y
            slope_z = ty[j] * dtz[k] / reach_z
            sxx_z = sxx_z + a * slope_z
            syy_z = syy_z + b * slope_z
    return sxx, syy, sxx_y, syy_y, sxx_z, syy_z
