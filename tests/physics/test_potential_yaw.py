"""Potential flow of the yawed section against direct Blasius integrals of the exact flow."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.walls import potential_yaw as py
from slung_sim.physics.walls.models import make_wall_model

RHO = 1.225
U = 6.7056
LENGTH, WIDTH = 0.2217, 0.1663
POINTS = 512


def _trapezoid_circle(centre, radius):
    t = 2.0 * np.pi * np.arange(POINTS) / POINTS
    z = centre + radius * np.exp(1j * t)
    dz = 1j * (z - centre) * (2.0 * np.pi / POINTS)
    return z, dz


def _blasius(velocity, z, dz, centre):
    """(F_x, F_y, M about centre) from F_x - i F_y = (i rho/2) oint w'^2 dz and
    M = Re(-rho/2 oint z w'^2 dz)."""
    square = velocity ** 2
    f = 0.5j * RHO * np.sum(square * dz)
    moment = np.real(-0.5 * RHO * np.sum((z - centre) * square * dz))
    return f.real, -f.imag, moment


@pytest.mark.parametrize("yaw_deg", [0.0, 17.0, 45.0, 72.5, 90.0, 133.0])
def test_ellipse_dipole_force_and_munk_moment_match_the_joukowski_flow(yaw_deg):
    """Exact flow past an ellipse (Joukowski map), Blasius integrated on a contour."""
    a, b = 0.5 * LENGTH, 0.5 * WIDTH
    yaw = math.radians(yaw_deg)
    k_sq = 0.25 * (a * a - b * b)
    radius = 0.5 * (a + b)
    t = 2.0 * np.pi * np.arange(POINTS) / POINTS
    zeta = 1.4 * radius * np.exp(1j * t)
    dzeta = 1j * zeta * (2.0 * np.pi / POINTS)
    rotation = np.exp(1j * yaw)
    z = rotation * (zeta + k_sq / zeta)
    dz_dzeta = rotation * (1.0 - k_sq / zeta ** 2)
    w = U * (rotation * zeta + radius ** 2 / (rotation * zeta))
    dw_dzeta = U * (rotation - radius ** 2 / (rotation * zeta ** 2))
    velocity = dw_dzeta / dz_dzeta
    dz = dz_dzeta * dzeta
    dipole = np.sum((w - U * z) * dz) / (2j * np.pi)
    fx, fy, moment = _blasius(velocity, z, dz, 0.0)

    added = py.section_added_mass(py.SectionShape.ELLIPSE, LENGTH, WIDTH)
    flow = py.section_flow(added, yaw, 0.0, math.inf, U, RHO)
    assert flow.dipole_x_m3_s == pytest.approx(dipole.real, rel=1e-12)
    assert flow.dipole_y_m3_s == pytest.approx(dipole.imag, rel=1e-9, abs=1e-15)
    scale = 0.5 * RHO * U ** 2 * LENGTH
    assert abs(fx) < 1e-12 * scale and abs(fy) < 1e-12 * scale
    assert flow.force_y_n_per_m == 0.0
    assert flow.moment_n_m_per_m == pytest.approx(moment, rel=1e-9, abs=1e-13 * scale * LENGTH)
    # Munk: (m_22 - m_11) U^2 sin cos, turning the long axis broadside.
    munk = RHO * (added.across_m2 - added.along_m2) * U ** 2 * math.sin(yaw) * math.cos(yaw)
    assert flow.moment_n_m_per_m == pytest.approx(munk, rel=1e-12, abs=1e-15)
    if 0.0 < yaw_deg < 90.0:
        assert flow.moment_n_m_per_m > 0.0


@pytest.mark.parametrize("shape", list(py.SectionShape))
@pytest.mark.parametrize("yaw_deg,offset_fraction", [(0.0, 0.0), (30.0, 0.0), (30.0, 0.3),
                                                      (90.0, -0.35), (61.0, 0.41)])
def test_walled_dipole_images_force_and_moment_match_a_blasius_integral(shape, yaw_deg,
                                                                         offset_fraction):
    """The dipole and all its images: wall condition, local flow, Lagally force, moment."""
    width = 1.0668
    offset = offset_fraction * width
    added = py.section_added_mass(shape, LENGTH, WIDTH)
    yaw = math.radians(yaw_deg)
    flow = py.section_flow(added, yaw, offset, width, U, RHO)
    dipole = flow.dipole_x_m3_s + 1j * flow.dipole_y_m3_s
    # No flow through either wall.
    x = np.linspace(-2.0, 2.0, 41)
    for wall in (0.5 * width, -0.5 * width):
        v = -np.imag(py.complex_velocity(x + 1j * wall, dipole, offset, width, U))
        assert np.max(np.abs(v)) < 1e-12 * U
    centre = 1j * offset
    z, dz = _trapezoid_circle(centre, 0.3 * (width - 2.0 * abs(offset)))
    velocity = py.complex_velocity(z, dipole, offset, width, U)
    # The local (regular) velocity at the centre, by Cauchy's formula.
    local = np.sum(velocity / (z - centre) * dz) / (2j * np.pi)
    assert local.real == pytest.approx(flow.local_u_m_s, rel=1e-12)
    assert -local.imag == pytest.approx(flow.local_v_m_s, rel=1e-9, abs=1e-14 * U)
    # The dipole answers the local stream: mu = T u_local.
    tensor = py.dipole_tensor(added, yaw)
    assert flow.dipole_x_m3_s == pytest.approx(
        tensor.xx * local.real + tensor.xy * (-local.imag), rel=1e-12)
    fx, fy, moment = _blasius(velocity, z, dz, centre)
    scale = 0.5 * RHO * U ** 2 * LENGTH
    assert abs(fx) < 1e-12 * scale
    assert flow.force_y_n_per_m == pytest.approx(fy, rel=1e-9, abs=1e-13 * scale)
    assert flow.moment_n_m_per_m == pytest.approx(moment, rel=1e-9, abs=1e-13 * scale * LENGTH)


@pytest.mark.parametrize("yaw_deg,offset", [(0.0, 0.1), (35.0, 0.0), (35.0, -0.2), (80.0, 0.3)])
def test_force_and_moment_derive_from_the_potential(yaw_deg, offset):
    """force = -dV/dc and moment = -dV/dpsi exactly (complex-step derivatives)."""
    added = py.section_added_mass(py.SectionShape.RECTANGLE, LENGTH, WIDTH)
    yaw, step = math.radians(yaw_deg), 1e-30
    flow = py.section_flow(added, yaw, offset, 1.0668, U, RHO)
    d_offset = py.section_flow(added, yaw, offset + 1j * step, 1.0668, U, RHO)
    d_yaw = py.section_flow(added, yaw + 1j * step, offset, 1.0668, U, RHO)
    assert -np.imag(d_offset.potential_j_per_m) / step == pytest.approx(
        flow.force_y_n_per_m, rel=1e-12, abs=1e-16)
    assert -np.imag(d_yaw.potential_j_per_m) / step == pytest.approx(
        flow.moment_n_m_per_m, rel=1e-12, abs=1e-16)


def test_walls_raise_the_munk_moment_most_near_a_wall():
    added = py.section_added_mass(py.SectionShape.RECTANGLE, LENGTH, WIDTH)
    yaw = math.radians(30.0)
    free = py.section_flow(added, yaw, 0.0, math.inf, U, RHO).moment_n_m_per_m
    centre = py.section_flow(added, yaw, 0.0, 1.0668, U, RHO)
    near = py.section_flow(added, yaw, 0.3, 1.0668, U, RHO)
    assert free < centre.moment_n_m_per_m < near.moment_n_m_per_m
    assert 0.0 < centre.blockage_velocity_ratio < near.blockage_velocity_ratio


def test_wall_force_depends_on_yaw_and_reduces_to_the_circle_image_series():
    """A circle's dipole is U a^2 (1 + O(a^2/h^2)): the force is the `images` model's
    times (mu/(U a^2))^2, exactly; a yawed long section pulls harder than a narrow one."""
    from slung_sim.physics.presets import load_preset
    base = load_preset("conex_42in")
    config_width = base.tunnel_width_m
    radius = base.resolved_equivalent_radius_m
    circle = py.SectionAddedMass(math.pi * radius ** 2, math.pi * radius ** 2,
                                 math.pi * radius ** 2)
    walls = make_wall_model("images", base)
    for offset in (0.05, 0.2, 0.35):
        flow = py.section_flow(circle, 0.0, offset, config_width, base.freestream_speed_m_s,
                               base.air_density_kg_m3)
        ratio = (flow.dipole_x_m3_s / (base.freestream_speed_m_s * radius ** 2)) ** 2
        existing, _ = walls.force_and_stiffness(offset)
        assert flow.force_y_n_per_m * base.box_height_m == pytest.approx(existing * ratio,
                                                                         rel=1e-12)
        assert flow.dipole_y_m3_s == 0.0
    added = py.section_added_mass(py.SectionShape.RECTANGLE, LENGTH, WIDTH)
    narrow = py.section_flow(added, 0.0, 0.2, config_width, U, RHO).force_y_n_per_m
    broad = py.section_flow(added, 0.5 * math.pi, 0.2, config_width, U, RHO).force_y_n_per_m
    assert broad > narrow > 0.0


def test_rectangle_table_values_and_range():
    for ratio, coefficient in py.RECTANGLE_ADDED_MASS_TABLE:
        assert py.rectangle_added_mass_coefficient(ratio) == pytest.approx(coefficient,
                                                                            rel=1e-14)
    values = [py.rectangle_added_mass_coefficient(r) for r in np.geomspace(0.1, 10.0, 50)]
    assert np.all(np.diff(values) < 0.0)
    with pytest.raises(SlungSimError, match="outside the added-mass table"):
        py.rectangle_added_mass_coefficient(20.0)
    with pytest.raises(SlungSimError, match="section='box'"):
        py.SectionShape.parse("box")
