"""Wall aerodynamics against classical potential-flow theory, derived independently."""
import itertools
import math
import re
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.walls import models as walls
from slung_sim.physics.walls.base import (
    MODEL_IMAGES_TRUNCATED,
    WallForceResult,
    WallGeometry,
    parse_wall_model_name,
)
from slung_sim.physics.walls.models import make_wall_model

REPO = Path(__file__).resolve().parents[2]
MSG = REPO / "ros_ws" / "src" / "slung_interfaces" / "msg" / "WallForce.msg"
WALLED = ["paper", "images", "images-2", "images-10"]


def geometry(base, **changes):
    return WallGeometry.from_config(base.replace(**changes) if changes else base)


def full_complex_velocity(z, geo, c):
    """dw/dz of the stream, the doublet and all its images (closed form, derived here)."""
    alpha = math.pi / (2 * geo.tunnel_width_m)
    mu = geo.doublet_strength_m3_s
    return geo.freestream_speed_m_s + mu * alpha ** 2 * (
        -1.0 / np.sinh(alpha * (z - 1j * c)) ** 2 + 1.0 / np.cosh(alpha * (z + 1j * c)) ** 2)


@pytest.mark.parametrize("a_over_h", [0.01, 0.05, 0.1, 0.2])
def test_centred_blockage_is_allen_and_vincenti(base, a_over_h):
    """epsilon = (pi^2 / 3) (a / h)^2 for a centred cylinder of radius a."""
    h = base.tunnel_width_m
    model = make_wall_model("images", base.replace(equivalent_radius_m=a_over_h * h))
    result = model.evaluate(0.0)
    assert result.blockage_velocity_ratio == pytest.approx(math.pi ** 2 / 3 * a_over_h ** 2,
                                                           rel=1e-12)


@pytest.mark.parametrize("offset_fraction", [-0.3, -0.1, 0.05, 0.2, 0.35])
def test_walls_are_streamlines_of_the_closed_form(base, offset_fraction):
    geo = geometry(base)
    c = offset_fraction * geo.tunnel_width_m
    x = np.linspace(-3.0, 3.0, 61)
    for wall_y in (0.5 * geo.tunnel_width_m, -0.5 * geo.tunnel_width_m):
        v = -np.imag(full_complex_velocity(x + 1j * wall_y, geo, c))
        assert np.max(np.abs(v)) < 1e-12 * geo.freestream_speed_m_s


@pytest.mark.parametrize("offset_fraction", [-0.35, -0.2, 0.0, 0.1, 0.3])
def test_lagally_force_equals_the_blasius_contour_integral(base, offset_fraction):
    """F_x - i F_y = (i rho / 2) oint (dw/dz)^2 dz around the body, times the height."""
    geo = geometry(base)
    c = offset_fraction * geo.tunnel_width_m
    radius = 0.4 * (0.5 * geo.tunnel_width_m - abs(c))
    phi = np.linspace(0.0, 2 * math.pi, 4096, endpoint=False)
    z = 1j * c + radius * np.exp(1j * phi)
    dz_dphi = 1j * radius * np.exp(1j * phi)
    integral = np.mean(full_complex_velocity(z, geo, c) ** 2 * dz_dphi) * 2 * math.pi
    blasius = 0.5j * geo.air_density_kg_m3 * integral * geo.box_height_m
    model = make_wall_model("images", geo)
    force, _ = model.force_and_stiffness(c)
    scale = math.pi ** 4 * geo.air_density_kg_m3 * geo.doublet_strength_m3_s ** 2 \
        * geo.box_height_m / (2 * geo.tunnel_width_m ** 3)
    assert -blasius.imag == pytest.approx(force, rel=1e-8, abs=1e-10 * scale)
    assert abs(blasius.real) < 1e-10 * scale  # no drag in potential flow


@pytest.mark.parametrize("name", WALLED)
def test_force_is_zero_at_the_centre_and_antisymmetric(base, name):
    model = make_wall_model(name, base)
    assert model.evaluate(0.0).lateral_force_n == pytest.approx(0.0, abs=1e-15)
    for angle in (0.05, 0.3, 0.6):
        plus, minus = model.evaluate(angle), model.evaluate(-angle)
        assert minus.lateral_force_n == pytest.approx(-plus.lateral_force_n, rel=1e-12)
        assert minus.stiffness_n_per_m == pytest.approx(plus.stiffness_n_per_m, rel=1e-12)


