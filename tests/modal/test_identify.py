"""Modal identification against sums of damped sinusoids with known poles, and the model."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import identify_modes, zero_amplitude
from slung_sim.modal.sweep import Disturbance, SweepTask, identify_run, run_speeds
from slung_sim.physics.stability.modes import linearise
from slung_sim.physics.yaw.airload_map import AirloadMap
from slung_sim.physics.yaw.dynamics import FourLegSling, YawConfig

TIME = np.arange(0.0, 30.0, 0.002)


def damped(amplitude, sigma, omega, phase, time=TIME):
    return amplitude * np.exp(sigma * time) * np.cos(omega * time + phase)


def test_noise_free_poles_are_recovered_to_rounding():
    swing = damped(0.03, -0.02, 4.5, 0.3) + damped(0.01, -0.05, 2.0, 1.0) + 0.002
    result = identify_modes(TIME, {"swing": swing})
    found = sorted((m.growth_rate_per_s, m.frequency_rad_s) for m in result.modes)
    assert [f for _, f in found] == pytest.approx([2.0, 4.5], rel=1e-9)
    assert sorted(g for g, _ in found) == pytest.approx([-0.05, -0.02], rel=1e-7)
    assert result.mode_of("swing").frequency_rad_s == pytest.approx(4.5, rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_modes_five_percent_apart_in_noise_within_their_intervals(seed):
    rng = np.random.default_rng(seed)
    truth = ((-0.03, 4.5), (-0.06, 4.5 * 1.05))
    clean = damped(0.02, *truth[0], 0.0) + damped(0.015, *truth[1], 2.0)
    noisy = clean + rng.normal(0.0, 2e-3, TIME.size)   # SNR ~ 10 per sample
    result = identify_modes(TIME, {"swing": noisy})
    modes = sorted(result.modes, key=lambda m: m.frequency_rad_s)
    assert len(modes) == 2
    for mode, (sigma, omega) in zip(modes, truth):
        # 99.9 %: three seeds x four quantities must not fail by chance.
        low, high = mode.interval("frequency", 0.999)
        assert low < omega < high
        low, high = mode.interval("growth_rate", 0.999)
        assert low < sigma < high
        assert mode.frequency_stderr_rad_s < 0.01 * omega


def test_interval_widths_scale_with_the_noise():
    rng = np.random.default_rng(4)
    clean = damped(0.02, -0.03, 4.5, 0.0)
    widths = []
    for level in (1e-3, 4e-3):
        mode = identify_modes(TIME, {"swing": clean + rng.normal(0, level, TIME.size)}).modes[0]
        widths.append(mode.frequency_stderr_rad_s)
    assert widths[1] / widths[0] == pytest.approx(4.0, rel=0.3)


def test_shared_poles_across_channels_and_gaps():
    yaw = damped(0.02, -0.01, 1.3, 0.0)
    swing = damped(0.03, -0.02, 4.5, 0.0) + 0.05 * yaw
    swing[1000:1100] = np.nan
    result = identify_modes(TIME, {"swing": swing, "yaw": yaw})
    assert result.gaps_bridged == 100
    assert result.mode_of("yaw").frequency_rad_s == pytest.approx(1.3, rel=1e-6)
    assert result.mode_of("swing").frequency_rad_s == pytest.approx(4.5, rel=1e-6)
    assert result.mode_of("yaw").dominant == "yaw"


@pytest.mark.parametrize("bad,match", [
    ({"swing": np.full(TIME.size, np.nan)}, "not finite"),
    ({}, "no channel"),
    ({"swing": np.zeros(TIME.size)}, "oscillatory"),
])
def test_bad_runs_are_refused_with_a_reason(bad, match):
    with pytest.raises(SlungSimError, match=match):
        identify_modes(TIME, bad)


def test_zero_amplitude_extrapolation_is_exact_for_a_quadratic_law():
    base = identify_modes(TIME, {"yaw": damped(0.02, -0.01, 1.3, 0.0)}).modes[0]
    large = base._replace(frequency_rad_s=1.3 + 0.5 * 0.04 ** 2, amplitudes={"yaw": 0.04})
    small = base._replace(frequency_rad_s=1.3 + 0.5 * 0.02 ** 2, amplitudes={"yaw": 0.02})
    assert zero_amplitude(large, small, "yaw").frequency_rad_s == pytest.approx(1.3, rel=1e-12)


def synthetic_map(config):
    """A made-up map (not data): side force and weathervane moment ~ sin 2 beta."""
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    return AirloadMap(yaw, np.sin(2 * beta), -0.3 * np.sin(2 * beta), 0.0 * beta,
                      config.box_width_m * config.box_height_m, config.box_length_m)


@pytest.mark.parametrize("case", ["four-leg", "airload-map"])
def test_model_runs_match_the_linear_eigenvalues(base, case):
    config = base.replace(wall_model="images", forcing="none")
    if case == "four-leg":
        yaw, speed = YawConfig(four_leg_sling=FourLegSling(0.02, 0.05, 0.25),
                               yaw_damping_n_m_s_per_rad=0.002), 2.5
    else:
        config = config.replace(damping_n_m_s_per_rad=0.02)
        yaw, speed = YawConfig(airload_map=synthetic_map(config)), 1.5
    point = linearise(config, yaw, speed, (0.0, 0.0))
    run = run_speeds([SweepTask(config, yaw, speed, Disturbance(
        math.radians(1.0), math.radians(1.0), 40.0, 0.002, 0.0))])[0]
    identified = identify_run(run)
    for linear in point.modes:
        channel = "swing" if linear.dominant == "roll" else "yaw"
        mode = identified.identification.mode_of(channel)
        assert mode.frequency_rad_s == pytest.approx(linear.frequency_rad_s, rel=0.01)
        zeta = -linear.growth_rate_per_s / abs(linear.eigenvalue)
        assert mode.damping_ratio == pytest.approx(zeta, abs=0.005)
