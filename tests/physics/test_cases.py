"""The paper's Cases 1 to 5 and the yaw stand-ins (50 s runs from 30 degrees)."""
import math

import numpy as np
import pytest
import scipy.integrate

from slung_sim.errors import SlungSimError
from slung_sim.physics import analysis, cases
from slung_sim.physics.pendulum.forcing import YawForcing, make_forcing
from slung_sim.physics.pendulum.integrate import (
    StepStatus,
    free_swing_frequency_rad_s,
    resolve_forcing,
    simulate,
)
from slung_sim.physics.presets import PRESET_FORCING_GAIN_S
from slung_sim.physics.walls.models import make_wall_model

MODELS = ["paper", "images"]


def amplitude_at_end(run):
    return analysis.amplitude_at(run.time_s, run.swing_angle_rad, run.end_time_s)


@pytest.mark.parametrize("model", MODELS)
def test_case2_walls_alone_do_not_amplify_and_lower_the_frequency(case_runs, model):
    walled = case_runs[(2, model)].trajectory
    free = case_runs[(1, "none")].trajectory
    assert walled.ok
    assert amplitude_at_end(walled) == pytest.approx(walled.config.initial_angle_rad, rel=5e-3)
    assert case_runs[(2, model)].summary.verdict == "stable"
    walled_frequency = analysis.dominant_frequency_rad_s(walled.time_s, walled.swing_angle_rad)
    free_frequency = analysis.dominant_frequency_rad_s(free.time_s, free.swing_angle_rad)
    assert 0.98 * free_frequency < walled_frequency < free_frequency


def test_case3_sine_at_the_free_swing_frequency_amplifies(case_runs, base):
    run = case_runs[(3, "none")]
    assert run.trajectory.forcing.frequency_rad_s == pytest.approx(
        2 * math.pi / base.pendulum.exact_period_s(base.initial_angle_rad), rel=1e-4)
    assert run.trajectory.forcing.phase_rad == pytest.approx(math.pi / 2)
    assert run.summary.verdict == "amplifying"
    assert run.summary.growth_factor > cases.AMPLIFYING_GROWTH_FACTOR
    # Phase pi/2: the force starts at its amplitude (a cosine, in phase with the release).
    assert run.trajectory.yaw_force_n[0] == pytest.approx(base.forcing_amplitude_n, rel=1e-12)


def independent_matched_gain(config, target):
    """Gain from the walls-only orbit by energy conservation, no time stepping.

    On the orbit, I theta'^2 / 2 = E - m g l (1 - cos theta) - V_wall(l sin theta); the gain
    is target / max over the swing of |dF/dy * l cos(theta) * theta'|.
    """
    from slung_sim.physics.pendulum.integrate import total_energy_j
    from slung_sim.physics.walls.models import make_wall_model
    walls = make_wall_model(config.wall_model, config)
    amplitude = abs(config.initial_angle_rad)
    angles = np.linspace(-amplitude, amplitude, 20001)
    energy = total_energy_j(config, [config.initial_angle_rad], [0.0])[0]
    potential = total_energy_j(config, angles, np.zeros_like(angles))
    rates = np.sqrt(np.maximum(2 * (energy - potential), 0.0)
                    / config.resolved_inertia_about_pivot_kg_m2)
    _, stiffness = walls.evaluate_many(angles)
    return target / np.max(np.abs(stiffness * config.centre_distance_m * np.cos(angles) * rates))


@pytest.mark.parametrize("model", MODELS)
def test_case4_gain_matches_case3_amplitude_and_amplifies_more(case_runs, base, model):
    case4 = case_runs[(4, model)]
    case3 = case_runs[(3, "none")]
    expected = independent_matched_gain(base.replace(wall_model=model), base.forcing_amplitude_n)
    assert case4.config.forcing_gain_s == pytest.approx(expected, rel=1e-4)
    assert case4.summary.verdict == "amplifying"
    assert amplitude_at_end(case4.trajectory) > amplitude_at_end(case3.trajectory)


def test_wall_derivative_force_is_gain_times_the_time_derivative_of_the_wall_force(case_runs):
    """The chain rule dF/dt = (dF/dy)(dy/dt) against a central difference of F(t)."""
    run = case_runs[(4, "paper")]
    trajectory, gain = run.trajectory, run.config.forcing_gain_s
    dt = run.config.dt_s
    force = trajectory.wall_force_n[:-1]  # the last state of a run has no force held
    # Fourth-order central difference: its error, ~(omega dt)^4 / 30, is far below 1e-6.
    rate = (-force[4:] + 8 * force[3:-1] - 8 * force[1:-3] + force[:-4]) / (12 * dt)
    yaw = trajectory.yaw_force_n[2:-3]
    np.testing.assert_allclose(yaw, gain * rate, rtol=0, atol=1e-6 * np.max(np.abs(yaw)))


def test_preset_gain_is_the_matched_gain(base):
    assert cases.matched_wall_derivative_gain_s(base, base.forcing_amplitude_n) == pytest.approx(
        PRESET_FORCING_GAIN_S, rel=1e-8)
    assert base.forcing_gain_s == PRESET_FORCING_GAIN_S


def test_forcing_force_formulas():
    sine = YawForcing("sine", amplitude_n=0.5, frequency_rad_s=3.0, phase_rad=0.25)
    assert sine.force_n(1.7, 99.0, 99.0) == pytest.approx(0.5 * math.sin(3.0 * 1.7 + 0.25))
    derivative = YawForcing("wall_derivative", gain_s=0.2)
    assert derivative.force_n(5.0, 0.15, -0.4) == pytest.approx(0.2 * 0.15 * -0.4)
    assert YawForcing("none").force_n(1.0, 1.0, 1.0) == 0.0


