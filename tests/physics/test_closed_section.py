"""The closed section as a wall model: the equivalent body, its loads, the strip limit, hooks."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.batch.pendulum import simulate_batch
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.physics.walls.base import MODEL_CLOSED, WallGeometry
from slung_sim.physics.walls.closed import lattice
from slung_sim.physics.walls.closed.body import EquivalentBody, three_d_factors
from slung_sim.physics.walls.closed.section_model import ClosedSection, make_closed_section
from slung_sim.physics.walls.models import make_wall_model
from slung_sim.physics.walls.potential_yaw import section_flow
from slung_sim.physics.walls.spatial import SpatialWallModel

STEP = 1e-30


@pytest.fixture(scope="module")
def closed(base):
    return make_closed_section(base)


def test_kappa_of_a_sphere_is_three_quarters_and_tends_to_one_when_stretched():
    sphere = three_d_factors(1.0, 1.0, 1.0)
    assert sphere.along == pytest.approx(0.75, abs=1e-14)
    assert sphere.across == pytest.approx(0.75, abs=1e-14)
    stretched = [three_d_factors(0.22, 0.166, 0.166 * 4.0 ** k) for k in range(8)]
    for column in (0, 1):
        values = [factor[column] for factor in stretched]
        assert np.all(np.diff(values) > 0.0)
        assert values[-1] == pytest.approx(1.0, abs=2e-5)


def test_conex_in_the_42_inch_is_a_closed_section(base, closed):
    assert isinstance(closed, SpatialWallModel) and closed.has_floor_and_ceiling
    assert base.tunnel_height_m == 1.0668 and closed.rest_height_m == 0.0
    kappa = closed.body.kappa
    assert 0.6 < kappa.across < kappa.along < 0.8


def test_loads_are_complex_safe_and_derive_from_the_potential(closed):
    at = (0.17, 0.03, 0.4)
    real = closed.loads(*at)
    complex_ = closed.loads(*(complex(value) for value in at))
    for got, want in zip(complex_, real):
        assert complex(got).real == pytest.approx(float(want), rel=1e-15, abs=1e-300)
        assert complex(got).imag == 0.0
    by_y = closed.loads(complex(at[0], STEP), at[1], at[2]).potential_j
    by_z = closed.loads(at[0], complex(at[1], STEP), at[2]).potential_j
    by_psi = closed.loads(at[0], at[1], complex(at[2], STEP)).potential_j
    assert real.lateral_force_n == pytest.approx(-by_y.imag / STEP, rel=1e-12)
    assert real.vertical_force_n == pytest.approx(-by_z.imag / STEP, rel=1e-12)
    assert real.yaw_moment_n_m == pytest.approx(-by_psi.imag / STEP, rel=1e-12)
    assert closed.loads(0.0, 0.0, 0.0).potential_j == 0.0


def test_loads_symmetry_and_the_walls_pull(closed):
    centred = closed.loads(0.0, 0.0, 0.0)
    assert centred.lateral_force_n == 0.0 and abs(centred.vertical_force_n) < 1e-18
    assert centred.yaw_moment_n_m == 0.0
    left, right = closed.loads(-0.2, 0.05, 0.0), closed.loads(0.2, 0.05, 0.0)
    assert right.lateral_force_n > 0.0 and right.vertical_force_n > 0.0
    assert left.lateral_force_n == pytest.approx(-right.lateral_force_n, rel=1e-12)
    assert left.vertical_force_n == pytest.approx(right.vertical_force_n, rel=1e-12)
    down = closed.loads(0.2, -0.05, 0.0)
    assert down.vertical_force_n == pytest.approx(-right.vertical_force_n, rel=1e-12)
    assert centred.blockage_velocity_ratio > 0.0


def test_stiffness_is_the_force_slope(closed):
    for at in [(0.0, 0.0, 0.0), (0.25, 0.02, 0.3)]:
        eps = 1e-6
        slope = (closed.loads(at[0] + eps, at[1], at[2]).lateral_force_n
                 - closed.loads(at[0] - eps, at[1], at[2]).lateral_force_n) / (2 * eps)
        assert closed.lateral_stiffness_n_per_m(*at) == pytest.approx(slope, rel=1e-7)
    assert closed.lateral_stiffness_n_per_m(0.0) > 0.0


def _direct_loads(b, h, big_h, body, y0, z0, yaw, stream, rho):
    """The loads from the Bessel-K series directly (finite-difference slopes), no table."""
    eps = 1e-6

    def sums(y, z):
        if math.isinf(h):
            return lattice.side_wall_sums(np.array([y]), b, big_h)
        return lattice.duct_sums(np.array([y]), np.array([z]), b, h, big_h)

    centre = sums(y0, z0)
    gains = [centre[0][0], centre[1][0]]
    for shift in ((eps, 0.0), (0.0, eps)):
        plus = sums(y0 + shift[0], z0 + shift[1])
        minus = sums(y0 - shift[0], z0 - shift[1])
        gains += [(plus[i][0] - minus[i][0]) / (2 * eps) for i in (0, 1)]
    if math.isinf(h):
        gains[4:6] = [0.0, 0.0]
    return body.solve(tuple(g / (2.0 * big_h) for g in gains), yaw, stream, rho)


@pytest.mark.parametrize("floor_and_ceiling", [True, False])
def test_model_equals_the_direct_series(base, floor_and_ceiling):
    model = make_closed_section(base, floor_and_ceiling=floor_and_ceiling)
    assert model.has_floor_and_ceiling is floor_and_ceiling
    for y0, rise, yaw in [(0.1, 0.0, 0.0), (0.3, -0.1, 0.6)]:
        direct = _direct_loads(base.tunnel_width_m, model.tunnel_height_m, base.box_height_m,
                               model.body, y0, rise, yaw, base.freestream_speed_m_s,
                               base.air_density_kg_m3)
        got = model.loads(y0, rise, yaw)
        assert got.lateral_force_n == pytest.approx(direct.lateral_force_n, rel=1e-6)
        assert got.yaw_moment_n_m == pytest.approx(direct.yaw_moment_n_m, rel=1e-10)
        assert got.blockage_velocity_ratio == pytest.approx(direct.blockage_velocity_ratio,
                                                            rel=1e-10)
        if floor_and_ceiling:
            assert got.vertical_force_n == pytest.approx(direct.vertical_force_n, rel=1e-5,
                                                         abs=1e-12)
        else:
            assert got.vertical_force_n == 0.0


def test_strip_limit_when_box_and_tunnel_are_stretched_along_the_sling():
    """H = h/2 and h = lambda b: the 3-D force, blockage and moment over the 2-D strip's
    (section_flow, the same tunnel width, times the span H) tend to 1."""
    b, length, width, stream, rho = 1.0668, 0.2217, 0.16625, 6.7, 1.225
    y0, yaw = 0.2, 0.3
    ratios = []
    for stretch in (1, 2, 4, 8, 16, 32):
        h = stretch * b
        big_h = 0.5 * h
        body = EquivalentBody(length, width, big_h)
        got = _direct_loads(b, h, big_h, body, y0, 0.0, yaw, stream, rho)
        strip = section_flow(body.added_mass, yaw, y0, b, stream, rho)
        ratios.append((got.lateral_force_n / (big_h * strip.force_y_n_per_m),
                       got.blockage_velocity_ratio / strip.blockage_velocity_ratio,
                       got.yaw_moment_n_m / (big_h * strip.moment_n_m_per_m)))
    deficits = 1.0 - np.array(ratios)
    assert np.all(deficits[1:] > 0.0) and np.all(np.diff(deficits[1:], axis=0) < 0.0)
    # The force's deficit halves with each doubling (it falls as b / H).
    assert deficits[-2, 0] / deficits[-1, 0] == pytest.approx(2.0, rel=0.15)
    assert deficits[-1, 0] < 0.03 and deficits[-1, 1] < 0.11 and deficits[-1, 2] < 0.011


def test_rest_height_from_the_config(base):
    low = make_closed_section(base.replace(box_rest_height_m=0.3))
    assert low.rest_height_m == pytest.approx(0.3 - 0.5 * 1.0668, rel=1e-15)
    assert low.loads(0.0, 0.0, 0.0).vertical_force_n < 0.0  # pulled to the nearer floor
    with pytest.raises(SlungSimError, match="box_rest_height_m"):
        base.replace(box_rest_height_m=1.0)


def test_closed_needs_a_tunnel_height(base):
    with pytest.raises(SlungSimError, match="tunnel_height_m") as error:
        base.replace(tunnel_height_m=0.0, wall_model="closed")
    assert "\n" not in str(error.value)
    geometry = WallGeometry.from_config(base.replace(tunnel_height_m=0.0))
    with pytest.raises(SlungSimError, match="tunnel_height_m > 0"):
        make_wall_model("closed", geometry)
    with pytest.raises(SlungSimError, match="tunnel_height_m"):
        ClosedSection(1.0, 0.0, 0.2, 0.1, 0.1, 5.0, 1.2)


def test_closed_wall_model_locked(base, closed):
    config = base.replace(wall_model="closed")
    walls = make_wall_model("closed", config)
    assert walls.code == MODEL_CLOSED
    offset = 0.21
    force, stiffness = walls.force_and_stiffness(offset)
    assert force == pytest.approx(float(closed.loads(offset, 0.0, 0.0).lateral_force_n),
                                  rel=1e-14)
    assert stiffness == pytest.approx(closed.lateral_stiffness_n_per_m(offset), rel=1e-12)
    many, _ = walls.force_and_stiffness(np.array([-offset, offset]))
    np.testing.assert_allclose(many, [-force, force], rtol=1e-14)
    result = walls.evaluate(0.4)
    assert result.model_code == MODEL_CLOSED and result.model_name == "closed"
    assert result.blockage_velocity_ratio > 0.0 and math.isnan(result.positive_wall_force_n)
    # The section's potential is the force's integral (the base class's quadrature).
    closed_form = walls.potential_energy_j(offset)
    quadrature = super(type(walls), walls).potential_energy_j(offset)
    assert closed_form == pytest.approx(quadrature, rel=1e-10)


def test_locked_law_is_the_section_force_to_contact(base, closed):
    walls = make_wall_model("closed", base.replace(wall_model="closed"))
    law = walls.law.laws[0]
    assert law.contact_m == pytest.approx(base.max_lateral_offset_m, rel=1e-15)
    for offset in np.linspace(0.0, 0.9999 * law.contact_m, 13)[1:]:
        force, stiffness = law.force_and_stiffness(float(offset))
        assert force == pytest.approx(float(closed.loads(offset, 0.0, 0.0).lateral_force_n),
                                      rel=1e-10)
        assert stiffness == pytest.approx(closed.lateral_stiffness_n_per_m(offset), rel=1e-9)
    columns = walls.kernel_coefficients()
    assert columns.shape[0] == 1 and columns[0, 1] == law.contact_m
    np.testing.assert_array_equal(walls.law.kernel_table()[0], law.row)


def test_locked_runs_and_the_batch_agrees(base):
    config = base.replace(wall_model="closed", duration_s=0.5)
    trajectory = simulate(config)
    assert np.all(np.isfinite(trajectory.swing_angle_rad))
    batch = simulate_batch([config], keep_steps=True)
    np.testing.assert_allclose(batch.swing_angle_rad[:, 0], trajectory.swing_angle_rad,
                               rtol=0.0, atol=1e-13)
