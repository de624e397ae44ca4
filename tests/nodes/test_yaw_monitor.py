"""A yaw monitor beside the swing monitor, as separate processes on a LoadState source.

The source is ``trace_publisher.py``: a case's swing, with an exact synthetic yaw
(``yaw_traces``) in yaw_angle_rad, or NaN yaw as from a camera.
"""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus as DiagnosticStatusMsg
from nodes.test_graph import case_file, wait_for_output
from nodes.yaw_traces import (
    OSCILLATION_FREQUENCY_RAD_S,
    OSCILLATION_GROWTH_PER_S,
    oscillation_crossing_s,
    turn_crossing_s,
    yaw_trace,
)

from slung_interfaces.msg import DivergenceStatus
from slung_sim.monitor.watched_angle import YAW_DETECTOR_DEFAULTS
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import diagnostic_values, seconds_from_stamp

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
TOPIC = '/test/angle_source'
#: How a yaw monitor is started beside the swing one (docs/nodes.md).
YAW_MONITOR_ARGS = ['-r', '__node:=yaw_monitor', '-r', f'{qos.LOAD_STATE_TOPIC}:={TOPIC}']


def start_source(ros_graph, params: Path, yaw: str, subscribers: int = 1):
    return ros_graph.start_argv(
        [sys.executable, str(HERE / 'trace_publisher.py'), str(params), 'LoadState', TOPIC,
         '0.01', '0.0', '3', yaw, str(subscribers)], 'trace_publisher')


def wait_for_the_end(probe, topic: str, end_s: float) -> None:
    probe.wait_for_messages(topic, 1, timeout_s=60, predicate=lambda m:
                            seconds_from_stamp(m.header.stamp) >= end_s - 0.2)


