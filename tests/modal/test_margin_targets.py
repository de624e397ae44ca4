"""Issue 20's targets: divergence and onset speeds predicted from subcritical model runs.

The truth is ``slung-stability``'s linear analysis (physics.stability.analyse) of the
same configuration; the predictions come from time-domain runs below it only.
"""
import math

import numpy as np
import pytest

from slung_sim.modal.sweep import (
    SWING,
    Disturbance,
    SweepTask,
    combine,
    expand,
    run_speeds,
    sweep_points,
    trends,
)
from slung_sim.physics.stability.modes import analyse
from slung_sim.physics.yaw.dynamics import FourLegSling, YawConfig

FOUR_LEG = FourLegSling(0.02, 0.05, 0.25)
COUNTS_PER_REVOLUTION = 4096
TRACKING_NOISE_RAD = math.radians(0.1)


@pytest.fixture(scope="module")
def tunnel(base):
    return base.replace(wall_model="images", forcing="none")


@pytest.fixture(scope="module")
def divergence_speed(tunnel):
    report = analyse(tunnel, YawConfig(four_leg_sling=FOUR_LEG), np.linspace(0.0, 5.0, 51))
    return report.branch("narrow").static_divergence.speed_m_s


def _tasks(config, yaw, top_speed, count=6, disturbance=None):
    return [SweepTask(config, yaw, float(s), disturbance or Disturbance())
            for s in np.linspace(0.3 * top_speed / 0.85, top_speed, count)]


@pytest.mark.parametrize("fraction,tolerance", [(0.85, 0.03), (0.70, 0.05)])
def test_static_divergence_from_subcritical_runs(tunnel, divergence_speed, fraction, tolerance):
    yaw = YawConfig(four_leg_sling=FOUR_LEG)
    points = sweep_points(_tasks(tunnel, yaw, fraction * divergence_speed))
    static = trends(points).static
    assert static.zero_speed_m_s == pytest.approx(divergence_speed, rel=tolerance)
    low, high = static.band_m_s
    assert low < divergence_speed < high


def _quantised_and_noisy(runs, seed):
    rng = np.random.default_rng(seed)
    step = 2.0 * math.pi / COUNTS_PER_REVOLUTION
    noisy = []
    for run in runs:
        swing, yaw = (np.round(angle / step) * step
                      + rng.normal(0.0, TRACKING_NOISE_RAD, angle.size)
                      for angle in (run.swing_angle_rad, run.yaw_angle_rad))
        noisy.append(run._replace(swing_angle_rad=swing, yaw_angle_rad=yaw))
    return noisy


@pytest.mark.parametrize("seed", [0, 1])
def test_static_divergence_through_quantisation_and_tracking_noise(tunnel, divergence_speed,
                                                                   seed):
    yaw = YawConfig(four_leg_sling=FOUR_LEG)
    tasks = _tasks(tunnel, yaw, 0.85 * divergence_speed)
    points = combine(tasks, _quantised_and_noisy(run_speeds(expand(tasks)), seed))
    static = trends(points).static
    assert static.zero_speed_m_s == pytest.approx(divergence_speed, rel=0.05)
    low, high = static.band_m_s
    assert low < divergence_speed < high


def synthetic_map(config):
    from slung_sim.physics.yaw.airload_map import AirloadMap
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    return AirloadMap(yaw, np.sin(2 * beta), -0.3 * np.sin(2 * beta), 0.0 * beta,
                      config.box_width_m * config.box_height_m, config.box_length_m)


@pytest.mark.slow
@pytest.mark.parametrize("fraction", [0.85, 0.70])
def test_oscillatory_onset_from_subcritical_runs(tunnel, fraction):
    config = tunnel.replace(damping_n_m_s_per_rad=0.02)
    yaw = YawConfig(airload_map=synthetic_map(config))
    onset = analyse(config, yaw, np.linspace(0.0, 20.0, 21)).branch(
        "narrow").oscillatory_instability
    assert onset is not None and onset.mode.dominant == "roll"
    points = sweep_points(_tasks(config, yaw, fraction * onset.speed_m_s,
                                 disturbance=Disturbance(duration_s=40.0)))
    predicted = trends(points).damping[SWING]
    assert predicted.zero_speed_m_s == pytest.approx(onset.speed_m_s, rel=0.05)
