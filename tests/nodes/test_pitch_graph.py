"""The graph carries pitch: simulator and wall_aero with ``pitch_mode: free``, as processes.

The lockstep run equals the offline ``simulate_spatial(..., Scheme.HELD)`` bit for bit,
WallForce carries the vertical force, the drag and the pitch moment (contract version
3), LoadState the pitch and the centre with it, and a mismatch between the two nodes is
refused with one line that names the fix.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.physics.presets import format_parameter_file, load_preset
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode, pitch_parameters
from slung_sim.physics.spatial.simulate import simulate_spatial
from slung_sim.physics.yaw.dynamics import Scheme, YawConfig
from slung_sim.physics.yaw.parameters import yaw_parameters
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import load_state_message

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_graph import (
    PROBE_STATE_QOS,
    latest_simulator,
    start_when_listening,
    unique_states,
    wait_for_output,
)

pytestmark = pytest.mark.ros

#: A free yaw on a soft sling and a free pitch, started yawed, swinging and pitched.
YAW = YawConfig(locked=False, sling_yaw_stiffness_n_m_per_rad=0.05, initial_yaw_rad=0.25,
                initial_yaw_rate_rad_s=0.1)
PITCH = PitchConfig(mode=PitchMode.FREE, initial_pitch_rad=0.05)


def pitch_case_file(tmp_path: Path, yaw: YawConfig = YAW, pitch: PitchConfig = PITCH,
                    name: str = 'pitch_case.yaml', **changes):
    """The 42-inch preset with exact images, no stand-in, ``yaw`` and ``pitch``."""
    config = load_preset('conex_42in').replace(wall_model='images', forcing='none',
                                               **changes)
    path = tmp_path / name
    path.write_text(format_parameter_file({**config.to_parameters(), **yaw_parameters(yaw),
                                           **pitch_parameters(pitch)}))
    return path, config


def start_pair(ros_graph, wall_aero_file: Path, simulator_file: Path, listeners: int,
               **simulator_parameters):
    """wall_aero and an autostart:=false simulator, started once ``listeners`` listen."""
    ros_graph.start('slung_sim', 'wall_aero', params_file=wall_aero_file)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=simulator_file,
                                parameters={'autostart': False, **simulator_parameters})
    start_when_listening(ros_graph.probe, listeners=listeners)
    return simulator


@pytest.mark.parametrize('yaw', [YAW, YawConfig(locked=True)], ids=['yaw_free', 'yaw_locked'])
def test_lockstep_with_free_pitch_equals_the_offline_spatial_run(ros_graph, tmp_path, yaw):
    params, config = pitch_case_file(tmp_path, yaw=yaw, duration_s=1.0)
    offline = simulate_spatial(config, yaw, PITCH, Scheme.HELD)
    assert offline.status.name == 'OK', offline.message
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, PROBE_STATE_QOS)
    simulator = start_pair(ros_graph, params, params, listeners=2)
    wait_for_output(probe, simulator, rf'run_state finished at step {config.step_count}', 120)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    unique = unique_states(states)
    assert [m.step_index for m in unique] == list(range(offline.time_s.size))
    for field in ('swing_angle_rad', 'swing_rate_rad_s', 'pitch_angle_rad',
                  'pitch_rate_rad_s', 'yaw_angle_rad', 'yaw_rate_rad_s'):
        np.testing.assert_array_equal(np.array([getattr(m, field) for m in unique]),
                                      getattr(offline, field), err_msg=field)
    assert offline.pitch_angle_rad[-1] != offline.pitch_angle_rad[0]   # the pitch moved
    # The centre with pitch: l (sin p, cos p sin r, -cos p cos r).
    length = config.centre_distance_m
    last = unique[-1]
    p, r = last.pitch_angle_rad, last.swing_angle_rad
    np.testing.assert_allclose(
        [last.centre_position_m.x, last.centre_position_m.y, last.centre_position_m.z],
        [length * math.sin(p), length * math.cos(p) * math.sin(r),
         -length * math.cos(p) * math.cos(r)], rtol=0, atol=1e-15)
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, config.step_count // 2 + 1, timeout_s=30)
    answered = {m.step_index: m for m in forces}
    steps = sorted(answered)
    assert len(steps) > config.step_count // 2, len(steps)
    assert all(answered[k].contract_version == WallForce.CONTRACT_VERSION == 3 for k in steps)
    for field in ('lateral_force_n', 'vertical_force_n', 'drag_force_n'):
        np.testing.assert_array_equal([getattr(answered[k], field) for k in steps],
                                      getattr(offline, field)[steps], err_msg=field)
    if yaw.locked:
        assert all(math.isnan(answered[k].yaw_moment_n_m) for k in steps)
    else:
        np.testing.assert_array_equal([answered[k].yaw_moment_n_m for k in steps],
                                      offline.yaw_moment_n_m[steps])
    assert all(math.isfinite(answered[k].pitch_moment_n_m) for k in steps)
    assert all(answered[k].drag_force_n > 0.0 for k in steps)
    status = latest_simulator(probe)
    assert status['pitch_mode'] == 'free'


def test_a_free_simulator_refuses_a_wall_aero_with_pitch_locked(ros_graph, tmp_path):
    params, _ = pitch_case_file(tmp_path, duration_s=1.0)
    locked, _ = pitch_case_file(tmp_path, pitch=PitchConfig(), name='locked.yaml',
                                duration_s=1.0)
    probe = ros_graph.probe
    simulator = start_pair(ros_graph, locked, params, listeners=1)
    wait_for_output(probe, simulator, r'it has no pitch loads', 30)
    line = next(text for text in simulator.output().splitlines() if 'no pitch loads' in text)
    assert 'pitch_mode free' in line and 'start wall_aero with the same parameter file' in line
    assert latest_simulator(probe)['step_index'] == '0'


def test_a_locked_simulator_ignores_pitch_loads_and_says_so(ros_graph, tmp_path):
    params, config = pitch_case_file(tmp_path, duration_s=0.3)
    locked, _ = pitch_case_file(tmp_path, pitch=PitchConfig(), name='locked.yaml',
                                duration_s=0.3)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    simulator = start_pair(ros_graph, params, locked, listeners=2)
    wait_for_output(probe, simulator, r'run_state finished', 60)
    assert simulator.output().count('they are ignored') == 1
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    assert all(m.pitch_angle_rad == 0.0 for m in states)


def test_free_pitch_with_a_stand_in_and_a_misspelt_name_are_refused(ros_graph, tmp_path):
    params, _ = pitch_case_file(tmp_path, yaw=YawConfig(locked=True), duration_s=1.0)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'forcing': 'wall_derivative'})
    assert simulator.wait_for_exit(30) == 2
    assert "forcing='wall_derivative' with pitch_mode free" in simulator.output()
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', parameters={'pitch_mod': 'free'})
    assert wall_aero.wait_for_exit(30) == 2
    assert 'pitch_mod' in wall_aero.output() and 'pitch_mode' in wall_aero.output()


def test_a_free_wall_aero_answers_a_source_without_pitch_with_a_nan_force(ros_graph,
                                                                          tmp_path):
    params, config = pitch_case_file(tmp_path, yaw=YawConfig(locked=True))
    probe = ros_graph.probe
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, 100)
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    publisher = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, 20, 'wall_aero')
    probe.wait_for_topic(qos.WALL_FORCE_TOPIC)
    # A camera: no pitch (NaN). Then the whole state, trailing 0.1 rad.
    publisher.publish(load_state_message(1, 0.1, 0.2, math.nan, config.centre_distance_m,
                                         source=LoadState.SOURCE_VISION,
                                         pitch_angle_rad=math.nan,
                                         pitch_rate_rad_s=math.nan))
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, 1, timeout_s=20)
    publisher.publish(load_state_message(2, 0.2, 0.2, 0.0, config.centre_distance_m,
                                         yaw_angle_rad=0.0, yaw_rate_rad_s=0.0,
                                         pitch_angle_rad=0.1, pitch_rate_rad_s=0.0))
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, 2, timeout_s=20)
    by_step = {m.step_index: m for m in forces}
    assert math.isnan(by_step[1].lateral_force_n) and math.isnan(by_step[1].drag_force_n)
    assert by_step[2].drag_force_n > 0.0 and math.isfinite(by_step[2].pitch_moment_n_m)
    assert by_step[2].vertical_force_n == 0.0          # the strip: no floor or ceiling
    wait_for_output(probe, wall_aero, r'state 1 has no wall force', 10)
    assert 'a source that does not measure pitch' in wall_aero.output()
