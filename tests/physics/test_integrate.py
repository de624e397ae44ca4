"""The RK4 stepper, simulate, the batch stepper, stops and blow-ups."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics import analysis
from slung_sim.physics.batch.pendulum import simulate_batch
from slung_sim.physics.pendulum.integrate import (
    PendulumStepper,
    StepStatus,
    simulate,
    total_energy_j,
)
from slung_sim.physics.walls.models import make_wall_model


def test_case1_amplitude_and_exact_large_amplitude_period(case_runs, base):
    run = case_runs[(1, "none")].trajectory
    start_deg = math.degrees(base.initial_angle_rad)
    assert run.ok and run.end_time_s == pytest.approx(base.duration_s)
    _, peaks = analysis.peak_envelope(run.time_s, run.swing_angle_rad)
    assert np.max(np.abs(np.degrees(peaks) - start_deg)) < 0.1
    end = analysis.amplitude_at(run.time_s, run.swing_angle_rad, base.duration_s)
    assert abs(math.degrees(end) - start_deg) < 0.1
    exact = base.pendulum.exact_period_s(base.initial_angle_rad)
    assert analysis.mean_period_s(run.time_s, run.swing_angle_rad) == pytest.approx(exact,
                                                                                     rel=1e-4)
    assert analysis.dominant_frequency_rad_s(run.time_s, run.swing_angle_rad) == pytest.approx(
        2 * math.pi / exact, rel=1e-4)


def test_rk4_is_fourth_order(base):
    """Halving dt cuts the largest error of a 5 s free swing 16 times."""
    reference = simulate(base.replace(wall_model="none", dt_s=1e-4, duration_s=5.0))
    errors = []
    for dt in (0.01, 0.005):
        run = simulate(base.replace(wall_model="none", dt_s=dt, duration_s=5.0))
        every = round(dt / 1e-4)
        errors.append(np.max(np.abs(run.swing_angle_rad - reference.swing_angle_rad[::every])))
    assert 15.0 < errors[0] / errors[1] < 17.0


def test_time_is_step_index_times_dt_never_accumulated(base):
    config = base.replace(dt_s=0.1, duration_s=1000.0, wall_model="none")
    stepper = PendulumStepper(config)
    for _ in range(7777):
        stepper.step(0.0, 0.0)
    assert stepper.step_index == 7777
    assert stepper.time_s == 7777 * 0.1  # exact; a running sum of 0.1 would drift
    stepper.reset()
    assert (stepper.step_index, stepper.time_s, stepper.swing_angle_rad) == (
        0, 0.0, config.initial_angle_rad)


@pytest.mark.parametrize("wall_model,forcing", [("paper", "wall_derivative"),
                                                ("images", "sine"), ("images-4", "none")])
def test_simulate_is_the_stepper_fed_through_message_values(base, wall_model, forcing):
    """A lockstep node graph (float64 through LoadState/WallForce) reproduces simulate bitwise."""
    config = base.replace(wall_model=wall_model, forcing=forcing, duration_s=2.0,
                          forcing_frequency_rad_s=4.4)
    offline = simulate(config)
    walls = make_wall_model(wall_model, config)
    stepper = PendulumStepper(config)
    angles = [stepper.swing_angle_rad]
    for _ in range(config.step_count):
        load_state = np.float64(stepper.swing_angle_rad)  # LoadState.swing_angle_rad
        wall = walls.evaluate(float(load_state))
        message = np.array([wall.lateral_force_n, wall.stiffness_n_per_m], dtype=np.float64)
        stepper.step(float(message[0]), float(message[1]))
        angles.append(stepper.swing_angle_rad)
    np.testing.assert_array_equal(np.array(angles), offline.swing_angle_rad)


def test_held_force_energy_drift_is_first_order_in_dt(base):
    """With the walls' potential counted, energy drifts only by the held-force error."""
    drifts = []
    for dt in (0.002, 0.001):
        config = base.replace(wall_model="images", dt_s=dt, duration_s=20.0)
        run = simulate(config)
        energy = total_energy_j(config, run.swing_angle_rad[::100], run.swing_rate_rad_s[::100])
        drifts.append(abs(energy[-1] - energy[0]) / energy[0])
    assert drifts[1] < 2e-3
    assert 1.8 < drifts[0] / drifts[1] < 2.2


@pytest.mark.slow
def test_case2_energy_with_the_walls_potential_is_conserved(base):
    """Forces at every RK4 stage: the energy, walls' potential included, stays constant."""
    configs = [base.replace(wall_model=model) for model in ("paper", "images")]
    batch = simulate_batch(configs, staged_forces=True)
    for i, config in enumerate(configs):
        start = total_energy_j(config, [config.initial_angle_rad], [0.0])[0]
        end = total_energy_j(config, batch.final_angle_rad[i:i + 1],
                             batch.final_rate_rad_s[i:i + 1])[0]
        walls_potential = make_wall_model(config.wall_model, config).potential_energy_j(
            config.centre_distance_m * math.sin(config.initial_angle_rad))
        assert abs(walls_potential) > 1e-3 * start  # the walls' potential matters here
        assert abs(end - start) < 1e-9 * start


