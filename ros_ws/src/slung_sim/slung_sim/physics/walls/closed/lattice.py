"""Lattice sums of the closed rectangular section: points, and lines of dipoles.

Two kinds of sum live here.

* The point lattice ``S(a, c) = sum over (m, n) != (0, 0) of (m^2 a^2 + n^2 c^2)^(-3/2)``,
  the image sum of a point dipole in a duct, by two independent methods: a Bessel-K
  series (Poisson summation along one lattice direction) and an Ewald sum. The square's
  closed form ``4 zeta(3/2) beta(3/2)`` checks both.
* The sums the closed section's equivalent body needs: its images are vertical segments
  of height H of horizontal dipoles (:mod:`.images`); the line-averaged velocity they
  induce on the body is a lattice sum of the segment-segment kernels
  (:func:`stacked_kernels`, :func:`side_kernels`). :func:`duct_sums` gives it in the
  duct by Poisson summation along the sling axis (Bessel K_0, K_1 and the closed-form
  k = 0 term), :func:`side_wall_sums` with the side walls only, :func:`centre_column_sums`
  with the floor and ceiling only.

Definitions (``p`` = squared lateral distance, ``u`` = vertical distance between the two
segments' centres, both segments of height H, ``E(s) = sqrt(p + s^2)``):
``J_xx = int int (p + (z - z')^2)^(-3/2) dz dz'`` and
``J_yy = int int (1/r^3 - 3 p / r^5) dz dz'``, so that a segment of dipole density
q' = (q_x, q_y) induces at the other one the mean velocity
``(J_xx q_x, J_yy q_y) / (4 pi H)``. All kernels take complex arguments (complex step).
Derivations: docs/physics.md, "A closed test section".
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.special

from slung_sim.physics.arrays import FloatArray

#: Second-difference weights over s = u + H, u, u - H.
_WEIGHTS = (1.0, -2.0, 1.0)
#: A Bessel-K term exp(-x) below this (x above it) is dropped: e^-46 ~ 1e-20.
BESSEL_CUTOFF: float = 46.0


# -- the point lattice ------------------------------------------------------------------
def dirichlet_beta(s: float) -> float:
    """beta(s) = sum_{k>=0} (-1)^k (2k + 1)^-s = 4^-s (zeta(s, 1/4) - zeta(s, 3/4)) (Hurwitz)."""
    return float(4.0 ** -s * (scipy.special.zeta(s, 0.25) - scipy.special.zeta(s, 0.75)))


def square_lattice_sum() -> float:
    """``sum' (m^2 + n^2)^(-3/2) = 4 zeta(3/2) beta(3/2)`` (Hardy's factorization)."""
    return 4.0 * float(scipy.special.zeta(1.5)) * dirichlet_beta(1.5)


def lattice_sum_bessel(a: float, c: float) -> float:
    """``sum' (m^2 a^2 + n^2 c^2)^(-3/2)`` by Poisson summation over m (Bessel K_1).

    ``= 2 zeta(3)/a^3 + 4 zeta(2)/(a c^2)
    + (8/a) sum_{n,k>=1} (2 pi k/a) K_1(2 pi k n c/a)/(n c)``; the double series converges
    like ``exp(-2 pi k n c / a)`` (fastest with a <= c).
    """
    if a > c:
        a, c = c, a
    total = 2.0 * float(scipy.special.zeta(3.0)) / a ** 3 + 4.0 * (math.pi ** 2 / 6.0) / (a * c * c)
    n_max = int(BESSEL_CUTOFF * a / (2.0 * math.pi * c)) + 2
    n = np.arange(1, n_max + 1, dtype=float)[:, None]
    k = np.arange(1, n_max + 1, dtype=float)[None, :]
    x = 2.0 * math.pi * k * n * c / a
    omega = 2.0 * math.pi * k / a
    terms = np.where(x < 2.0 * BESSEL_CUTOFF, omega * scipy.special.k1e(x) * np.exp(-x) / (n * c),
                     0.0)
    # Smallest first: sum in descending x.
    ordered = np.sort(terms.ravel())
    return total + (8.0 / a) * float(np.sum(ordered))


def lattice_sum_ewald(a: float, c: float, eta: float | None = None) -> float:
    """``sum' (m^2 a^2 + n^2 c^2)^(-3/2)`` by Ewald's split (incomplete gamma functions).

    ``Gamma(3/2) S = sum' Gamma(3/2, eta r^2) / r^3
    + (pi / A) (2 sqrt(eta) + sum'_G (|G|/2) Gamma(-1/2, |G|^2 / (4 eta))) - (2/3) eta^(3/2)``,
    A = a c the cell, G the reciprocal lattice (2 pi m / a, 2 pi n / c). ``eta`` defaults
    to ``pi / A`` (both series then fall like ``exp(-pi r^2 / A)``).
    """
    area = a * c
    eta = math.pi / area if eta is None else float(eta)
    reach = math.ceil(math.sqrt(2.0 * BESSEL_CUTOFF / (eta * min(a, c) ** 2))) + 2
    m_grid, n_grid = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1),
                                 indexing="ij")
    m, n = m_grid.ravel().astype(float), n_grid.ravel().astype(float)
    keep = (m != 0.0) | (n != 0.0)
    m, n = m[keep], n[keep]
    r = np.hypot(m * a, n * c)
    x = eta * r * r
    # Gamma(3/2, x) = sqrt(x) e^-x + (sqrt(pi)/2) erfc(sqrt(x)).
    upper = np.sqrt(x) * np.exp(-x) + 0.5 * math.sqrt(math.pi) * scipy.special.erfc(np.sqrt(x))
    direct = np.sort(upper / r ** 3)
    g = np.hypot(2.0 * math.pi * m / a, 2.0 * math.pi * n / c)
    y = g * g / (4.0 * eta)
    # Gamma(-1/2, y) = 2 e^-y / sqrt(y) - 2 sqrt(pi) erfc(sqrt(y)).
    gamma_half = 2.0 * np.exp(-y) / np.sqrt(y) - 2.0 * math.sqrt(math.pi) * scipy.special.erfc(
        np.sqrt(y))
    reciprocal = np.sort(0.5 * g * gamma_half)
    value = float(np.sum(direct)) + (math.pi / area) * (
        2.0 * math.sqrt(eta) + float(np.sum(reciprocal))) - (2.0 / 3.0) * eta ** 1.5
    return float(value / (0.5 * math.sqrt(math.pi)))


# -- segment kernels ---------------------------------------------------------------------
def stacked_kernels(p: Any, u: Any, height: float) -> tuple[Any, ...]:
    """Two segments one above the other (``u >= H``): J_xx, J_yy and their p, u slopes.

    Returns ``(J_xx, J_yy, dJ_xx/dp, dJ_yy/dp, dJ_xx/du, dJ_yy/du)``. With
    ``F(s) = 1/(E + s)``: ``J_xx = D2[F]``, ``J_yy = D2[1/E] - J_xx`` (D2 the second
    difference over s = u + H, u, u - H), stable down to p = 0 (the segments' own
    column). Plain arithmetic: floats, complex numbers and arrays (and numba) alike.
    """
    jxx = 0.0 * (p + u)
    inv_sum = 0.0 * (p + u)
    dxx_dp = 0.0 * (p + u)
    dinv_dp = 0.0 * (p + u)
    dxx_du = 0.0 * (p + u)
    dinv_du = 0.0 * (p + u)
    for index in range(3):
        weight = _WEIGHTS[index]
        s = u + (1.0 - index) * height
        e = np.sqrt(p + s * s)
        f = 1.0 / (e + s)
        jxx = jxx + weight * f
        inv_sum = inv_sum + weight / e
        dxx_dp = dxx_dp - weight * 0.5 * f * f / e
        dinv_dp = dinv_dp - weight * 0.5 / (e * e * e)
        dxx_du = dxx_du - weight * f / e
        dinv_du = dinv_du - weight * s / (e * e * e)
    return (jxx, inv_sum - jxx, dxx_dp, dinv_dp - dxx_dp, dxx_du, dinv_du - dxx_du)


def side_kernels(p: Any, height: float) -> tuple[Any, ...]:
    """Two segments side by side at the same height (u = 0, p > 0): J_xx, J_yy, their p slopes.

    ``J_xx = 2 H^2 / (p (E + rho))``, ``J_yy = -2 H^2 / (p E)`` with ``rho = sqrt(p)``,
    ``E = sqrt(p + H^2)``. Returns ``(J_xx, J_yy, dJ_xx/dp, dJ_yy/dp)``.
    """
    h2 = height * height
    rho = np.sqrt(p)
    e = np.sqrt(p + h2)
    jxx = 2.0 * h2 / (p * (e + rho))
    jyy = -2.0 * h2 / (p * e)
    dxx = -2.0 * h2 * (1.0 + 0.5 * p / (e * rho)) / (p * p * (e + rho))
    dyy = h2 * (2.0 * e * e + p) / (p * p * e * e * e)
    return jxx, jyy, dxx, dyy


# -- the floor and ceiling column --------------------------------------------------------
def centre_column_sums(z0: Any, tunnel_height_m: float, height: float) -> Any:
    """sum over n != 0 of J(0, u_n): the body's own images in the floor and ceiling.

    J_xx = J_yy on the column (p = 0). With a = H / (2h), q+- = 1/2 -+ z0/h:
    ``(1/(2h)) (2 psi(1) - psi(1+a) - psi(1-a))
    + (1/(4h)) sum_q (2 psi(q) - psi(q+a) - psi(q-a))`` (digamma psi; complex-safe).
    """
    h = tunnel_height_m
    a = height / (2.0 * h)
    psi = scipy.special.psi
    even = (2.0 * psi(1.0) - psi(1.0 + a) - psi(1.0 - a)) / (2.0 * h)
    odd = 0.0 * z0
    for q in (0.5 - z0 / h, 0.5 + z0 / h):
        odd = odd + (2.0 * psi(q) - psi(q + a) - psi(q - a)) / (4.0 * h)
    return even + odd


# -- the duct: Poisson summation along the sling axis ------------------------------------
def _lateral_distance(y0: FloatArray, m: int, width: float) -> FloatArray:
    """|y_m - y0| of lateral image column m: ``|m b|`` (m even) or ``|m b - 2 y0|`` (odd)."""
    if m % 2 == 0:
        return np.full_like(y0, abs(m) * width)
    return np.abs(m * width - 2.0 * y0)


def duct_sums(y0: FloatArray, z0: FloatArray, tunnel_width_m: float, tunnel_height_m: float,
              height: float) -> tuple[FloatArray, FloatArray]:
    """``(sum' J_xx, sum' (-1)^m J_yy)`` over every image of the duct (real positions).

    Columns m != 0 (lateral images) by Poisson summation in z over their images in the
    floor and ceiling (period 2h; the periodized triangle ``Lambda`` has Fourier
    coefficients ``c_0 = H^2/(2h)``, ``c_k = (2h/(pi k)^2) sin^2(pi k H/(2h))``):
    ``sum_n J = c_0 f(0) (2) + 2 sum_k c_k f(omega_k) (1 + (-1)^k cos(2 pi k z0/h))`` with
    ``f_xx(w) = 2 w K_1(w rho)/rho`` and ``f_yy(w) = -2 w K_1(w rho)/rho - 2 w^2 K_0(w rho)``;
    the k = 0 terms over all m are the 2-D strip's gains ``(H/h) alpha^2 (1/3 + sec^2)``
    times 2H. Column 0 by :func:`centre_column_sums`.
    """
    y0 = np.asarray(y0, dtype=float)
    z0 = np.asarray(z0, dtype=float)
    b, h, big_h = tunnel_width_m, tunnel_height_m, height
    alpha_sq = (0.5 * math.pi / b) ** 2
    sec_sq = 1.0 / np.cos(math.pi * y0 / b) ** 2
    scale = 2.0 * big_h * (big_h / h)
    sum_xx = scale * alpha_sq * (1.0 / 3.0 + sec_sq)
    sum_yy = scale * alpha_sq * (sec_sq - 1.0 / 3.0)
    sum_xx = sum_xx + centre_column_sums(z0, h, big_h).real
    sum_yy = sum_yy + centre_column_sums(z0, h, big_h).real
    rho_min = b - 2.0 * float(np.max(np.abs(y0))) if y0.size else b
    k_max = int(BESSEL_CUTOFF * h / (math.pi * rho_min)) + 1
    k = np.arange(1, k_max + 1, dtype=float)
    omega = math.pi * k / h
    c_k = (2.0 * h / (math.pi * k) ** 2) * np.sin(0.5 * omega * big_h) ** 2
    phase = 1.0 + (-1.0) ** k * np.cos(2.0 * omega[None, :] * z0.ravel()[:, None])
    m_max = int(BESSEL_CUTOFF * h / (math.pi * b)) + 2
    flat_y = y0.ravel()
    extra_xx = np.zeros(flat_y.size)
    extra_yy = np.zeros(flat_y.size)
    for m in range(-m_max, m_max + 1):
        if m == 0:
            continue
        rho = _lateral_distance(flat_y, m, b)[:, None]
        x = omega[None, :] * rho
        live = x < BESSEL_CUTOFF
        if not np.any(live):
            continue
        decay = np.where(live, np.exp(-np.minimum(x, BESSEL_CUTOFF)), 0.0)
        k1 = scipy.special.k1e(x) * decay
        k0 = scipy.special.k0e(x) * decay
        f_xx = 2.0 * omega * k1 / rho
        f_yy = -2.0 * omega * k1 / rho - 2.0 * omega * omega * k0
        weight = 2.0 * c_k * phase
        sign = -1.0 if m % 2 else 1.0
        extra_xx += np.sum(weight * f_xx, axis=1)
        extra_yy += sign * np.sum(weight * f_yy, axis=1)
    return (sum_xx + extra_xx.reshape(y0.shape), sum_yy + extra_yy.reshape(y0.shape))


def near_image_sums(y0: FloatArray, z0: FloatArray, tunnel_width_m: float,
                    tunnel_height_m: float, height: float) -> tuple[FloatArray, FloatArray]:
    """``(sum J_xx, sum (-1)^m J_yy)`` over the 8 images with |m|, |n| <= 1 (h = inf: 2)."""
    b, h = tunnel_width_m, tunnel_height_m
    total_xx = np.zeros(np.broadcast(y0, z0).shape)
    total_yy = np.zeros_like(total_xx)
    for m in (-1, 1):
        p = (m * b - 2.0 * np.asarray(y0)) ** 2
        jxx, jyy, _, _ = side_kernels(p, height)
        total_xx = total_xx + jxx
        total_yy = total_yy - jyy
    if math.isinf(h):
        return total_xx, total_yy
    for n in (-1, 1):
        u = h - 2.0 * n * np.asarray(z0)
        for m in (-1, 0, 1):
            p = (m * b - 2.0 * np.asarray(y0)) ** 2 if m else 0.0 * u
            jxx, jyy, *_ = stacked_kernels(p, u, height)
            total_xx = total_xx + jxx
            total_yy = total_yy + (-jyy if m else jyy)
    return total_xx, total_yy


# -- side walls only, floor and ceiling only ---------------------------------------------
def side_wall_sums(y0: FloatArray, tunnel_width_m: float, height: float,
                   terms: int = 400) -> tuple[FloatArray, FloatArray]:
    """``(sum' J_xx, sum' (-1)^m J_yy)`` with the side walls alone (h = inf).

    The images m = +-1 .. +-terms summed (:func:`side_kernels`), the rest by the kernels'
    far expansions ``J_xx = H^2/rho^3 - H^4/(4 rho^5)``,
    ``J_yy = -2 H^2/rho^3 + H^4/rho^5`` summed in Hurwitz zeta functions.
    """
    y0 = np.asarray(y0, dtype=float)
    b = tunnel_width_m
    h2 = height * height
    sum_xx = np.zeros_like(y0)
    sum_yy = np.zeros_like(y0)
    for m in sorted(range(-terms, terms + 1), key=abs, reverse=True):
        if m == 0:
            continue
        p = _lateral_distance(y0, m, b) ** 2
        jxx, jyy, _, _ = side_kernels(p, height)
        sum_xx = sum_xx + jxx
        sum_yy = sum_yy + (-jyy if m % 2 else jyy)
    zeta = scipy.special.zeta
    # Beyond |m| = terms: even m = 2i (|i| > terms/2), odd m = 2i + 1.
    first_even = terms // 2 + 1
    tail3_even = 2.0 * zeta(3.0, first_even) / (2.0 * b) ** 3
    tail5_even = 2.0 * zeta(5.0, first_even) / (2.0 * b) ** 5
    i_plus = (terms + 1) // 2  # first i with 2i + 1 > terms
    tail3_odd = 0.0 * y0
    tail5_odd = 0.0 * y0
    for sign in (1.0, -1.0):
        q = i_plus + 0.5 - sign * y0 / b
        tail3_odd = tail3_odd + zeta(3.0, q) / (2.0 * b) ** 3
        tail5_odd = tail5_odd + zeta(5.0, q) / (2.0 * b) ** 5
    sum_xx = sum_xx + h2 * (tail3_even + tail3_odd) - 0.25 * h2 * h2 * (tail5_even + tail5_odd)
    sum_yy = sum_yy + (-2.0 * h2 * tail3_even + h2 * h2 * tail5_even) \
        - (-2.0 * h2 * tail3_odd + h2 * h2 * tail5_odd)
    return sum_xx, sum_yy
