"""The simulator loop's pure parts: force-age percentiles, the health checks, latency
compensation, and the monitor's raw-CDR reading (no ROS graph)."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from slung_interfaces.msg import TrackedAngle
from slung_sim.errors import SlungSimError
from slung_sim.loop.health import (
    ForceAgeHistogram,
    HeldForce,
    LoopHealth,
    LoopLimits,
    OverrunKind,
    RunState,
)
from slung_sim.loop.latency import compensated_force_n, delayed_force_run
from slung_sim.monitor.cdr import angle_sample_from_cdr
from slung_sim.physics.cases import case_config
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.physics.presets import load_preset
from slung_sim.ros_common.conversions import load_state_message, seconds_from_stamp


def test_loop_package_does_not_import_rclpy() -> None:
    code = ('import sys, slung_sim.loop.health, slung_sim.loop.latency, '
            'slung_sim.monitor.cdr; sys.exit("rclpy" in sys.modules)')
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_force_age_percentiles_are_the_nearest_rank_ones(seed: int) -> None:
    ages = np.random.default_rng(seed).geometric(0.4, size=2001) - 1
    histogram = ForceAgeHistogram(max_exact=64)
    for age in ages:
        histogram.add(int(age))
    ordered = np.sort(ages)
    for q in (50.0, 99.0, 100.0):
        rank = math.ceil(q / 100.0 * ages.size)
        assert histogram.percentile(q) == ordered[rank - 1]
    assert histogram.max == ages.max() and histogram.count == ages.size
    assert histogram.mean == pytest.approx(ages.mean(), rel=1e-12)


def test_ages_beyond_the_exact_range_keep_their_true_maximum() -> None:
    histogram = ForceAgeHistogram(max_exact=8)
    for age in (0, 1, 500, 17000):
        histogram.add(age)
    assert histogram.max == 17000 and histogram.percentile(100.0) == 17000
    assert math.isnan(ForceAgeHistogram().percentile(50.0))


def test_a_force_older_than_the_limit_is_an_overrun_and_one_at_it_is_not() -> None:
    limits = LoopLimits(max_force_age_steps=2, min_tick_rate_fraction=0.95, dt_s=1e-3)
    health = LoopHealth(limits, window_s=1.0)
    assert health.check_force_age(2, 10) is None and health.healthy
    overrun = health.check_force_age(3, 11)
    assert overrun.kind is OverrunKind.FORCE_AGE and overrun.value == 3.0
    assert not health.healthy and health.overrun_count == 1
    assert '3 steps' in overrun.describe()


def test_the_tick_rate_is_judged_per_window_on_ticks_not_steps() -> None:
    dt_s = 1e-3
    health = LoopHealth(LoopLimits(2, 0.95, dt_s), window_s=0.5)
    health.restart_window(0.0)
    # 0.96 of the rate for a window: healthy; then 0.9 of it: an overrun at the window's end.
    ticks = int(0.96 * 0.5 / dt_s)
    found = [health.tick((k + 1) * 0.5 / ticks, k) for k in range(ticks)]
    assert not any(found) and health.last_window_rate_hz == pytest.approx(0.96 / dt_s)
    ticks = int(0.90 * 0.5 / dt_s)
    found = [health.tick(0.5 + (k + 1) * 0.5 / ticks, k) for k in range(ticks)]
    assert [o.kind for o in found if o] == [OverrunKind.TICK_RATE]
    # A timer that stopped altogether is caught by the watchdog's check.
    assert health.check_rate(2.0, 0).value == 0.0


def test_run_states_say_which_end_a_run() -> None:
    assert {s for s in RunState if s.stopped} == {
        RunState.FINISHED, RunState.WALL_CONTACT, RunState.BLEW_UP, RunState.OVERRUN}


def test_compensation_is_the_first_order_correction() -> None:
    held = HeldForce(2.0, -3.0, 5, 0.25, 0.0)
    assert compensated_force_n(held, 0.25) == 2.0
    assert compensated_force_n(held, 0.35) == pytest.approx(2.0 - 3.0 * 0.1)
    assert compensated_force_n(held._replace(lateral_offset_m=math.nan), 0.35) == 2.0


def _config(case: int):
    base = load_preset('conex_42in').replace(duration_s=4.0)
    return case_config(case, base, gain_s=base.forcing_gain_s if case == 4 else None)


def test_no_delay_is_exactly_the_offline_run() -> None:
    config = _config(4)
    assert np.array_equal(delayed_force_run(config, 0).swing_angle_rad,
                          simulate(config).swing_angle_rad)


def test_compensated_error_is_second_order_in_the_age_uncompensated_first() -> None:
    # Walls only (Case 2): the held force is the only stale input.
    config = _config(2)
    truth = simulate(config).swing_angle_rad

    def error(delay: int, compensate: bool) -> float:
        return float(np.max(np.abs(delayed_force_run(config, delay, compensate)
                                   .swing_angle_rad - truth)))

    plain = [error(d, False) for d in (2, 4, 8)]
    compensated = [error(d, True) for d in (2, 4, 8)]
    plain_order = np.polyfit(np.log([2, 4, 8]), np.log(plain), 1)[0]
    compensated_order = np.polyfit(np.log([2, 4, 8]), np.log(compensated), 1)[0]
    assert plain_order == pytest.approx(1.0, abs=0.2)
    assert compensated_order == pytest.approx(2.0, abs=0.3)
    assert all(c < p for c, p in zip(compensated, plain))


@pytest.mark.parametrize('frame_id', ['', 'a', 'tunnel', 'abcdefg', 'abcdefgh', 'camera_1'])
def test_raw_cdr_reading_matches_the_deserialized_fields(frame_id: str) -> None:
    state = load_state_message(123456789, 4242.125, -0.3141, 1.5, 0.47, frame_id=frame_id)
    state.yaw_angle_rad, state.yaw_rate_rad_s = -1.234, 7.5
    sample = angle_sample_from_cdr(serialize_message(state), has_source_byte=True)
    assert sample.angle_rad == state.swing_angle_rad
    assert sample.frame_id == frame_id
    assert sample.time_s == seconds_from_stamp(state.header.stamp)
    yaw = angle_sample_from_cdr(serialize_message(state), True, 'yaw_angle_rad')
    assert yaw.angle_rad == state.yaw_angle_rad
    assert (yaw.sec, yaw.nanosec, yaw.frame_id) == (sample.sec, sample.nanosec, frame_id)
    tracked = TrackedAngle()
    tracked.header.frame_id, tracked.frame_index = frame_id, 2**40 + 3
    tracked.header.stamp.sec, tracked.header.stamp.nanosec = 17, 999_999_999
    tracked.swing_angle_rad = math.nan
    sample = angle_sample_from_cdr(serialize_message(tracked), has_source_byte=False)
    assert (sample.sec, sample.nanosec, sample.frame_id) == (17, 999_999_999, frame_id)
    assert math.isnan(sample.angle_rad)
    with pytest.raises(SlungSimError, match='TrackedAngle has no yaw_angle_rad'):
        angle_sample_from_cdr(serialize_message(tracked), False, 'yaw_angle_rad')


def test_bytes_that_are_not_the_message_are_refused_with_a_reason() -> None:
    data = serialize_message(load_state_message(1, 1.0, 0.1, 0.0, 0.47))
    with pytest.raises(SlungSimError, match='too short'):
        angle_sample_from_cdr(data[:20], has_source_byte=True)
    with pytest.raises(SlungSimError, match='encapsulation'):
        angle_sample_from_cdr(b'\x07\x07' + data[2:], has_source_byte=True)


def test_duration_histogram_gives_numpys_nearest_rank_percentiles_to_its_resolution():
    from slung_sim.loop.health import DurationHistogram
    rng = np.random.default_rng(3)
    # Tick intervals about 1 ms with a tail, and a few beyond the exact range.
    durations = np.concatenate([rng.normal(1e-3, 2e-5, 30000),
                                rng.exponential(4e-4, 300) + 1e-3, [0.25, 0.4]])
    histogram = DurationHistogram(resolution_s=1e-6, max_exact_s=0.01)
    for duration in durations:
        histogram.add(float(duration))
    assert histogram.count == durations.size
    assert histogram.mean_s == pytest.approx(float(np.mean(durations)), rel=1e-12)
    assert histogram.max_s == float(np.max(durations))
    for q in (50.0, 90.0, 99.0):
        exact = float(np.percentile(durations, q, method='inverted_cdf'))
        assert exact <= histogram.percentile_s(q) <= exact + 1e-6
    # Beyond the exact range the maximum is what it says.
    assert histogram.percentile_s(100.0) == 0.4
    assert math.isnan(DurationHistogram().percentile_s(50.0))
