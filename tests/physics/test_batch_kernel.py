"""The compiled batch kernel: the rotation trigonometry, its fallback, threads, stops."""
import math

import numpy as np
import pytest

from slung_sim.physics.batch import kernel_common
from slung_sim.physics.batch.pendulum import simulate_batch
from slung_sim.physics.pendulum.integrate import StepStatus, simulate

LIMIT = kernel_common.SMALL_ANGLE_LIMIT_RAD
ULP_OF_ONE = np.finfo(float).eps


def test_rotation_polynomial_is_sine_and_cosine_to_rounding():
    deltas = np.concatenate([np.linspace(-LIMIT, LIMIT, 4001), [1e-300, -1e-12, 3e-8]])
    for delta in deltas:
        sine, cosine = kernel_common.small_sincos(float(delta))
        # Within two rounding steps of the correctly rounded values.
        assert abs(sine - math.sin(delta)) <= 2 * ULP_OF_ONE * abs(math.sin(delta)), delta
        assert abs(cosine - math.cos(delta)) <= 2 * ULP_OF_ONE, delta


def test_large_stage_increments_take_exact_trigonometry(base):
    """A spinning pendulum at a coarse dt: |dt theta'| crosses the polynomial's limit."""
    config = base.replace(wall_model="none", tunnel_width_m=100.0, dt_s=0.03,
                          initial_rate_rad_s=10.0, duration_s=6.0)
    assert config.dt_s * config.initial_rate_rad_s > LIMIT  # the fallback must run
    run = simulate(config)
    batch = simulate_batch([config], keep_steps=True)
    assert run.ok and batch.status[0] == StepStatus.OK
    # The pendulum goes over the top: tens of radians, agreeing to rounding.
    assert abs(run.swing_angle_rad[-1]) > 10.0
    np.testing.assert_allclose(batch.swing_angle_rad[:, 0], run.swing_angle_rad,
                               rtol=1e-13, atol=1e-12)


def test_result_does_not_depend_on_the_thread_count(base):
    configs = [base.replace(wall_model=m, tunnel_width_m=w, duration_s=3.0,
                            forcing="wall_derivative")
               for m in ("paper", "images") for w in (1.0668, 1.5, 2.7432, 1.2)]
    one = simulate_batch(configs, keep_steps=True, threads=1)
    for threads in (2, 3, 16):
        many = simulate_batch(configs, keep_steps=True, threads=threads)
        np.testing.assert_array_equal(many.swing_angle_rad, one.swing_angle_rad)
        np.testing.assert_array_equal(many.final_rate_rad_s, one.final_rate_rad_s)
        np.testing.assert_array_equal(many.frequency_rad_s, one.frequency_rad_s)


def test_a_chunk_whose_runs_all_stop_keeps_their_last_state(base):
    """Two contacts in one thread's chunk, two runs going on in the other's."""
    push = base.replace(wall_model="images", forcing="wall_derivative", forcing_gain_s=3.0,
                        duration_s=20.0)
    configs = [push, push.replace(forcing_gain_s=4.0), base.replace(duration_s=20.0),
               base.replace(duration_s=20.0, wall_model="images")]
    batch = simulate_batch(configs, keep_steps=True, threads=2)
    assert list(batch.status) == [StepStatus.WALL_CONTACT] * 2 + [StepStatus.OK] * 2
    for i, config in enumerate(configs):
        run = simulate(config)
        stop = batch.stop_step[i]
        assert stop == run.time_s.size - 1
        np.testing.assert_allclose(batch.swing_angle_rad[:stop + 1, i], run.swing_angle_rad,
                                   rtol=0, atol=1e-12)
        assert np.all(batch.swing_angle_rad[stop:, i] == batch.swing_angle_rad[stop, i])
        assert batch.final_rate_rad_s[i] == pytest.approx(run.swing_rate_rad_s[-1], abs=1e-9)


def test_threads_must_be_positive(base):
    from slung_sim.errors import SlungSimError
    with pytest.raises(SlungSimError, match="threads=0"):
        simulate_batch([base.replace(duration_s=0.1)], threads=0)
