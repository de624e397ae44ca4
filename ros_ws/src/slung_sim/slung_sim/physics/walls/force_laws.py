"""The wall models' force laws: lateral force and dF/dy as plain arithmetic.

Floats (the stepper) or arrays of one shape (a batch) alike: the wall models of
:mod:`slung_sim.physics.walls.models` call these, and :mod:`slung_sim.physics.batch.pendulum_kernel`
compiles these very functions, so the physics is written once. Derivations:
docs/physics.md, "Wall models".
"""
from __future__ import annotations

from typing import TypeAlias, overload

import numpy as np

from slung_sim.physics.arrays import FloatArray, FloatOrArray

#: ``(lateral_force_n, stiffness_n_per_m)`` [N], [N/m].
ForceAndStiffness: TypeAlias = tuple[FloatOrArray, FloatOrArray]


@overload
def paper_force_and_stiffness(offset_m: float, tunnel_width_m: float, half_box_width_m: float,
                              strength_m3_s: float, own_face_speed_m_s: float,
                              half_rho_area_kg_m: float) -> tuple[float, float]: ...
@overload
def paper_force_and_stiffness(offset_m: FloatOrArray, tunnel_width_m: FloatOrArray,
                              half_box_width_m: FloatOrArray, strength_m3_s: FloatOrArray,
                              own_face_speed_m_s: FloatOrArray,
                              half_rho_area_kg_m: FloatOrArray) -> ForceAndStiffness: ...
def paper_force_and_stiffness(offset_m: FloatOrArray, tunnel_width_m: FloatOrArray,
                              half_box_width_m: FloatOrArray, strength_m3_s: FloatOrArray,
                              own_face_speed_m_s: FloatOrArray,
                              half_rho_area_kg_m: FloatOrArray) -> ForceAndStiffness:
    """The paper model's lateral force F [N] and dF/dy [N/m] at body offset c [m].

    Parameters
    ----------
    offset_m : float or ndarray
        c, the body centre's lateral offset [m].
    tunnel_width_m : float or ndarray
        h [m].
    half_box_width_m : float or ndarray
        w/2 [m].
    strength_m3_s : float or ndarray
        k = U a^2 [m^3/s].
    own_face_speed_m_s : float or ndarray
        U + k / (w/2)^2, the body's own doublet at its faces [m/s].
    half_rho_area_kg_m : float or ndarray
        rho A_ref / 2 = rho L H / 2 [kg/m].

    Notes
    -----
    Distances: positive-wall image (at h - c) to the +face ``h - 2c - w/2`` and to the
    -face ``h - 2c + w/2``; negative-wall image (at -h - c) to the +face
    ``h + 2c + w/2`` and to the -face ``h + 2c - w/2``. Each adds ``k / d^2``; its
    derivative ``d(k/d^2)/dc = -2 k/d^3 dd/dc`` with ``dd/dc = -2`` (positive image)
    or ``+2`` (negative).
    """
    twice = 2.0 * offset_m
    toward_positive = tunnel_width_m - twice
    toward_negative = tunnel_width_m + twice
    inverse_pp = 1.0 / (toward_positive - half_box_width_m)
    inverse_pm = 1.0 / (toward_positive + half_box_width_m)
    inverse_np = 1.0 / (toward_negative + half_box_width_m)
    inverse_nm = 1.0 / (toward_negative - half_box_width_m)
    pp = strength_m3_s * inverse_pp * inverse_pp
    pm = strength_m3_s * inverse_pm * inverse_pm
    np_ = strength_m3_s * inverse_np * inverse_np
    nm = strength_m3_s * inverse_nm * inverse_nm
    v_plus = own_face_speed_m_s + pp + np_
    v_minus = own_face_speed_m_s + pm + nm
    force = half_rho_area_kg_m * (v_plus * v_plus - v_minus * v_minus)
    dv_plus = 4.0 * (pp * inverse_pp - np_ * inverse_np)
    dv_minus = 4.0 * (pm * inverse_pm - nm * inverse_nm)
    stiffness = 2.0 * half_rho_area_kg_m * (v_plus * dv_plus - v_minus * dv_minus)
    return force, stiffness


