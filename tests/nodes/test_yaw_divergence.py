"""The detector watching yaw (monitor.watched_angle) on exact synthetic yaw traces."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from nodes.yaw_traces import (
    OSCILLATION_FREQUENCY_RAD_S,
    OSCILLATION_GROWTH_PER_S,
    TURN_GROWTH_PER_S,
    oscillation_crossing_s,
    turn_crossing_s,
    yaw_trace,
)

from slung_interfaces.msg import DivergenceStatus
from slung_sim import topics
from slung_sim.errors import SlungSimError
from slung_sim.monitor.divergence import (
    STATE_DIVERGED,
    STATE_GROWING,
    STATE_INSUFFICIENT_DATA,
    TRIGGER_AMPLITUDE,
    DetectorConfig,
    detect_over_trace,
)
from slung_sim.monitor.watched_angle import (
    YAW_DETECTOR_DEFAULTS,
    MeasurementWatch,
    Stretch,
    WatchedAngle,
    detect_angle_over_trace,
    yaw_from_stream_rad,
)

DT_S = 0.01


def times(duration_s: float) -> np.ndarray:
    return np.arange(round(duration_s / DT_S) + 1) * DT_S


def test_watched_angle_codes_are_the_message_constants_and_topics_differ() -> None:
    assert WatchedAngle.SWING == DivergenceStatus.WATCHED_SWING
    assert WatchedAngle.YAW == DivergenceStatus.WATCHED_YAW
    assert DivergenceStatus().watched_angle == DivergenceStatus.WATCHED_SWING
    assert WatchedAngle.SWING.status_topic == topics.DIVERGENCE_TOPIC
    assert WatchedAngle.YAW.status_topic == topics.YAW_DIVERGENCE_TOPIC
    assert WatchedAngle.PITCH == DivergenceStatus.WATCHED_PITCH
    assert WatchedAngle.PITCH.status_topic == topics.PITCH_DIVERGENCE_TOPIC
    assert tuple(a.status_topic for a in WatchedAngle) == topics.VERDICT_TOPICS
    assert set(topics.VERDICT_TOPICS) == {a.status_topic for a in WatchedAngle}
    assert len(set(topics.VERDICT_TOPICS)) == len(WatchedAngle)
    assert WatchedAngle.from_name('yaw') is WatchedAngle.YAW
    with pytest.raises(SlungSimError,
                       match="watched_angle='roll' must be one of swing, yaw, pitch"):
        WatchedAngle.from_name('roll')


def test_the_swing_is_watched_exactly_as_before() -> None:
    t = times(30.0)
    x = 0.2 * np.exp(0.01 * t) * np.cos(4.5 * t)
    assert WatchedAngle.SWING.detector_defaults == DetectorConfig()
    before = detect_over_trace(t, x)
    now = detect_angle_over_trace(t, x, WatchedAngle.SWING)
    for name in ('state', 'trigger', 'amplitude_rad', 'growth_rate_per_s',
                 'frequency_rad_s', 'time_to_threshold_s'):
        np.testing.assert_array_equal(getattr(now, name), getattr(before, name))


@pytest.mark.parametrize('yaw, expected', [
    (0.3, 0.3), (-0.3, -0.3), (-math.pi / 2, -math.pi / 2),
    (math.pi / 2, -math.pi / 2),              # broadside either way is one orientation
    (math.pi + 0.3, 0.3),                     # turned round: narrow side windward again
    (2 * math.pi - 0.1, -0.1),                # an encoder's [0, 2 pi) convention
    (-5 * math.pi + 0.2, 0.2)])
def test_yaw_is_read_modulo_half_a_turn(yaw: float, expected: float) -> None:
    assert yaw_from_stream_rad(yaw) == pytest.approx(expected, abs=1e-12)
    assert -math.pi / 2 <= yaw_from_stream_rad(yaw) < math.pi / 2


def test_a_yaw_in_range_is_unchanged_bit_for_bit_and_nan_stays_nan() -> None:
    yaw = np.random.default_rng(0).uniform(-math.pi / 2, math.pi / 2, 1000)
    assert all(yaw_from_stream_rad(float(v)) == v for v in yaw)
    assert math.isnan(yaw_from_stream_rad(math.nan))


def test_a_growing_yaw_oscillation_is_growing_at_its_rate() -> None:
    t = times(60.0)
    trace = detect_angle_over_trace(t, yaw_trace('oscillation', t), WatchedAngle.YAW)
    assert trace.growth_rate_per_s[-1] == pytest.approx(OSCILLATION_GROWTH_PER_S, abs=5e-4)
    assert trace.frequency_rad_s[-1] == pytest.approx(OSCILLATION_FREQUENCY_RAD_S, rel=2e-3)
    assert trace.state[-1] == STATE_GROWING
    # Before min_cycles cycles are in the window, no growth verdict.
    five_cycles_s = YAW_DETECTOR_DEFAULTS.min_cycles * 2 * math.pi / OSCILLATION_FREQUENCY_RAD_S
    assert np.all(trace.state[t < five_cycles_s - 1.0] == STATE_INSUFFICIENT_DATA)
    # The predicted crossing of the turn threshold is the exponential's.
    predicted = t[-1] + trace.time_to_threshold_s[-1]
    assert predicted == pytest.approx(
        oscillation_crossing_s(YAW_DETECTOR_DEFAULTS.amplitude_threshold_rad), rel=0.03)


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_a_static_turn_toward_broadside_diverges_when_it_passes_the_threshold(
        sign: float) -> None:
    t = times(20.0)
    yaw = sign * yaw_trace('turn', t)
    threshold = YAW_DETECTOR_DEFAULTS.amplitude_threshold_rad
    trace = detect_angle_over_trace(t, yaw, WatchedAngle.YAW)
    crossing_s = turn_crossing_s(threshold)
    assert crossing_s == pytest.approx(math.log(1.0 / math.tan(0.01)) / TURN_GROWTH_PER_S)
    first_over = int(np.searchsorted(t, crossing_s))     # first sample at or past it
    assert abs(yaw[first_over - 1]) < threshold <= abs(yaw[first_over])
    # DIVERGED at the amplitude_confirm_samples-th sample over the threshold, latched.
    diverged_at = first_over + YAW_DETECTOR_DEFAULTS.amplitude_confirm_samples - 1
    assert trace.first_time_in(STATE_DIVERGED) == t[diverged_at]
    assert np.all(trace.state[diverged_at:] == STATE_DIVERGED)
    assert np.all(trace.trigger[diverged_at:] == TRIGGER_AMPLITUDE)
    assert np.all(trace.state[:diverged_at] != STATE_DIVERGED)


def test_a_box_spinning_round_diverges_though_its_yaw_wraps() -> None:
    t = times(10.0)
    trace = detect_angle_over_trace(t, 0.2 * t, WatchedAngle.YAW)   # 0.2 rad/s, 2 rad
    over = int(np.searchsorted(0.2 * t, YAW_DETECTOR_DEFAULTS.amplitude_threshold_rad))
    assert trace.first_time_in(STATE_DIVERGED) == t[over + 2]
    assert trace.state[-1] == STATE_DIVERGED       # latched through the wrap at pi/2


def test_a_source_without_yaw_gives_only_nan_and_one_notice() -> None:
    t = np.arange(300) / 30.0                      # 10 s of a 30 fps camera
    yaw = yaw_trace('none', t)
    trace = detect_angle_over_trace(t, yaw, WatchedAngle.YAW)
    assert trace.nan_sample_count == t.size
    assert np.all(trace.state == STATE_INSUFFICIENT_DATA)
    assert np.all(np.isnan(trace.amplitude_rad))
    notices = watch_notices(t, yaw)
    assert len(notices) == 1
    k, notice = notices[0]
    assert t[k] >= 2.0 > t[k - 1] and notice.samples == k + 1
    assert notice.stretch is Stretch.NOT_MEASURED and not notice.ever_measured
    line = notice.describe('/slung/load_state', 'yaw_angle_rad', 'yaw')
    assert 'this source does not measure yaw' in line and '\n' not in line
    assert f'{k + 1} samples over' in line


def watch_notices(t: np.ndarray, yaw: np.ndarray, notice_after_s: float = 2.0) -> list:
    """(index, notice) of every notice a MeasurementWatch gives on the trace."""
    watch = MeasurementWatch(notice_after_s)
    return [(k, n) for k in range(t.size)
            if (n := watch.update(float(t[k]), float(yaw[k]))) is not None]


def test_a_short_loss_says_nothing_and_a_long_one_says_it_and_its_end() -> None:
    t = 0.1 * np.arange(70)
    yaw = 0.01 * np.sin(t)
    yaw[1:20] = np.nan                   # 1.8 s: nothing said
    yaw[21:60] = np.nan                  # 3.8 s: said once, and its end
    notices = watch_notices(t, yaw)
    assert [(k, n.stretch) for k, n in notices] == [(41, Stretch.NOT_MEASURED),
                                                    (60, Stretch.RESUMED)]
    lost, back = notices[0][1], notices[1][1]
    assert lost.ever_measured
    assert 'not measured since t=2.1 s' in lost.describe('/s', 'yaw_angle_rad', 'yaw')
    assert back.ended is Stretch.NOT_MEASURED and back.samples == 39
    assert 'yaw_angle_rad measured again at t=6 s' in back.describe('/s', 'yaw_angle_rad',
                                                                     'yaw')


def test_a_yaw_that_does_not_move_is_said_once_and_so_is_its_first_move() -> None:
    t = np.arange(500) / 100.0
    yaw = np.zeros(t.size)                # a simulator with yaw locked
    yaw[400:] = 1e-3 * (t[400:] - t[399])
    notices = watch_notices(t, yaw)
    assert [(k, n.stretch) for k, n in notices] == [(200, Stretch.HELD),
                                                    (400, Stretch.RESUMED)]
    line = notices[0][1].describe('/slung/load_state', 'yaw_angle_rad', 'yaw')
    assert 'every yaw_angle_rad is exactly 0.0 (201 samples over 2 s): the yaw does not ' \
           'move' in line, line
    assert 'yaw_angle_rad moving again at t=4 s' in notices[1][1].describe(
        '/slung/load_state', 'yaw_angle_rad', 'yaw')
    # A moving yaw, however slow, and a restarted source say nothing.
    assert watch_notices(t, 1e-9 * t) == []
    assert watch_notices(np.concatenate([t[:150], t[:150]]),
                         np.zeros(300)) == []


@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf])
def test_the_notice_time_must_be_a_positive_time(bad: float) -> None:
    with pytest.raises(SlungSimError, match='notice_after_s'):
        MeasurementWatch(bad)



MONITOR_FILE = (Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim' / 'config'
                / 'monitor.yaml')


@pytest.mark.parametrize('section, watched', [('/monitor', WatchedAngle.SWING),
                                              ('/yaw_monitor', WatchedAngle.YAW),
                                              ('/pitch_monitor', WatchedAngle.PITCH)])
def test_the_monitor_file_writes_out_each_watched_angle_s_defaults(
        section: str, watched: WatchedAngle) -> None:
    values = yaml.safe_load(MONITOR_FILE.read_text())[section]['ros__parameters']
    assert values['watched_angle'] == watched.parameter_name
    detector = {name: values[name] for name in values
                if name in DetectorConfig.__dataclass_fields__}
    assert detector, values
    defaults = watched.detector_defaults.to_parameters()
    assert detector == {name: defaults[name] for name in detector}
