"""The vision node's quality report on /diagnostics: the detector auto chose, counts, flags
(a truncated video with both numbers)."""
from __future__ import annotations

import pytest

pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from diagnostic_msgs.msg import DiagnosticArray
from vision.vision_helpers import CENTRE_DISTANCE_M, truncated_video

from slung_interfaces.msg import TrackedAngle
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import diagnostic_values

pytestmark = pytest.mark.ros


def test_diagnostics_report_the_detector_and_a_truncated_video(ros_graph, tmp_path) -> None:
    cut, geometry = truncated_video(tmp_path)
    probe = ros_graph.probe
    diagnostics = probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    vision = ros_graph.start('slung_vision', 'vision', parameters={
        'video_path': str(cut), 'pivot_u_px': geometry.pivot_u_px,
        'pivot_v_px': geometry.pivot_v_px, 'realtime': False,
        'centre_distance_m': CENTRE_DISTANCE_M, 'wait_for_subscribers': 1})
    def truncation_reported() -> bool:
        return any('truncated' in diagnostic_values(s).get('flags', '')
                   for a in diagnostics for s in a.status)

    probe.spin_until(lambda: truncation_reported() or not vision.is_running(), 60,
                     'the end of the cut video')
    probe.spin_until(truncation_reported, 5, 'the truncation on /diagnostics')
    assert vision.wait_for_exit(30) == 0
    output = vision.output()
    assert 'frames decoded of 301 declared' in output and 'detector auto: ' in output
    last = [s for a in diagnostics for s in a.status if s.name == 'vision: tracking'][-1]
    values = diagnostic_values(last)
    assert values['detector'].startswith('auto: ') and values['detector_reason']
    assert '301 declared' in values['truncation'] and int(values['frames']) < 301
    assert int(values['tracked']) + int(values['lost']) == int(values['frames'])
