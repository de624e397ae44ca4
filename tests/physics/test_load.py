"""The compound pendulum: inertia, frequency, sling length, exact period."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.pendulum import load


def test_inertia_matches_quadrature_over_the_box():
    """I_P = m (w^2 + H^2)/12 + m l^2 against a midpoint quadrature of r^2 dm."""
    mass, width, height, centre = 1.7, 0.2, 0.12, 0.5
    n = 400
    y = (np.arange(n) + 0.5) / n * width - width / 2
    z = -centre + (np.arange(n) + 0.5) / n * height - height / 2
    yy, zz = np.meshgrid(y, z)
    quadrature = mass * np.mean(yy ** 2 + zz ** 2)
    analytic = load.inertia_about_pivot_kg_m2(mass, width, height, centre)
    assert analytic == pytest.approx(quadrature, rel=1e-5)


@pytest.mark.parametrize("frequency", [2.0, 4.51, 6.0])
@pytest.mark.parametrize("width,height", [(0.16625, 0.16625), (0.3, 0.05)])
def test_sling_length_gives_the_frequency_asked_for(frequency, width, height):
    sling = load.sling_length_for_frequency(frequency, width, height)
    centre = load.centre_distance_m(sling, height)
    pendulum = load.PendulumParameters(
        mass_kg=2.0, centre_distance_m=centre,
        inertia_about_pivot_kg_m2=load.inertia_about_pivot_kg_m2(2.0, width, height, centre))
    assert pendulum.small_angle_frequency_rad_s == pytest.approx(frequency, rel=1e-12)


def test_sling_length_for_an_impossible_frequency_raises():
    with pytest.raises(SlungSimError, match=r"frequency_rad_s=50\.0"):
        load.sling_length_for_frequency(50.0, 0.16625, 0.16625)


@pytest.mark.parametrize("amplitude_deg", [1e-4, 10.0, 30.0, 90.0, 150.0])
def test_exact_period_against_the_series(amplitude_deg):
    """4 K(k)/omega_0 against the series 2 pi/omega_0 (1 + k^2/4 + 9 k^4/64 + ...)."""
    pendulum = load.PendulumParameters(mass_kg=1.0, centre_distance_m=0.5,
                                       inertia_about_pivot_kg_m2=0.3)
    k = math.sin(math.radians(amplitude_deg) / 2)
    series = sum((math.comb(2 * n, n) / 4 ** n) ** 2 * k ** (2 * n) for n in range(400))
    expected = 2 * math.pi / pendulum.small_angle_frequency_rad_s * series
    assert pendulum.exact_period_s(math.radians(amplitude_deg)) == pytest.approx(expected,
                                                                                 rel=1e-10)


def test_equation_of_motion_signs_and_moment_arm():
    pendulum = load.PendulumParameters(mass_kg=1.5, centre_distance_m=0.47,
                                       inertia_about_pivot_kg_m2=0.34,
                                       damping_n_m_s_per_rad=0.01)
    # Gravity restores, damping opposes the rate, a +y force drives theta up.
    assert pendulum.angular_acceleration(0.2, 0.0, 0.0) < 0.0
    assert pendulum.angular_acceleration(0.0, 1.0, 0.0) == pytest.approx(-0.01 / 0.34)
    angle = 0.4
    expected = (-1.5 * load.STANDARD_GRAVITY_M_S2 * 0.47 * math.sin(angle)
                + 0.47 * math.cos(angle) * 2.0) / 0.34
    assert pendulum.angular_acceleration(angle, 0.0, 2.0) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("angle, rate", [(0.0, 1.3), (0.4, -2.0), (-1.1, 0.7), (3.0, 0.0)])
def test_centre_kinematics_lies_on_the_sling_circle(angle: float, rate: float) -> None:
    from slung_sim.physics.pendulum.load import centre_kinematics

    length = 0.47
    y, z, vy, vz = centre_kinematics(length, angle, rate)
    assert math.hypot(y, z) == pytest.approx(length, rel=1e-15)
    assert y * vy + z * vz == pytest.approx(0.0, abs=1e-15)       # tangent to the circle
    assert math.hypot(vy, vz) == pytest.approx(length * abs(rate), rel=1e-14)
    # The velocity is the time derivative of the position along theta(t) = angle + rate t.
    h = 1e-6
    y_plus, z_plus, _, _ = centre_kinematics(length, angle + rate * h, rate)
    y_minus, z_minus, _, _ = centre_kinematics(length, angle - rate * h, rate)
    assert (y_plus - y_minus) / (2 * h) == pytest.approx(vy, abs=1e-8)
    assert (z_plus - z_minus) / (2 * h) == pytest.approx(vz, abs=1e-8)


def test_centre_kinematics_of_an_unmeasured_angle_is_unmeasured() -> None:
    from slung_sim.physics.pendulum.load import centre_kinematics

    assert all(math.isnan(v) for v in centre_kinematics(0.47, math.nan, 1.0))
