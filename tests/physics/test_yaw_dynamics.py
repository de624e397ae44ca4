"""Roll and yaw: locked yaw is the existing model bit for bit; energy; the sling; inputs."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics import cases
from slung_sim.physics.pendulum.integrate import StepStatus, simulate
from slung_sim.physics.yaw.dynamics import (
    CoupledModel,
    FourLegSling,
    Scheme,
    State,
    YawConfig,
    box_yaw_inertia_kg_m2,
    simulate_coupled,
)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
@pytest.mark.parametrize("wall_model", ["paper", "images", "images-4"])
def test_locked_yaw_reproduces_every_case_bit_for_bit(base, case, wall_model):
    config = cases.case_config(case, base.replace(duration_s=8.0), wall_model=wall_model)
    existing = simulate(config)
    coupled = simulate_coupled(config, YawConfig(locked=True), Scheme.HELD)
    assert coupled.status is existing.status
    assert np.array_equal(coupled.swing_angle_rad, existing.swing_angle_rad)
    assert np.array_equal(coupled.swing_rate_rad_s, existing.swing_rate_rad_s)
    assert np.array_equal(coupled.lateral_force_n[:-1],
                          (existing.wall_force_n + existing.yaw_force_n)[:-1])
    assert np.all(coupled.yaw_angle_rad == 0.0) and np.all(coupled.yaw_rate_rad_s == 0.0)


@pytest.mark.parametrize("changes", [{"tunnel_width_m": 1.5}, {"box_width_m": 0.2078},
                                     {"box_height_m": 0.0831}])
def test_locked_yaw_reproduces_case5_variants_with_the_stepper(base, changes):
    config = cases.case_config(4, base.replace(duration_s=5.0)).replace(**changes)
    existing = simulate(config)
    coupled = simulate_coupled(config, YawConfig(locked=True), Scheme.HELD)
    assert np.array_equal(coupled.swing_angle_rad, existing.swing_angle_rad)
    assert np.array_equal(coupled.swing_rate_rad_s, existing.swing_rate_rad_s)


def test_locked_yaw_reproduces_a_wall_contact(base):
    config = base.replace(wall_model="paper", forcing="wall_derivative", forcing_gain_s=2.0,
                          duration_s=30.0)
    existing = simulate(config)
    coupled = simulate_coupled(config, YawConfig(locked=True), Scheme.HELD)
    assert existing.status is StepStatus.WALL_CONTACT
    assert coupled.status is StepStatus.WALL_CONTACT
    assert np.array_equal(coupled.swing_angle_rad, existing.swing_angle_rad)


def _energy(model, run):
    return np.array([float(np.real(model.energy_j(State(*s)))) for s in zip(
        run.swing_angle_rad, run.swing_rate_rad_s, run.yaw_angle_rad, run.yaw_rate_rad_s)])


@pytest.mark.slow
@pytest.mark.parametrize("yaw", [
    YawConfig(initial_yaw_rad=0.3),
    YawConfig(initial_yaw_rad=1.2, initial_yaw_rate_rad_s=0.5,
              four_leg_sling=FourLegSling(0.05, 0.1386, 0.25)),
    YawConfig(initial_yaw_rad=0.4, section="ellipse", sling_yaw_stiffness_n_m_per_rad=0.05)])
def test_energy_is_conserved_with_walls_and_yaw_over_50_s(base, yaw):
    """No damping, no map: the potential-flow loads derive from a potential."""
    config = base.replace(wall_model="images", initial_angle_rad=0.45, duration_s=50.0,
                          dt_s=0.002)
    run = simulate_coupled(config, yaw)
    assert run.status is StepStatus.OK
    model = CoupledModel(config, yaw)
    energy = _energy(model, run)
    assert np.ptp(run.yaw_angle_rad) > 0.5  # yaw really moves
    assert np.max(np.abs(energy - energy[0])) < 1e-9 * energy[0]


def test_energy_drift_falls_as_dt_to_the_fourth(base):
    config = base.replace(wall_model="images", initial_angle_rad=0.45, duration_s=4.0)
    yaw = YawConfig(initial_yaw_rad=0.3)
    drifts = []
    for dt in (0.04, 0.02):
        run = simulate_coupled(config.replace(dt_s=dt), yaw)
        energy = _energy(CoupledModel(config, yaw), run)
        drifts.append(np.max(np.abs(energy - energy[0])))
    assert 10.0 < drifts[0] / drifts[1] < 40.0


def test_damping_removes_energy_and_the_turn_goes_broadside(base):
    config = base.replace(wall_model="none", initial_angle_rad=0.0, duration_s=20.0,
                          dt_s=0.002)
    yaw = YawConfig(initial_yaw_rad=0.05, yaw_damping_n_m_s_per_rad=0.01)
    run = simulate_coupled(config, yaw)
    assert abs(run.yaw_angle_rad[-1] - 0.5 * math.pi) < 0.01
    energy = _energy(CoupledModel(config, yaw), run)
    assert np.all(np.diff(energy) <= 1e-12)


def test_four_leg_sling_stiffness_and_inertia_defaults(base):
    legs = FourLegSling(0.05, 0.1386, 0.25)
    model = CoupledModel(base, YawConfig(four_leg_sling=legs))
    expected = base.mass_kg * base.gravity_m_s2 * 0.05 * 0.1386 / 0.25
    assert model.yaw_stiffness_n_m_per_rad() == pytest.approx(expected, rel=1e-15)
    step = 1e-30
    slope = np.imag(model.sling_moment_n_m(1j * step)) / step
    assert slope == pytest.approx(-expected, rel=1e-12)
    for yaw in (0.3, 1.1):
        numeric = -np.imag(model.sling_potential_j(yaw + 1j * step)) / step
        assert numeric == pytest.approx(float(model.sling_moment_n_m(yaw)), rel=1e-12)
    assert model.yaw_inertia_kg_m2 == box_yaw_inertia_kg_m2(base)
    inertia, _ = model.roll_inertia(0.5 * math.pi)
    assert inertia == pytest.approx(base.mass_kg * (base.box_length_m ** 2
                                                    + base.box_height_m ** 2) / 12.0
                                    + base.mass_kg * base.centre_distance_m ** 2, rel=1e-14)


@pytest.mark.parametrize("changes,match", [
    ({"sling_yaw_stiffness_n_m_per_rad": -1.0}, "sling_yaw_stiffness_n_m_per_rad=-1.0"),
    ({"yaw_damping_n_m_s_per_rad": math.nan}, "yaw_damping_n_m_s_per_rad=nan"),
    ({"section": "square"}, "section='square'"),
    ({"locked": True, "initial_yaw_rad": 0.1}, "locked yaw"),
    ({"four_leg_sling": FourLegSling(0.05, 0.0, 0.2)}, "bottom_radius_m"),
    ({"four_leg_sling": FourLegSling(0.05, 0.1, 0.2), "sling_yaw_stiffness_n_m_per_rad": 1.0},
     "not both"),
])
def test_bad_yaw_parameters_are_refused(changes, match):
    with pytest.raises(SlungSimError, match=match):
        YawConfig(**changes)


def test_free_yaw_refuses_a_stand_in(base):
    with pytest.raises(SlungSimError, match="forcing='sine' with free yaw"):
        simulate_coupled(base.replace(forcing="sine", forcing_frequency_rad_s=4.4,
                                      duration_s=1.0), YawConfig())
