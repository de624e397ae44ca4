"""The closed section's lattice sums: exact values, two methods, limits, the run-time table."""
import math

import numpy as np
import pytest

from slung_sim.physics.walls.closed import lattice
from slung_sim.physics.walls.closed.table import build_table, duct_spec, near_sums

SQUARE_SUM = 9.033621683100950


def test_square_lattice_sum_is_four_zeta_beta():
    assert lattice.square_lattice_sum() == pytest.approx(SQUARE_SUM, abs=1e-12)
    assert lattice.lattice_sum_bessel(1.0, 1.0) == pytest.approx(SQUARE_SUM, abs=1e-12)
    assert lattice.lattice_sum_ewald(1.0, 1.0) == pytest.approx(SQUARE_SUM, abs=1e-12)


def test_dirichlet_beta_known_values():
    assert lattice.dirichlet_beta(3.0) == pytest.approx(math.pi ** 3 / 32.0, abs=1e-15)
    assert lattice.dirichlet_beta(2.0) == pytest.approx(0.915965594177219015, abs=1e-15)  # Catalan


@pytest.mark.parametrize("a,c", [(9.0, 7.0), (7.0, 9.0), (1.0, 3.5)])
def test_rectangular_sum_by_bessel_and_ewald_agree(a, c):
    bessel = lattice.lattice_sum_bessel(a, c)
    ewald = lattice.lattice_sum_ewald(a, c)
    assert abs(bessel - ewald) <= 1e-12 * abs(bessel)
    # Ewald's split parameter is free: the sum does not depend on it.
    for eta in (0.5, 2.0):
        assert lattice.lattice_sum_ewald(a, c, eta * math.pi / (a * c)) == pytest.approx(
            ewald, rel=1e-12)


def test_rectangular_sum_scales_as_minus_three():
    assert lattice.lattice_sum_bessel(1.8, 1.4) == pytest.approx(
        lattice.lattice_sum_bessel(9.0, 7.0) * 5.0 ** 3, rel=1e-12)


def _brute_duct(y0, z0, b, h, big_h, reach):
    """Direct sum over |m|, |n| <= reach of the segment kernels (slow; 1/reach tail)."""
    sum_xx = sum_yy = 0.0
    for m in range(-reach, reach + 1):
        dy = m * b if m % 2 == 0 else m * b - 2.0 * y0
        for n in range(-reach, reach + 1):
            if m == 0 and n == 0:
                continue
            dz = n * h if n % 2 == 0 else n * h - 2.0 * z0
            if n == 0:
                jxx, jyy, _, _ = lattice.side_kernels(dy * dy, big_h)
            else:
                jxx, jyy, *_ = lattice.stacked_kernels(dy * dy, abs(dz), big_h)
            sum_xx += jxx
            sum_yy += -jyy if m % 2 else jyy
    return sum_xx, sum_yy


def test_duct_sums_equal_the_direct_sum_extrapolated():
    """Bessel-K series against brute force over |m|, |n| <= R = 40, 80, 160 (+1).

    The square truncation's error in S_xx falls as a/R + c/R^2 (two Richardson steps
    remove it); S_yy's alternates with the parity of R (the mean of R and R + 1).
    """
    b, h, big_h, y0, z0 = 1.0, 0.8, 0.2, 0.23, -0.11
    series = lattice.duct_sums(np.array([y0]), np.array([z0]), b, h, big_h)
    brute = {reach: _brute_duct(y0, z0, b, h, big_h, reach) for reach in (40, 80, 160, 161)}
    first = [2.0 * brute[2 * r][0] - brute[r][0] for r in (40, 80)]
    extrapolated = (4.0 * first[1] - first[0]) / 3.0
    assert series[0][0] == pytest.approx(extrapolated, rel=1e-6)
    errors = [series[0][0] - brute[r][0] for r in (40, 80, 160)]
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.02)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.01)
    assert series[1][0] == pytest.approx(0.5 * (brute[160][1] + brute[161][1]), rel=1e-7)


def test_side_kernels_are_the_point_dipole_far_away_and_the_strip_close_up():
    big_h = 0.1
    far = 1e3
    jxx, jyy, _, _ = lattice.side_kernels(far ** 2, big_h)
    assert jxx == pytest.approx(big_h ** 2 / far ** 3, rel=1e-8)
    assert jyy == pytest.approx(-2.0 * big_h ** 2 / far ** 3, rel=1e-8)
    near = 1e-4
    jxx, jyy, _, _ = lattice.side_kernels(near ** 2, big_h)
    assert jxx == pytest.approx(2.0 * big_h / near ** 2, rel=2e-3)
    assert jyy == pytest.approx(-2.0 * big_h / near ** 2, rel=2e-3)