def test_an_explicit_sine_frequency_is_used_and_zero_means_the_free_swing(base):
    explicit = resolve_forcing(base.replace(forcing="sine", forcing_frequency_rad_s=3.3))
    assert explicit.frequency_rad_s == 3.3
    free = resolve_forcing(base.replace(forcing="sine"))
    assert free.frequency_rad_s == free_swing_frequency_rad_s(base)


def test_the_forcing_module_runs_nothing_a_zero_sine_frequency_must_be_handed_in(base):
    sine = base.replace(forcing="sine")
    with pytest.raises(SlungSimError, match="free_swing_frequency_rad_s"):
        make_forcing(sine)
    assert make_forcing(sine, free_swing_frequency_rad_s=2.5).frequency_rad_s == 2.5
    explicit = base.replace(forcing="sine", forcing_frequency_rad_s=3.3)
    assert make_forcing(explicit, free_swing_frequency_rad_s=2.5).frequency_rad_s == 3.3


@pytest.fixture(scope="module")
def sweeps(base):
    return {model: cases.run_case5(base, PRESET_FORCING_GAIN_S, wall_model=model)
            for model in MODELS}


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_case5_amplification_grows_as_the_tunnel_narrows(sweeps, model):
    sweep = sweeps[model]["tunnel_width_m"]
    assert np.all(sweep.batch.status == StepStatus.OK)
    assert np.all(np.diff(sweep.values) > 0)
    assert np.all(np.diff(sweep.batch.amplitude_at_end_rad) < 0)


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_case5_amplification_grows_as_the_box_widens(sweeps, model):
    sweep = sweeps[model]["box_width_m"]
    assert np.all(sweep.batch.status == StepStatus.OK)
    assert np.all(np.diff(sweep.batch.amplitude_at_end_rad) > 0)


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_case5_a_box_amplifies_more_than_a_flat_plate(sweeps, model):
    sweep = sweeps[model]["flatness"]
    flat = sweep.batch.amplitude_at_end_rad[np.argmin(sweep.values)]
    box = sweep.batch.amplitude_at_end_rad[sweep.values >= 1.0]
    assert sweep.values.min() <= 0.05 and box.size
    assert np.all(box > flat)
    assert np.all(np.diff(sweep.batch.amplitude_at_end_rad) > 0)


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_case5_the_42_inch_tunnel_amplifies_more_than_the_9_ft_tunnel(case_runs, harper, model):
    case4 = case_runs[(4, model)]
    in_harper = simulate(cases.case_config(4, harper, wall_model=model,
                                           gain_s=case4.config.forcing_gain_s))
    assert in_harper.ok
    assert amplitude_at_end(case4.trajectory) > amplitude_at_end(in_harper)
    assert math.degrees(amplitude_at_end(case4.trajectory)) > 30.0


@pytest.mark.slow
def test_held_force_sweep_agrees_with_the_scalar_case4(case_runs, base):
    """With the nodes' scheme, the batch row for the 42-inch width is Case 4's stepper run."""
    held = cases.run_case5(base, PRESET_FORCING_GAIN_S, wall_model="paper",
                           staged_forces=False, tunnel_widths_m=[base.tunnel_width_m],
                           box_width_scales=[1.0], flatness_values=[1.0])
    assert held["tunnel_width_m"].batch.amplitude_at_end_rad[0] == pytest.approx(
        amplitude_at_end(case_runs[(4, "paper")].trajectory), abs=1e-5)


@pytest.mark.slow
def test_the_sweep_integrates_the_continuous_equation(sweeps, case_runs, base):
    """The default sweep's 42-inch row is the continuous Case 4 (DOP853 at rtol 1e-12),
    free of the held force's apparent damping, so it amplifies a little more."""
    sweep = sweeps["paper"]["tunnel_width_m"]
    index = int(np.argmin(np.abs(sweep.values - base.tunnel_width_m)))
    config = sweep.configs[index]
    walls = make_wall_model(config.wall_model, config)
    pendulum, length = config.pendulum, config.centre_distance_m

    def rhs(_t, state):
        angle, rate = state
        force, stiffness = walls.force_and_stiffness(length * math.sin(angle))
        force += config.forcing_gain_s * stiffness * length * math.cos(angle) * rate
        return (rate, pendulum.angular_acceleration(angle, rate, force))

    exact = scipy.integrate.solve_ivp(rhs, (0.0, config.step_count * config.dt_s),
                                      (config.initial_angle_rad, 0.0), method="DOP853",
                                      rtol=1e-12, atol=1e-14).y[:, -1]
    # RK4 at dt = 1 ms: the global error is O(dt^4), about 1e-9 rad here.
    assert sweep.batch.final_angle_rad[index] == pytest.approx(exact[0], abs=1e-8)
    held = amplitude_at_end(case_runs[(4, "paper")].trajectory)
    assert sweep.batch.amplitude_at_end_rad[index] > held


def test_verdicts():
    assert cases.verdict(StepStatus.BLEW_UP, 1.0) == "blew up"
    assert cases.verdict(StepStatus.WALL_CONTACT, math.nan) == "wall contact"
    assert cases.verdict(StepStatus.OK, 1.2) == "amplifying"
    assert cases.verdict(StepStatus.OK, 1.0) == "stable"
