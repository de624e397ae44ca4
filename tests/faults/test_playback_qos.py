"""Issue 25, item 15: playing /diagnostics with the QoS of its live publishers.

The player gave /diagnostics the volatile stream profile while every live publisher
(simulator, wall_aero, monitor) offers it transient local; the monitor's and the main
job's transient-local readers then did not match the player, and every playback logged
an incompatible-QoS warning.
"""
from __future__ import annotations

import pytest

pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.serialization import serialize_message
from std_msgs.msg import Empty

from slung_sim.bag.writer import BagWriter
from slung_sim.nodes.player_node import qos_for_topic
from slung_sim.ros_common import qos

pytestmark = pytest.mark.ros

#: A topic of the bag that only the test's probe subscribes to.
GATE_TOPIC = '/test/gate'


def test_diagnostics_are_played_with_the_status_profile():
    assert qos_for_topic('/diagnostics') == qos.STATUS_QOS
    assert qos_for_topic(qos.LOAD_STATE_TOPIC) == qos.STATE_QOS


def test_a_playback_with_diagnostics_warns_of_no_incompatible_qos(ros_graph, tmp_path):
    bag = tmp_path / 'with_diagnostics'
    with BagWriter(bag) as writer:
        writer.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
        # A topic only the probe reads: the player waits for it, so it has discovered the
        # probe (whose /diagnostics reader the monitor's presence would not prove).
        writer.add_topic(GATE_TOPIC, 'std_msgs/msg/Empty')
        writer.write(GATE_TOPIC, 10**9, serialize_message(Empty()))
        for k in range(5):
            array = DiagnosticArray()
            array.status = [DiagnosticStatus(name='simulator: loop', message=f'{k}')]
            writer.write('/diagnostics', 10**9 + k * 10**8, serialize_message(array))
    monitor = ros_graph.start('slung_sim', 'monitor')
    monitor.wait_for_output('monitoring', timeout_s=60)
    received = ros_graph.probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    ros_graph.probe.subscribe(GATE_TOPIC, Empty, qos.STATE_QOS)
    player = ros_graph.start('slung_sim', 'player',
                             parameters={'bag': str(bag), 'wait_for_subscribers': [GATE_TOPIC]})
    ros_graph.probe.wait_for_messages(
        '/diagnostics', 5, timeout_s=60,
        predicate=lambda a: any(s.name == 'simulator: loop' for s in a.status))
    assert player.wait_for_exit(60) == 0, player.output()
    assert len(received) >= 5
    for process in (monitor, player):
        assert 'incompatible' not in process.output().lower(), process.output()