def test_floor_and_ceiling_receding_tend_to_the_side_walls_alone():
    b, big_h = 1.0, 0.3
    y0 = np.array([0.0, 0.2, -0.3])
    alone = lattice.side_wall_sums(y0, b, big_h)
    errors = []
    for h in (2.0, 4.0, 8.0, 16.0, 32.0):
        duct = lattice.duct_sums(y0, np.zeros(3), b, h, big_h)
        errors.append([np.max(np.abs(duct[i] / alone[i] - 1.0)) for i in (0, 1)])
    errors = np.array(errors)
    assert np.all(np.diff(errors[:, 0]) < 0.0) and errors[-1, 0] < 5e-3
    # The xx sum's error falls as (b/h)^2.
    assert errors[-2, 0] / errors[-1, 0] == pytest.approx(4.0, rel=0.05)
    assert errors[-1, 1] < 1e-12


def test_side_walls_receding_tend_to_the_floor_and_ceiling_alone():
    h, big_h = 1.0, 0.3
    z0 = np.array([0.0, 0.2, -0.3])
    alone = lattice.centre_column_sums(z0, h, big_h)
    errors = []
    for b in (2.0, 4.0, 8.0, 16.0, 32.0):
        duct = lattice.duct_sums(np.zeros(3), z0, b, h, big_h)
        errors.append(max(np.max(np.abs(duct[i] / alone - 1.0)) for i in (0, 1)))
    assert np.all(np.diff(errors) < 0.0) and errors[-1] < 3e-3
    assert errors[-2] / errors[-1] == pytest.approx(4.0, rel=0.05)


def test_side_wall_sums_tail_is_converged():
    y0 = np.array([0.0, 0.31])
    short = lattice.side_wall_sums(y0, 1.0, 0.4, terms=200)
    long = lattice.side_wall_sums(y0, 1.0, 0.4, terms=3000)
    for index in (0, 1):
        np.testing.assert_allclose(short[index], long[index], rtol=1e-13)


@pytest.mark.parametrize("b,h", [(1.0668, 1.0668), (2.7432, 2.1336), (1.0, math.inf)])
def test_table_matches_the_direct_sums(b, h):
    big_h, half_side = 0.16625, 0.083127
    spec = duct_spec(b, h, big_h, half_side)
    table = build_table(spec)
    rng = np.random.default_rng(7)
    y = rng.uniform(-spec.lateral_reach_m, spec.lateral_reach_m, 12)
    y[0] = spec.lateral_reach_m  # at contact with a side wall
    z = np.zeros(12) if math.isinf(h) else rng.uniform(
        -spec.vertical_reach_m, spec.vertical_reach_m, 12)
    if not math.isinf(h):
        z[1] = 0.98 * spec.vertical_reach_m  # near the ceiling
    direct = lattice.side_wall_sums(y, b, big_h) if math.isinf(h) else lattice.duct_sums(
        y, z, b, h, big_h)
    got = np.array([table.sums(a, c) for a, c in zip(y, z)])
    for index in (0, 1):
        np.testing.assert_allclose(got[:, index], direct[index], rtol=2e-12)


def test_table_slopes_are_the_sums_derivatives():
    b, h, big_h = 1.0668, 1.0668, 0.16625
    table = build_table(duct_spec(b, h, big_h, 0.083))
    step = 1e-30
    for y0, z0 in [(0.12, -0.07), (0.44, 0.3), (-0.3, 0.42)]:
        values = table.sums(y0, z0)
        by_y = table.sums(complex(y0, step), complex(z0))
        by_z = table.sums(complex(y0), complex(z0, step))
        for index in (0, 1):
            assert values[2 + index] == pytest.approx(by_y[index].imag / step, rel=1e-12)
            assert values[4 + index] == pytest.approx(by_z[index].imag / step, rel=1e-12)
        # ... and of the direct series (finite differences).
        eps = 1e-5
        plus = lattice.duct_sums(np.array([y0 + eps]), np.array([z0]), b, h, big_h)
        minus = lattice.duct_sums(np.array([y0 - eps]), np.array([z0]), b, h, big_h)
        assert values[2] == pytest.approx((plus[0][0] - minus[0][0]) / (2 * eps), rel=1e-6)


def test_near_sums_equal_the_numpy_kernels_and_their_slopes():
    b, h, big_h = 1.0, 0.9, 0.2
    step = 1e-30
    for y0, z0 in [(0.1, 0.2), (-0.35, -0.3)]:
        xx, yy = lattice.near_image_sums(np.array(y0), np.array(z0), b, h, big_h)
        values = near_sums(y0, z0, b, h, big_h, True)
        assert values[0] == pytest.approx(float(xx), rel=1e-14)
        assert values[1] == pytest.approx(float(yy), rel=1e-14)
        by_y = near_sums(complex(y0, step), complex(z0), b, h, big_h, True)
        by_z = near_sums(complex(y0), complex(z0, step), b, h, big_h, True)
        for index in (0, 1):
            assert values[2 + index] == pytest.approx(by_y[index].imag / step, rel=1e-12)
            assert values[4 + index] == pytest.approx(by_z[index].imag / step, rel=1e-12)