@pytest.mark.parametrize("name", WALLED)
@pytest.mark.parametrize("angle", [-0.9, -0.4, 0.02, 0.5, 0.9])
def test_force_pulls_toward_the_nearer_wall(base, name, angle):
    result = make_wall_model(name, base).evaluate(angle)
    assert result.lateral_force_n * result.lateral_offset_m > 0.0
    assert result.positive_wall_force_n > 0.0 > result.negative_wall_force_n
    assert result.positive_wall_force_n + result.negative_wall_force_n == pytest.approx(
        result.lateral_force_n, rel=1e-10)
    assert result.pivot_moment_n_m == pytest.approx(
        base.centre_distance_m * math.cos(angle) * result.lateral_force_n, rel=1e-14)


@pytest.mark.parametrize("name", WALLED)
def test_stiffness_is_the_derivative_of_the_force(base, name):
    model = make_wall_model(name, base)
    step = 1e-6
    for y in (0.0, 0.1, -0.25, 0.4):
        plus, _ = model.force_and_stiffness(y + step)
        minus, _ = model.force_and_stiffness(y - step)
        _, stiffness = model.force_and_stiffness(y)
        assert stiffness == pytest.approx((plus - minus) / (2 * step), rel=1e-6)


@pytest.mark.parametrize("name", ["paper", "images"])
def test_walls_are_a_negative_spring_near_the_centre(base, name):
    """dF/dy > 0 at the centre: the force grows with the offset, away from the centre."""
    result = make_wall_model(name, base).evaluate(0.0)
    assert result.stiffness_n_per_m > 0.0
    small = make_wall_model(name, base).evaluate(1e-3)
    assert small.lateral_force_n == pytest.approx(
        result.stiffness_n_per_m * small.lateral_offset_m, rel=1e-4)


def test_closed_form_centre_stiffness_and_single_wall_limit(base):
    geo = geometry(base)
    rho, mu, span, h = (geo.air_density_kg_m3, geo.doublet_strength_m3_s, geo.box_height_m,
                        geo.tunnel_width_m)
    model = make_wall_model("images", geo)
    assert model.force_and_stiffness(0.0)[1] == pytest.approx(
        math.pi ** 5 * rho * mu ** 2 * span / (2 * h ** 4), rel=1e-12)
    # Close to one wall the nearest image dominates: F -> pi rho mu^2 H / (2 d^3).
    for gap in (1e-2, 1e-3):
        c = 0.5 * h - gap
        single = math.pi * rho * mu ** 2 * span / (2 * gap ** 3)
        assert model.force_and_stiffness(c)[0] / single == pytest.approx(1.0, abs=10 * gap / h)


def brute_force_series(geo, c, orders):
    """Sum 4 pi rho mu^2 H / s^3 over images up to the given reflection order."""
    j = np.arange(1, orders + 1, dtype=float)
    h = geo.tunnel_width_m
    positive = np.where(j % 2 == 1, j * h - c, c + j * h)
    negative = np.where(j % 2 == 1, -j * h - c, c - j * h)
    constant = 4 * math.pi * geo.air_density_kg_m3 * geo.doublet_strength_m3_s ** 2 \
        * geo.box_height_m
    return (np.sum(constant / (positive - c)[::-1] ** 3),
            np.sum(constant / (negative - c)[::-1] ** 3))


@pytest.mark.parametrize("offset_fraction", [-0.3, 0.0, 0.15, 0.4])
def test_closed_form_and_its_wall_split_equal_the_summed_series(base, offset_fraction):
    geo = geometry(base)
    c = offset_fraction * geo.tunnel_width_m
    positive, negative = brute_force_series(geo, c, 200_000)
    result = make_wall_model("images", geo).evaluate(
        math.asin(c / geo.centre_distance_m))
    scale = abs(positive)
    assert result.positive_wall_force_n == pytest.approx(positive, rel=1e-9)
    assert result.negative_wall_force_n == pytest.approx(negative, rel=1e-9)
    assert result.lateral_force_n == pytest.approx(positive + negative, abs=1e-9 * scale)


def test_truncated_series_converges_to_the_closed_form(base):
    angle = 0.5
    exact = make_wall_model("images", base).evaluate(angle)
    # 2 (2^k - 1) images: reflection orders 1 .. 2^k - 1, so each count ends on an odd
    # order (the even orders sit at c +- j h and add no net force).
    counts = [2, 6, 14, 30, 62, 126, 254]
    force_errors, blockage_errors = [], []
    for count in counts:
        truncated = make_wall_model(f"images-{count}", base).evaluate(angle)
        assert truncated.image_count == count
        assert truncated.image_positions_m.shape == (count,)
        force_errors.append(abs(truncated.lateral_force_n - exact.lateral_force_n))
        blockage_errors.append(abs(truncated.blockage_velocity_ratio
                                   - exact.blockage_velocity_ratio))
    # The force tail falls like N^-3 (antisymmetric pairs), the blockage tail like N^-1.
    for before, after in itertools.pairwise(force_errors):
        assert after < before / 4
    for before, after in itertools.pairwise(blockage_errors):
        assert after < before / 1.8
    assert force_errors[-1] < 1e-6 * abs(exact.lateral_force_n)