@pytest.mark.slow
def test_a_yaw_monitor_beside_the_swing_one_judges_the_yaw_on_its_own_topic(
        ros_graph, tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 1, duration_s=60.0)
    probe = ros_graph.probe
    swing = probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    yaw = probe.subscribe(qos.YAW_DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    # Both find the source's type in the graph (source_type auto), as a user runs them.
    swing_monitor = ros_graph.start('slung_sim', 'monitor', parameters={'use_sim_time': True},
                                    ros_args=['-r', f'{qos.LOAD_STATE_TOPIC}:={TOPIC}'])
    yaw_monitor = ros_graph.start('slung_sim', 'monitor', ros_args=YAW_MONITOR_ARGS,
                                  parameters={'use_sim_time': True, 'watched_angle': 'yaw'},
                                  name='yaw_monitor')
    source = start_source(ros_graph, params, 'oscillation', subscribers=2)
    wait_for_output(probe, yaw_monitor, rf'\[yaw_monitor\]: monitoring LoadState on {TOPIC} '
                    rf'\(yaw_angle_rad, verdicts on {qos.YAW_DIVERGENCE_TOPIC}\)', 30)
    wait_for_output(probe, swing_monitor, rf'(?m)\[monitor\]: monitoring LoadState on {TOPIC}$',
                    30)
    wait_for_output(probe, source, r'published \d+ samples', 120)
    wait_for_the_end(probe, qos.YAW_DIVERGENCE_TOPIC, config.duration_s)
    wait_for_the_end(probe, qos.DIVERGENCE_TOPIC, config.duration_s)

    assert {m.watched_angle for m in yaw} == {DivergenceStatus.WATCHED_YAW}
    assert {m.watched_angle for m in swing} == {DivergenceStatus.WATCHED_SWING}
    assert all(m.source_topic == TOPIC for m in yaw + swing)
    last = yaw[-1]
    assert last.state == DivergenceStatus.STATE_GROWING, yaw_monitor.output()
    assert last.growth_rate_per_s == pytest.approx(OSCILLATION_GROWTH_PER_S, abs=5e-4)
    assert last.frequency_rad_s == pytest.approx(OSCILLATION_FREQUENCY_RAD_S, rel=2e-3)
    assert last.amplitude_threshold_rad == YAW_DETECTOR_DEFAULTS.amplitude_threshold_rad
    predicted = seconds_from_stamp(last.header.stamp) + last.time_to_threshold_s
    assert predicted == pytest.approx(
        oscillation_crossing_s(YAW_DETECTOR_DEFAULTS.amplitude_threshold_rad), rel=0.03)
    assert last.nan_sample_count == 0
    assert f'{TOPIC} yaw: GROWING (trigger growth_rate)' in yaw_monitor.output()
    # The swing of Case 1 is stable, and its verdicts never carry the yaw's.
    assert swing[-1].state == DivergenceStatus.STATE_STABLE, swing_monitor.output()
    assert swing[-1].frequency_rad_s == pytest.approx(config.small_angle_frequency_rad_s,
                                                      rel=0.05)
    assert 'GROWING' not in swing_monitor.output()


def test_a_yaw_monitor_flags_the_turn_to_broadside_at_the_sample_past_the_threshold(
        ros_graph, tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 1, duration_s=15.0)
    probe = ros_graph.probe
    yaw = probe.subscribe(qos.YAW_DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    monitor = ros_graph.start('slung_sim', 'monitor', ros_args=YAW_MONITOR_ARGS,
                              parameters={'watched_angle': 'yaw', 'source_type': 'LoadState'},
                              name='yaw_monitor')
    wait_for_output(probe, monitor, rf'monitoring LoadState on {TOPIC}', 30)
    source = start_source(ros_graph, params, 'turn')
    wait_for_output(probe, source, r'published \d+ samples', 120)
    wait_for_the_end(probe, qos.YAW_DIVERGENCE_TOPIC, config.duration_s)

    # The samples are the publisher's (every 0.01 s of the case's time grid); DIVERGED
    # comes at the amplitude_confirm_samples-th past the threshold, as offline.
    threshold = YAW_DETECTOR_DEFAULTS.amplitude_threshold_rad
    times = simulate(config).time_s[::round(0.01 / config.dt_s)]
    first_over = int(np.searchsorted(times, turn_crossing_s(threshold)))
    before, after = yaw_trace('turn', times[first_over - 1:first_over + 1])
    assert before < threshold <= after
    diverged_s = times[first_over + YAW_DETECTOR_DEFAULTS.amplitude_confirm_samples - 1]
    diverged = [m for m in yaw if m.state == DivergenceStatus.STATE_DIVERGED]
    assert diverged, monitor.output()
    assert seconds_from_stamp(diverged[0].header.stamp) == pytest.approx(diverged_s, abs=1e-9)
    assert diverged[0].trigger == DivergenceStatus.TRIGGER_AMPLITUDE
    assert all(m.state == DivergenceStatus.STATE_INSUFFICIENT_DATA for m in yaw
               if seconds_from_stamp(m.header.stamp) < diverged_s - 1e-9)
    assert yaw[-1].state == DivergenceStatus.STATE_DIVERGED       # latched
    assert f'{TOPIC} yaw: DIVERGED (trigger amplitude)' in monitor.output()


@pytest.mark.parametrize('yaw_kind, said, measured, summary', [
    ('none', f'{TOPIC}: every yaw_angle_rad is NaN', 'no', 'the source does not measure yaw'),
    ('locked', f'{TOPIC}: every yaw_angle_rad is exactly 0.0', 'held', 'the yaw does not move'),
])
def test_a_yaw_monitor_says_once_when_there_is_no_yaw_to_judge(
        ros_graph, tmp_path: Path, yaw_kind: str, said: str, measured: str, summary: str
        ) -> None:
    params, config = case_file(tmp_path, 1, duration_s=10.0)
    probe = ros_graph.probe
    yaw = probe.subscribe(qos.YAW_DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    diagnostics = probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    monitor = ros_graph.start('slung_sim', 'monitor', ros_args=YAW_MONITOR_ARGS,
                              parameters={'watched_angle': 'yaw', 'source_type': 'LoadState',
                                          'status_period_s': 0.0},
                              name='yaw_monitor')
    wait_for_output(probe, monitor, rf'monitoring LoadState on {TOPIC}', 30)
    source = start_source(ros_graph, params, yaw_kind)
    wait_for_output(probe, source, r'published \d+ samples', 120)
    published = int(re.search(r'published (\d+) samples', source.output()).group(1))
    wait_for_the_end(probe, qos.YAW_DIVERGENCE_TOPIC, config.duration_s)
    nan_samples = published if yaw_kind == 'none' else 0
    probe.spin_until(lambda: yaw[-1].nan_sample_count == nan_samples
                     and seconds_from_stamp(yaw[-1].header.stamp) == pytest.approx(
                         config.duration_s), 20, 'every sample')

    notices = [line for line in monitor.output().splitlines() if said in line]
    assert len(notices) == 1, monitor.output()
    assert notices[0].startswith('[WARN]'), notices[0]
    assert {m.state for m in yaw} == {DivergenceStatus.STATE_INSUFFICIENT_DATA}
    assert yaw[-1].watched_angle == DivergenceStatus.WATCHED_YAW
    assert (yaw[-1].window_sample_count == 0) == (yaw_kind == 'none')
    assert math.isnan(yaw[-1].amplitude_rad)
    ours = [s for array in diagnostics for s in array.status
            if s.name == 'yaw_monitor: yaw divergence']
    assert ours and ours[-1].level == DiagnosticStatusMsg.WARN
    assert ours[-1].message == f'INSUFFICIENT_DATA ({summary})'
    assert diagnostic_values(ours[-1])['angle_measured'] == measured