@overload
def image_series_force_and_stiffness(tangent: float, force_coefficient_n: float,
                                     stiffness_coefficient_n_per_m: float
                                     ) -> tuple[float, float]: ...
@overload
def image_series_force_and_stiffness(tangent: FloatOrArray, force_coefficient_n: FloatOrArray,
                                     stiffness_coefficient_n_per_m: FloatOrArray
                                     ) -> ForceAndStiffness: ...
def image_series_force_and_stiffness(tangent: FloatOrArray, force_coefficient_n: FloatOrArray,
                                     stiffness_coefficient_n_per_m: FloatOrArray
                                     ) -> ForceAndStiffness:
    """The infinite series' F [N] and dF/dy [N/m] from ``tangent = tan(pi c / h)``.

    ``F = C_F tan(x) sec^2(x)`` and ``dF/dy = C_S sec^2(x) (3 sec^2(x) - 2)`` with
    ``C_F = H pi^4 rho mu^2 / (2 h^3)`` [N] and ``C_S = H pi^5 rho mu^2 / (2 h^4)`` [N/m].
    The tangent is taken by the caller (math.tan for a float, numpy for arrays).
    """
    sec_sq = 1.0 + tangent * tangent
    force = force_coefficient_n * tangent * sec_sq
    stiffness = stiffness_coefficient_n_per_m * sec_sq * (3.0 * sec_sq - 2.0)
    return force, stiffness


@overload
def truncated_images_force_and_stiffness(offset_m: float, tunnel_width_m: float,
                                         pair_constant_n_m3: float,
                                         image_count: int) -> tuple[float, float]: ...
@overload
def truncated_images_force_and_stiffness(offset_m: FloatOrArray, tunnel_width_m: FloatOrArray,
                                         pair_constant_n_m3: FloatOrArray,
                                         image_count: int) -> ForceAndStiffness: ...
def truncated_images_force_and_stiffness(offset_m: FloatOrArray, tunnel_width_m: FloatOrArray,
                                         pair_constant_n_m3: FloatOrArray,
                                         image_count: int) -> ForceAndStiffness:
    """The first ``image_count`` images summed term by term: F [N] and dF/dy [N/m].

    ``pair_constant_n_m3 = 4 pi rho mu^2 H``: one image at signed distance s pulls with
    ``C / s^3``. The reflected images (odd orders) sit at ``+-j h - c``, so
    ``s = +-j h - 2c`` and ``d(C/s^3)/dc = 6 C / s^4``; the even orders sit at
    ``c -+ j h``, equal and opposite, with no net force or stiffness.
    """
    force = 0.0 * offset_m
    stiffness = 0.0 * offset_m
    # The smallest terms (outermost orders) first, to keep the sum accurate.
    for order in range(image_count // 2, 0, -1):
        if order % 2:
            for distance in (-order * tunnel_width_m - 2.0 * offset_m,
                             order * tunnel_width_m - 2.0 * offset_m):
                force = force + pair_constant_n_m3 / distance ** 3
                stiffness = stiffness + 6.0 * pair_constant_n_m3 / distance ** 4
    return force, stiffness


def image_positions_m(lateral_offset_m: FloatOrArray, tunnel_width_m: FloatOrArray,
                      image_count: int) -> FloatArray:
    """The first ``image_count`` images of a doublet at c between walls at +-h/2.

    Order j = 1 .. image_count/2, negative-wall image first within each order:
    odd j: ``-j h - c``, ``j h - c``; even j: ``c - j h``, ``c + j h``.

    Returns
    -------
    ndarray, shape (image_count,) + shape of c
        Image y positions [m].
    """
    c = np.asarray(lateral_offset_m, dtype=float)
    h = np.asarray(tunnel_width_m, dtype=float)
    rows = []
    for order in range(1, image_count // 2 + 1):
        if order % 2:
            rows += [-order * h - c, order * h - c]
        else:
            rows += [c - order * h, c + order * h]
    return np.array(np.broadcast_arrays(*rows))


def default_equivalent_radius_m(box_length_m: FloatOrArray,
                                box_width_m: FloatOrArray) -> FloatArray:
    """Radius of the circle with the planform section's area, ``sqrt(L w / pi)`` [m]."""
    return np.sqrt(np.asarray(box_length_m, dtype=float) * box_width_m / np.pi)