def test_images_2_uses_the_papers_two_mirror_positions(base):
    angle = 0.3
    paper = make_wall_model("paper", base).evaluate(angle)
    two = make_wall_model("images-2", base).evaluate(angle)
    closed = make_wall_model("images", base).evaluate(angle)
    c, h = paper.lateral_offset_m, base.tunnel_width_m
    for result in (paper, closed):
        np.testing.assert_allclose(result.image_positions_m, [-h - c, h - c], rtol=1e-15)
    np.testing.assert_allclose(np.sort(two.image_positions_m), [-h - c, h - c], rtol=1e-15)
    assert closed.image_count == 0 and paper.image_count == 2


@pytest.mark.parametrize("name", ["paper", "images", "images-6"])
def test_potential_energy_is_minus_the_integral_of_the_force(base, name):
    model = make_wall_model(name, base)
    step = 1e-5
    for y in (0.05, -0.2, 0.3):
        derivative = (model.potential_energy_j(y + step) - model.potential_energy_j(y - step)) \
            / (2 * step)
        assert -derivative == pytest.approx(float(model.force_and_stiffness(y)[0]), rel=1e-6)
    assert model.potential_energy_j(0.0) == 0.0


def test_no_walls_model(base):
    result = make_wall_model("none", base).evaluate(0.4)
    assert (result.lateral_force_n, result.stiffness_n_per_m, result.model_code) == (0.0, 0.0, 0)
    assert result.image_positions_m.size == 0


def test_vectorized_form_matches_the_scalar_one(base):
    angles = np.linspace(-0.8, 0.8, 9)
    for name in WALLED:
        model = make_wall_model(name, base)
        forces, stiffnesses = model.evaluate_many(angles)
        for angle, force, stiffness in zip(angles, forces, stiffnesses, strict=True):
            result = model.evaluate(float(angle))
            assert force == pytest.approx(result.lateral_force_n, rel=1e-12, abs=1e-18)
            assert stiffness == pytest.approx(result.stiffness_n_per_m, rel=1e-12)


def test_model_codes_and_fields_match_the_wall_force_message():
    text = MSG.read_text()
    constants = dict(re.findall(r"^uint8 (MODEL_\w+)=(\d+)", text, re.M))
    physics_codes = {name: getattr(walls, name) for name in dir(walls)
                     if name.startswith("MODEL_")}
    assert len(physics_codes) >= 5
    assert {name: int(v) for name, v in constants.items()} == physics_codes
    # Contract version 1's fields come from WallForceResult (yaw locked); version 2's
    # yaw fields from the yawed model's loads (physics.yaw.stepper); version 3's pitch
    # fields from the roll-pitch-yaw model's (physics.spatial.stepper).
    version_1, version_2 = text.split("# -- contract version 2")
    version_2, version_3 = version_2.split("# -- contract version 3")
    field_pattern = r"^(?:float64|float64\[\]|uint32|string) (\w+)$"
    result_fields = {f.name for f in fields(WallForceResult)}
    assert set(re.findall(field_pattern, version_1, re.M)) <= result_fields
    from slung_sim.physics.yaw.stepper import CoupledWallLoads
    yaw_fields = set(re.findall(field_pattern, version_2, re.M))
    assert yaw_fields == {"yaw_moment_n_m", "airload_side_force_n"}
    assert yaw_fields <= set(CoupledWallLoads._fields)
    from slung_sim.physics.spatial.stepper import SpatialHeldLoads
    pitch_fields = set(re.findall(field_pattern, version_3, re.M))
    assert pitch_fields == {"vertical_force_n", "drag_force_n", "pitch_moment_n_m"}
    assert pitch_fields <= set(SpatialHeldLoads._fields)
    assert parse_wall_model_name("images-40") == (MODEL_IMAGES_TRUNCATED, 40)


@pytest.mark.parametrize("name", ["", "Paper", "images-", "images-0", "images-3", "images-x",
                                  "mirror", None, 3])
def test_bad_wall_model_names_raise(name):
    with pytest.raises(SlungSimError, match="wall_model="):
        parse_wall_model_name(name)


def test_evaluate_outside_the_tunnel_or_non_finite_raises(base):
    model = make_wall_model("images", base.replace(sling_length_m=1.0, initial_angle_rad=0.0))
    with pytest.raises(SlungSimError, match="outside the tunnel"):
        model.evaluate(1.2)
    with pytest.raises(SlungSimError, match="not finite"):
        model.evaluate(float("nan"))
