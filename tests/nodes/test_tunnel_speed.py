"""The tunnel speed topic: its message, the monitor's margin fields, and the followers'
parameter and refusals (simulator and wall_aero as processes)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from slung_sim.modal.live import MarginStatus
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import TUNNEL_FRAME_ID, diagnostic_values
from slung_sim.ros_common.tunnel_speed import (
    fill_margin_fields,
    freestream_speed_fields,
    freestream_speed_message,
)

PRESET = Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim' / 'config' \
    / 'conex_42in.yaml'


@pytest.mark.parametrize('stamp_s, speed', [(0.0, 1.5), (12.345678901, 2.75),
                                            (3.0, math.nan)])
def test_freestream_speed_round_trips(stamp_s, speed) -> None:
    message = freestream_speed_message(stamp_s, speed)
    assert message.header.frame_id == TUNNEL_FRAME_ID
    back_stamp, back_speed = freestream_speed_fields(message)
    assert back_stamp == pytest.approx(stamp_s, abs=1e-9)
    assert back_speed == speed or (math.isnan(speed) and math.isnan(back_speed))


def test_margin_fields_fill_the_verdicts_last_fields() -> None:
    from slung_interfaces.msg import DivergenceStatus
    status = MarginStatus(3.0, 3.53, 3.50, 3.57, 1.0 - 3.0 / 3.53, 4, (1.5, 2.0, 2.5, 3.0),
                          (5.0, 4.2, 3.1, 1.7))
    message = DivergenceStatus()
    fill_margin_fields(message, status, 0.2)
    assert (message.tunnel_speed_m_s, message.predicted_divergence_speed_m_s,
            message.predicted_divergence_speed_low_m_s,
            message.predicted_divergence_speed_high_m_s,
            message.margin_at_tunnel_speed) == status[:5]
    assert message.speeds_identified == 4 and message.margin_warning == 0.2
    assert list(message.trend_speeds_m_s) == list(status.trend_speeds_m_s)
    assert list(message.trend_values) == list(status.trend_values)


@pytest.mark.ros
@pytest.mark.parametrize('value, reason', [
    ('maybe', "follow_tunnel_speed='maybe': expected a bool"),
    (1, 'follow_tunnel_speed=1: expected a bool')])
def test_follow_tunnel_speed_is_a_checked_bool(ros_graph, value, reason) -> None:
    process = ros_graph.start('slung_sim', 'wall_aero', params_file=PRESET,
                              parameters={'follow_tunnel_speed': value})
    assert process.wait_for_exit(60) == 2, process.output()
    errors = [line for line in process.output().splitlines() if 'rejected parameters' in line]
    assert len(errors) == 1 and reason in errors[0], process.output()


@pytest.mark.ros
def test_a_misspelt_follow_is_refused_with_the_name(ros_graph) -> None:
    process = ros_graph.start('slung_sim', 'simulator', params_file=PRESET,
                              parameters={'follow_tunel_speed': True})
    assert process.wait_for_exit(60) == 2, process.output()
    assert "did you mean 'follow_tunnel_speed'?" in process.output()


@pytest.mark.ros
@pytest.mark.parametrize('node', ['wall_aero', 'simulator'])
def test_a_follower_refuses_bad_speeds_and_follows_a_good_one(ros_graph, node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    process = ros_graph.start('slung_sim', node, params_file=PRESET,
                              parameters={'follow_tunnel_speed': True, 'status_period_s': 0.1,
                                          **({'autostart': False} if node == 'simulator'
                                             else {})})
    process.wait_for_output('following the tunnel speed', timeout_s=60)
    probe = ros_graph.probe
    publisher = probe.node.create_publisher(
        type(freestream_speed_message(0.0, 1.0)), qos.FREESTREAM_SPEED_TOPIC,
        qos.TUNNEL_SPEED_QOS)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, 30,
                     f'{node} on the speed topic')
    bad = (math.nan, -1.0, 0.0, math.inf)
    for index, speed in enumerate(bad):
        publisher.publish(freestream_speed_message(float(index), speed))
        process.wait_for_output('(?s)' + '.*refused the tunnel speed' * (index + 1), 30)
    refusals = [line for line in process.output().splitlines() if 'refused the tunnel' in line]
    assert len(refusals) == len(bad), refusals
    kept = next(line for line in process.output().splitlines() if 'following the tunnel' in line)
    start_speed = kept.split('(now ')[1].split(' m/s')[0]
    assert all(f'keeps {start_speed} m/s' in line for line in refusals), refusals
    # Ahead of the node's time (no step has run): kept for its time, not applied.
    publisher.publish(freestream_speed_message(10.0, 3.5))
    process.wait_for_output(r'tunnel speed 3\.5 m/s scheduled from t=10 s', 30)
    # In force from t = 0, where the node is: applied at once.
    publisher.publish(freestream_speed_message(0.0, 2.25))
    process.wait_for_output(r'tunnel speed 2\.25 m/s \(of t=0 s\)', 30)
    statuses = probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)

    def followed() -> bool:
        return any(diagnostic_values(s).get('freestream_speed_m_s') == '2.25'
                   for array in statuses for s in array.status if s.name.startswith(node))

    probe.spin_until(followed, 30, f'{node} reporting the speed it follows')


def test_a_follower_switches_at_the_first_step_at_or_after_each_stamp() -> None:
    from slung_sim.tunnel_speed import SpeedFollowing
    following = SpeedFollowing(1.5)
    # A schedule heard before the run: nothing changes at t = 0 (the first speed is the
    # parameter's), each later speed at the first step whose time reaches its stamp.
    assert [following.hear(stamp, speed) for stamp, speed in
            ((0.0, 1.5), (0.01, 2.0), (0.02, 2.5))] == [None, None, None]
    dt = 0.001
    changes = {step: change for step in range(40)
               if (change := following.advance(step * dt)) is not None}
    assert changes == {round(0.01 / dt): (0.01, 2.0), round(0.02 / dt): (0.02, 2.5)}
    # Heard after its stamp (late): in force at once, from the latest step.
    assert following.hear(0.03, 3.0) == (0.03, 3.0)
    assert following.advance(0.041) is None and following.speed_m_s == 3.0
    # Before the first stamp nothing is known: the parameter's speed stays.
    fresh = SpeedFollowing(1.5)
    assert fresh.hear(5.0, 2.0) is None and fresh.advance(4.999) is None
    assert fresh.advance(5.0) == (5.0, 2.0)