def test_batch_held_matches_simulate(base):
    configs = [base.replace(wall_model=m, forcing=f, duration_s=8.0, tunnel_width_m=w)
               for m, f, w in [("paper", "wall_derivative", 1.0668), ("images", "none", 1.3),
                               ("none", "sine", 2.0), ("images-6", "wall_derivative", 1.2)]]
    batch = simulate_batch(configs, keep_steps=True)
    for i, config in enumerate(configs):
        run = simulate(config)
        np.testing.assert_allclose(batch.swing_angle_rad[:, i], run.swing_angle_rad,
                                   rtol=0, atol=1e-12)
        assert batch.amplitude_at_end_rad[i] == pytest.approx(
            analysis.amplitude_at(run.time_s, run.swing_angle_rad, run.end_time_s), abs=1e-5)
        assert batch.frequency_rad_s[i] == pytest.approx(
            2 * math.pi / analysis.mean_period_s(run.time_s, run.swing_angle_rad), rel=1e-3)


def test_batch_keeps_steps_only_when_asked(base):
    configs = [base.replace(duration_s=1.0)] * 3
    light = simulate_batch(configs)
    assert light.swing_angle_rad is None and light.time_s is None
    heavy = simulate_batch(configs, keep_steps=True)
    assert heavy.swing_angle_rad.shape == (1001, 3)
    np.testing.assert_array_equal(heavy.swing_angle_rad[-1], light.final_angle_rad)


def test_batch_rejects_mixed_steps(base):
    with pytest.raises(SlungSimError, match="dt_s"):
        simulate_batch([base, base.replace(dt_s=0.002)])
    with pytest.raises(SlungSimError, match="at least one"):
        simulate_batch([])


def strong_push(base):
    return base.replace(wall_model="images", forcing="wall_derivative", forcing_gain_s=3.0,
                        duration_s=20.0)


def test_wall_contact_stops_the_run_and_is_reported(base):
    config = strong_push(base)
    run = simulate(config)
    assert run.status is StepStatus.WALL_CONTACT and run.status.label == "wall_contact"
    assert "wall contact" in run.message and run.end_time_s < 20.0
    assert abs(run.lateral_offset_m[-1]) >= config.max_lateral_offset_m
    assert np.all(np.abs(run.lateral_offset_m[:-1]) < config.max_lateral_offset_m)
    batch = simulate_batch([config, base.replace(duration_s=20.0)])
    assert list(batch.status) == [StepStatus.WALL_CONTACT, StepStatus.OK]
    assert batch.stop_step[0] == run.time_s.size - 1
    assert math.isnan(batch.amplitude_at_end_rad[0])
    assert batch.final_angle_rad[0] == pytest.approx(run.swing_angle_rad[-1], abs=1e-9)


def test_blow_up_is_caught_not_returned_as_numbers(base):
    # A force near the float64 limit in a tunnel too wide to reach: the RK4 sum overflows.
    config = base.replace(wall_model="none", forcing="sine", forcing_amplitude_n=1e308,
                          forcing_frequency_rad_s=1.0, duration_s=1.0, tunnel_width_m=100.0)
    run = simulate(config)
    assert run.status is StepStatus.BLEW_UP and "blew up" in run.message
    assert np.all(np.isfinite(run.swing_angle_rad)) and np.all(np.isfinite(run.swing_rate_rad_s))
    batch = simulate_batch([config, base.replace(duration_s=1.0)])
    assert list(batch.status) == [StepStatus.BLEW_UP, StepStatus.OK]
    assert batch.stop_step[0] == run.time_s.size - 1
    assert np.all(np.isfinite(batch.final_angle_rad))


def test_step_never_raises_on_bad_input_and_stays_stopped(base):
    stepper = PendulumStepper(base)
    stepper.step(0.0, 0.0)
    outcome = stepper.step(float("nan"), 0.0)
    assert outcome.status is StepStatus.BLEW_UP and "non-finite" in outcome.message
    assert outcome.step_index == 1 and math.isfinite(outcome.swing_angle_rad)
    again = stepper.step(0.0, 0.0)
    assert again == outcome and stepper.step_index == 1
    stepper.reset()
    assert stepper.status is StepStatus.OK


def test_a_continued_stepper_carries_the_state_into_a_new_config(base):
    config = base.replace(wall_model="none", duration_s=2.0)
    first = PendulumStepper(config)
    for _ in range(300):
        first.step(0.0, 0.0)
    second = first.continued(config.replace(damping_n_m_s_per_rad=0.05))
    reference = PendulumStepper(config)
    for _ in range(300):
        reference.step(0.0, 0.0)
    assert (second.step_index, second.time_s, second.swing_angle_rad) == (
        300, reference.time_s, reference.swing_angle_rad)
    assert second.config.damping_n_m_s_per_rad == 0.05
    energy_before = config.pendulum.mechanical_energy_j(second.swing_angle_rad,
                                                        second.swing_rate_rad_s)
    for _ in range(1000):
        second.step(0.0, 0.0)
    assert config.pendulum.mechanical_energy_j(second.swing_angle_rad,
                                               second.swing_rate_rad_s) < energy_before
