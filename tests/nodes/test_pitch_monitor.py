"""The monitors on a graph with pitch: a pitch monitor judges the pitch about its trailing
angle on /slung/divergence/pitch, and the swing monitor reports the conical amplitude
(DivergenceStatus contract version 2), from a lockstep simulator with pitch free."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from slung_interfaces.msg import DivergenceStatus
from slung_sim.physics.spatial.equilibrium import trailing_pitch_rad
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import seconds_from_stamp
from slung_sim.topics import PITCH_DIVERGENCE_TOPIC

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_graph import start_when_listening, wait_for_output
from test_pitch_graph import pitch_case_file

pytestmark = pytest.mark.ros

YAW = YawConfig(locked=False, sling_yaw_stiffness_n_m_per_rad=0.05, initial_yaw_rad=0.2)


def test_the_pitch_monitor_and_the_conical_amplitude(ros_graph, tmp_path):
    params, config = pitch_case_file(tmp_path, yaw=YAW,
                                     pitch=PitchConfig(mode=PitchMode.FREE,
                                                       initial_pitch_rad=0.02),
                                     duration_s=6.0)
    trailing = trailing_pitch_rad(config, YAW, PitchConfig(mode=PitchMode.FREE))
    probe = ros_graph.probe
    swing = probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    pitch = probe.subscribe(PITCH_DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    ros_graph.start('slung_sim', 'monitor')
    pitch_monitor = ros_graph.start('slung_sim', 'monitor', parameters={
        'watched_angle': 'pitch'}, ros_args=['-r', '__node:=pitch_monitor'])
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'autostart': False})
    start_when_listening(probe, listeners=3)
    wait_for_output(probe, simulator, r'run_state finished', 60)
    for received in (swing, pitch):
        probe.spin_until(lambda received=received: received and seconds_from_stamp(
            received[-1].header.stamp) >= config.duration_s - 0.2, 30, 'the last verdicts')
    last_pitch, last_swing = pitch[-1], swing[-1]
    assert last_pitch.watched_angle == DivergenceStatus.WATCHED_PITCH == 2
    assert last_pitch.contract_version == DivergenceStatus.CONTRACT_VERSION == 2
    # The running mean is the trailing angle the pitch oscillates about (within the
    # oscillation's own size: it started 0.02 rad from a trailing angle that the yaw moves).
    assert abs(last_pitch.mean_angle_rad - trailing) < 0.03, (last_pitch.mean_angle_rad,
                                                             trailing)
    assert math.isnan(last_swing.mean_angle_rad)          # the swing is judged about 0
    for message in (last_swing, last_pitch):
        assert math.isfinite(message.conical_amplitude_rad)
        assert 0.0 <= message.conical_amplitude_rad < 0.5
    assert "under the swing monitor's node name" not in pitch_monitor.output()
