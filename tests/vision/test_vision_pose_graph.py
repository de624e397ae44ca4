"""The vision node with a pose file drives the free-yaw graph: wall_aero with yaw_mode
free answers every tracked state with a yaw moment, and the swing and yaw monitors both
judge it (issue 21: the free-yaw graph on a recording)."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from diagnostic_msgs.msg import DiagnosticArray

from slung_interfaces.msg import DivergenceStatus, LoadState, TrackedAngle, WallForce
from slung_sim.physics.presets import format_parameter_file, load_preset
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.physics.yaw.parameters import yaw_parameters
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import diagnostic_values
from slung_vision.render.body_video import read_body_truth_csv
from slung_vision.tools import render_cli

pytestmark = pytest.mark.ros

YAW_VERDICTS = '/slung/divergence/yaw'


def test_a_tracked_pose_drives_wall_aero_free_and_both_monitors(ros_graph, tmp_path: Path):
    video = tmp_path / 'yaw.mkv'
    assert render_cli.main([str(video), '--camera-view', 'axial', '--yaw', 'free',
                            '--duration-s', '2', '--fps', '30', '--noise-std', '2']) == 0
    # The true camera stands in for its calibration here (test_pose_session calibrates).
    shutil.copy(tmp_path / 'yaw_camera_truth.yaml', tmp_path / 'yaw_camera.yaml')
    truth = read_body_truth_csv(tmp_path / 'yaw_truth.csv')
    config = load_preset('conex_42in').replace(wall_model='images', forcing='none')
    params = tmp_path / 'wall_aero.yaml'
    free = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.5)
    params.write_text(format_parameter_file({**config.to_parameters(), **yaw_parameters(free)}))
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, qos.STATE_QOS)
    tracked = probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, 1000)
    swing_verdicts = probe.subscribe('/slung/divergence', DivergenceStatus, 1000)
    yaw_verdicts = probe.subscribe(YAW_VERDICTS, DivergenceStatus, 1000)
    diagnostics = probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    ros_graph.start('slung_sim', 'monitor')
    ros_graph.start('slung_sim', 'monitor', ros_args=['-r', '__node:=yaw_monitor'],
                    parameters={'watched_angle': 'yaw'})
    probe.wait_for_match(qos.WALL_FORCE_TOPIC)
    # wall_aero, both monitors and the probe on LoadState; the probe on TrackedAngle.
    vision = ros_graph.start('slung_vision', 'vision', parameters={
        'video_path': str(video), 'pose_file': str(tmp_path / 'yaw_pose.yaml'),
        'realtime': True, 'wait_for_subscribers': 5})
    frames = len(truth)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, frames, timeout_s=60)
    assert vision.wait_for_exit(30) == 0, vision.output()
    assert 'pose: markers' in vision.output()
    # wall_aero takes the newest state (CONTROL_QOS, KEEP_LAST(1)): one replaced while it
    # was busy (a stalled machine) is dropped, never answered late, and counted.
    probe.spin_until(lambda: any(m.step_index == frames - 1 for m in forces), 20,
                     "wall_aero's answer to the last frame")

    def wall_aero_counts() -> tuple[int, int]:
        found = [diagnostic_values(s) for array in diagnostics for s in array.status
                 if s.name.startswith('wall_aero')]
        return ((int(found[-1]['answered']), int(found[-1]['states_dropped'])) if found
                else (0, 0))
    probe.spin_until(lambda: sum(wall_aero_counts()) == frames, 10,
                     "wall_aero's status to account for every frame")
    # Each frame's state carries the tracked yaw, unambiguous, and pitch.
    assert [m.step_index for m in states] == list(range(frames))
    yaw = np.array([m.yaw_angle_rad for m in states])
    assert np.isfinite(yaw).all() and all(m.yaw_ambiguity == LoadState.YAW_UNAMBIGUOUS
                                          and m.source == LoadState.SOURCE_VISION
                                          and m.contract_version == LoadState.CONTRACT_VERSION
                                          and math.isfinite(m.pitch_angle_rad) for m in states)
    error = np.degrees(yaw - np.array([r.yaw_rad for r in truth]))
    assert np.sqrt(np.mean(error ** 2)) < 0.5
    assert np.isfinite([m.yaw_rate_rad_s for m in states]).all()
    assert all(m.pose_status == TrackedAngle.POSE_OK and m.markers_used >= 1
               and m.reprojection_error_px < 2.0 for m in tracked)
    # wall_aero answered every state with the yawed model: finite force and yaw moment.
    answered = {m.step_index: m for m in forces}
    assert set(answered) <= set(range(frames)) and len(answered) == wall_aero_counts()[0]
    assert [m.step_index for m in forces] == sorted(answered)   # never one answered late
    assert all(math.isfinite(m.yaw_moment_n_m) and math.isfinite(m.lateral_force_n)
               for m in answered.values())
    assert 'has no wall force' not in wall_aero.output()
    # Both monitors judged the tracked run.
    probe.spin_until(lambda: len(swing_verdicts) > 0 and len(yaw_verdicts) > 0, 20,
                     'a verdict from each monitor')
    assert all(v.watched_angle == DivergenceStatus.WATCHED_YAW for v in yaw_verdicts)
    assert all(v.watched_angle == DivergenceStatus.WATCHED_SWING for v in swing_verdicts)
    assert any(v.window_sample_count > 0 for v in yaw_verdicts)
