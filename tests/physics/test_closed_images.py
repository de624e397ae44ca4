"""The closed section's 3-D images: no flux through any of the four walls."""
import numpy as np
import pytest

from slung_sim.physics.walls.closed.images import contact_margin_m, image_set, segment_velocity

B, H_TUNNEL, HEIGHT = 1.0668, 0.9, 0.17
Y0, Z0 = 0.21, -0.13
QX, QY = 0.7, -0.4


def _wall_points(axis, value, count=9):
    """Points on a wall: x along the stream and the wall's other coordinate."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.8, 0.8, count)
    other = rng.uniform(-0.45, 0.45, count)
    if axis == "y":
        return np.column_stack([x, np.full(count, value), other * H_TUNNEL / 0.9])
    return np.column_stack([x, other * B / 0.9, np.full(count, value)])


# Each wall with an image set symmetric about it (m -> 1 - m mirrors about y = +b/2,
# m -> -1 - m about -b/2, and likewise n for z = +-h/2): the normal velocity cancels
# image by image, so it vanishes to rounding; the body alone does not.
WALLS = [
    ("y", 0.5 * B, range(-5, 7), range(-4, 5), 1),
    ("y", -0.5 * B, range(-6, 6), range(-4, 5), 1),
    ("z", 0.5 * H_TUNNEL, range(-4, 5), range(-5, 7), 2),
    ("z", -0.5 * H_TUNNEL, range(-4, 5), range(-6, 6), 2),
]


@pytest.mark.parametrize("axis,value,m_range,n_range,component", WALLS)
def test_no_flux_through_each_wall(axis, value, m_range, n_range, component):
    points = _wall_points(axis, value)
    images = image_set(Y0, Z0, QX, QY, B, H_TUNNEL, HEIGHT, m_range, n_range)
    velocity = segment_velocity(images, points)
    body = image_set(Y0, Z0, QX, QY, B, H_TUNNEL, HEIGHT, range(1), range(1))
    own = segment_velocity(body, points)
    scale = np.max(np.abs(own[:, component]))
    assert scale > 1e-3
    assert np.max(np.abs(velocity[:, component])) < 1e-13 * scale * len(images.y_m)


def test_images_flip_the_lateral_dipole_in_the_side_walls_only():
    images = image_set(Y0, Z0, QX, QY, B, H_TUNNEL, HEIGHT, range(-1, 2), range(-1, 2))
    for y, _z, qx, qy in zip(*images[:4]):
        m = round((y - (Y0 if round((y - Y0) / B) % 2 == 0 else -Y0)) / B)
        assert qx == QX
        assert qy == (QY if m % 2 == 0 else -QY)
    assert sorted(set(np.round(images.z_m, 12))) == sorted(
        {round(n * H_TUNNEL + (-1) ** (n % 2) * Z0, 12) for n in (-1, 0, 1)})


def test_contact_margin():
    margin = contact_margin_m(0.0, 0.0, 0.0, 0.22, 0.166, 0.166, 1.0668, 1.0668)
    assert margin == pytest.approx(0.5 * (1.0668 - 0.166), rel=1e-12)
    yawed = contact_margin_m(0.3, 0.0, 0.5 * np.pi, 0.22, 0.166, 0.166, 1.0668, 1.0668)
    assert yawed == pytest.approx(0.5 * 1.0668 - 0.3 - 0.11, rel=1e-12)
    vertical = contact_margin_m(0.0, 0.4, 0.0, 0.22, 0.166, 0.166, 1.0668, 1.0)
    assert vertical == pytest.approx(0.5 - 0.4 - 0.083, rel=1e-12)
    assert contact_margin_m(0.0, 0.6, 0.0, 0.22, 0.166, 0.166, 1.0668, 1.0) < 0.0
    assert contact_margin_m(0.0, 5.0, 0.0, 0.22, 0.166, 0.166, 1.0668, np.inf) > 0.0
