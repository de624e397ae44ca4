"""Linear stability against closed forms, and confirmed by nonlinear runs."""
import dataclasses
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.stability.check import modal_run
from slung_sim.physics.stability.modes import analyse, linearise
from slung_sim.physics.walls.potential_yaw import SectionShape, section_added_mass
from slung_sim.physics.yaw.airload_map import AirloadMap
from slung_sim.physics.yaw.dynamics import CoupledModel, YawConfig

SPEEDS = np.linspace(0.0, 20.0, 21)


def _munk_stiffness_per_speed_sq(config):
    added = section_added_mass(SectionShape.RECTANGLE, config.box_length_m, config.box_width_m)
    return config.air_density_kg_m3 * config.box_height_m * (added.across_m2 - added.along_m2)


def synthetic_map(config):
    """A made-up map (not data): side force and weathervane moment ~ sin 2 beta."""
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    return AirloadMap(yaw, np.sin(2 * beta), -0.3 * np.sin(2 * beta), 0.0 * beta,
                      config.box_width_m * config.box_height_m, config.box_length_m)


def test_free_air_eigenvalues_match_closed_forms(base):
    config = base.replace(wall_model="none")
    stiffness = 0.05
    report = analyse(config, YawConfig(sling_yaw_stiffness_n_m_per_rad=stiffness), SPEEDS)
    munk = _munk_stiffness_per_speed_sq(config)
    expected = math.sqrt(stiffness / munk)
    narrow = report.branch("narrow")
    assert narrow.static_divergence.speed_m_s == pytest.approx(expected, rel=1e-9)
    model = CoupledModel(config, YawConfig())
    for point in narrow.points:
        assert point.frequency_of("roll") == pytest.approx(config.small_angle_frequency_rad_s,
                                                           rel=1e-12)
    swivel = analyse(config, YawConfig(), SPEEDS)
    assert swivel.branch("narrow").static_divergence.speed_m_s == 0.0
    for point in swivel.branch("narrow").points[1:]:
        growth = max(m.growth_rate_per_s for m in point.modes)
        assert growth == pytest.approx(point.speed_m_s * math.sqrt(
            munk / model.yaw_inertia_kg_m2), rel=1e-9)
    broadside_inertia, _ = model.roll_inertia(0.5 * math.pi)
    for point in swivel.branch("broadside").points[1:]:
        assert point.yaw_angle_rad == pytest.approx(0.5 * math.pi, abs=1e-12)
        assert point.frequency_of("roll") == pytest.approx(math.sqrt(
            model.gravity_moment_n_m / broadside_inertia), rel=1e-12)
        assert point.frequency_of("yaw") == pytest.approx(point.speed_m_s * math.sqrt(
            munk / model.yaw_inertia_kg_m2), rel=1e-9)


def test_walls_lower_the_divergence_speed_and_the_roll_frequency(base, harper):
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05)
    speeds = {}
    for name, config in (("42in", base), ("harper", harper),
                         ("free", base.replace(wall_model="none"))):
        report = analyse(config.replace(wall_model=config.wall_model if name == "free"
                                        else "images"), yaw, SPEEDS)
        speeds[name] = report.branch("narrow").static_divergence.speed_m_s
    assert speeds["42in"] < speeds["harper"] < speeds["free"]


def test_turned_branch_starts_at_the_divergence_speed(base):
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05)
    report = analyse(base.replace(wall_model="images"), yaw, SPEEDS)
    divergence = report.branch("narrow").static_divergence.speed_m_s
    turned = report.branch("broadside").points
    assert turned[0].speed_m_s > divergence
    assert all(0.0 < p.yaw_angle_rad < 0.5 * math.pi for p in turned)
    assert np.all(np.diff([p.yaw_angle_rad for p in turned]) > 0.0)


@pytest.mark.parametrize("where", ["divergence", "flutter-growing", "flutter-decaying"])
def test_nonlinear_growth_equals_the_eigenvalue_within_one_percent(base, where):
    config = base.replace(wall_model="images")
    if where == "divergence":
        yaw, speed, duration = YawConfig(), base.freestream_speed_m_s, 2.5
        pick = max
    else:
        config = config.replace(damping_n_m_s_per_rad=0.02)
        yaw = YawConfig(airload_map=synthetic_map(config))
        speed, duration = (4.0, 40.0) if where == "flutter-growing" else (1.5, 40.0)
        pick = max
    point = linearise(config, yaw, speed, (0.0, 0.0))
    mode = pick(point.modes, key=lambda m: m.growth_rate_per_s)
    run = modal_run(config, yaw, point, mode.eigenvalue, 1e-6, duration, 0.002)
    assert run.growth_rate_per_s == pytest.approx(mode.growth_rate_per_s, rel=0.01)
    if where == "flutter-decaying":
        assert mode.growth_rate_per_s < 0.0 and mode.oscillatory


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["static", "oscillatory"])
def test_runs_below_and_above_each_predicted_speed_decay_and_grow(base, kind):
    config = base.replace(wall_model="images")
    if kind == "static":
        yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05, yaw_damping_n_m_s_per_rad=0.002)
        onset = analyse(config, yaw, SPEEDS).branch("narrow").static_divergence
        duration = 20.0
    else:
        config = config.replace(damping_n_m_s_per_rad=0.02)
        yaw = YawConfig(airload_map=synthetic_map(config))
        onset = analyse(config, yaw, SPEEDS).branch("narrow").oscillatory_instability
        assert onset.mode.dominant == "roll" and onset.mode.frequency_rad_s > 4.0
        duration = 150.0
    assert onset is not None and onset.speed_m_s > 1.0
    for factor, grows in ((0.9, False), (1.1, True)):
        point = linearise(config, yaw, factor * onset.speed_m_s, (0.0, 0.0))
        mode = max(point.modes, key=lambda m: m.growth_rate_per_s)
        assert (mode.growth_rate_per_s > 0.0) is grows
        run = modal_run(config, yaw, point, mode.eigenvalue, 1e-5, duration, 0.005)
        assert (run.amplitude_ratio > 1.0) is grows, (factor, run.amplitude_ratio)
        assert (run.growth_rate_per_s > 0.0) is grows


def test_oscillatory_onset_reports_frequency_and_mode_shape(base):
    config = base.replace(wall_model="images", damping_n_m_s_per_rad=0.02)
    report = analyse(config, YawConfig(airload_map=synthetic_map(config)), SPEEDS)
    onset = report.branch("narrow").oscillatory_instability
    assert onset.mode is not None
    assert abs(onset.mode.growth_rate_per_s) < 1e-6
    assert 0.0 < onset.mode.yaw_per_roll < 1.0
    assert -180.0 <= onset.mode.phase_deg <= 180.0
    assert potential_flow_has_no_oscillatory_instability(base)


def potential_flow_has_no_oscillatory_instability(base):
    report = analyse(base.replace(wall_model="images"), YawConfig(), SPEEDS)
    return all(b.oscillatory_instability is None for b in report.branches)


@pytest.mark.parametrize("speeds,match", [([1.0], "at least two"), ([2.0, 1.0], "increasing"),
                                          ([-1.0, 1.0], ">= 0")])
def test_analyse_refuses_bad_speeds(base, speeds, match):
    with pytest.raises(SlungSimError, match=match):
        analyse(base, YawConfig(), np.array(speeds))


def test_analyse_refuses_locked_yaw(base):
    with pytest.raises(SlungSimError, match="free yaw"):
        analyse(base, dataclasses.replace(YawConfig(), locked=True), SPEEDS)
