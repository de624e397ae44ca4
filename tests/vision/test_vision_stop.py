"""The vision node stopped by SIGINT or SIGTERM while it tracks as fast as it can.

It aborted ('terminate called without an active exception', status 134) when its
decoding thread was still inside OpenCV at exit. Now it exits 0, and every frame it
tracked was counted in its summary and reached a reader (the last LoadState too).
"""
from __future__ import annotations

import math
import re
import signal

import pytest

pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from vision.vision_helpers import CENTRE_DISTANCE_M, pendulum_trace, small_geometry

from slung_interfaces.msg import LoadState, TrackedAngle
from slung_sim.ros_common import qos
from slung_vision.render.planar import render_video

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def long_video(tmp_path_factory):
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 90.0, dt_s=1.0 / 30.0)
    geometry = small_geometry(amplitude)
    path = tmp_path_factory.mktemp('stop') / 'long.mkv'
    render_video(path, t, theta, geometry)
    return path, geometry


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_run_exits_0_with_every_frame_counted_and_delivered(
        ros_graph, long_video, sig) -> None:
    video, geometry = long_video
    probe = ros_graph.probe
    tracked = probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, qos.STATE_QOS)
    vision = ros_graph.start('slung_vision', 'vision', parameters={
        'video_path': str(video), 'pivot_u_px': geometry.pivot_u_px,
        'pivot_v_px': geometry.pivot_v_px, 'calibrate_pivot': False, 'realtime': False,
        'centre_distance_m': CENTRE_DISTANCE_M, 'wait_for_subscribers': 2})
    probe.wait_for_messages(qos.TRACKED_ANGLE_TOPIC, 30, timeout_s=60)
    vision.send_signal(sig)
    assert vision.wait_for_exit(30) == 0, vision.output()
    output = vision.output()
    assert 'terminate called' not in output and 'Traceback' not in output, output
    summary = re.search(r'stopped: (\d+) frames, (\d+) lost', output)
    assert summary is not None, output
    frames = int(summary.group(1))
    assert frames < 2700, 'the signal came before the end of the video'
    probe.wait_for_messages(qos.TRACKED_ANGLE_TOPIC, frames, timeout_s=10)
    probe.spin_for(0.3)
    assert len(tracked) == frames
    assert len(states) == frames, 'the last LoadState is published at the stop too'
