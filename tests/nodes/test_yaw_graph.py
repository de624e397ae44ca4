"""The graph carries yaw: simulator and wall_aero with ``yaw_mode: free``, as processes.

The lockstep run equals the offline ``simulate_coupled(..., Scheme.HELD)`` bit for bit,
WallForce carries the yaw moment (contract version 2), and each mismatch between the
two nodes is refused with one line that names the fix.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.physics.presets import format_parameter_file, load_preset
from slung_sim.physics.yaw.dynamics import Scheme, YawConfig, simulate_coupled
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

#: A free yaw on a soft sling, started yawed and swinging: roll and yaw both move.
YAW = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05, initial_yaw_rad=0.25,
                initial_yaw_rate_rad_s=0.1)


def yaw_case_file(tmp_path: Path, yaw: YawConfig = YAW, **changes):
    """The 42-inch preset with exact images, no stand-in, and ``yaw``, as one file."""
    config = load_preset('conex_42in').replace(wall_model='images', forcing='none',
                                               **changes)
    path = tmp_path / 'yaw_case.yaml'
    path.write_text(format_parameter_file({**config.to_parameters(), **yaw_parameters(yaw)}))
    return path, config


def start_pair(ros_graph, wall_aero_file: Path, simulator_file: Path, listeners: int):
    """wall_aero and an autostart:=false simulator, started once ``listeners`` listen."""
    probe = ros_graph.probe
    ros_graph.start('slung_sim', 'wall_aero', params_file=wall_aero_file)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=simulator_file,
                                parameters={'autostart': False})
    start_when_listening(probe, listeners=listeners)
    return simulator


def locked_file(tmp_path: Path, config) -> Path:
    """The same case with the yaw parameters left at their defaults (yaw locked)."""
    path = tmp_path / 'locked.yaml'
    path.write_text(format_parameter_file(config.to_parameters()))
    return path


def test_lockstep_with_free_yaw_equals_the_offline_coupled_run(ros_graph, tmp_path):
    params, config = yaw_case_file(tmp_path, duration_s=2.0)
    offline = simulate_coupled(config, YAW, Scheme.HELD)
    assert offline.status.name == 'OK', offline.message
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, PROBE_STATE_QOS)
    simulator = start_pair(ros_graph, params, params, listeners=2)
    wait_for_output(probe, simulator, rf'run_state finished at step {config.step_count}', 120)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    unique = unique_states(states)
    assert [m.step_index for m in unique] == list(range(offline.time_s.size))
    for field, column in (('swing_angle_rad', offline.swing_angle_rad),
                          ('swing_rate_rad_s', offline.swing_rate_rad_s),
                          ('yaw_angle_rad', offline.yaw_angle_rad),
                          ('yaw_rate_rad_s', offline.yaw_rate_rad_s)):
        np.testing.assert_array_equal(np.array([getattr(m, field) for m in unique]), column,
                                      err_msg=field)
    # Each step's WallForce carries the loads the offline run held over that step.
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, config.step_count // 2 + 1, timeout_s=30)
    answered = {m.step_index: m for m in forces}
    # The probe is not the loop: a starved probe can lose forces (a reliable writer's
    # history is finite), so every force it got is compared with the offline one held
    # over that step, and most steps must have been seen.
    steps = sorted(answered)
    assert len(steps) > config.step_count // 2, len(steps)
    assert all(answered[k].contract_version == WallForce.CONTRACT_VERSION for k in steps)
    np.testing.assert_array_equal([answered[k].lateral_force_n for k in steps],
                                  offline.lateral_force_n[steps])
    np.testing.assert_array_equal([answered[k].yaw_moment_n_m for k in steps],
                                  offline.yaw_moment_n_m[steps])
    assert all(answered[k].airload_side_force_n == 0.0 for k in steps)
    assert all(math.isnan(answered[k].positive_wall_force_n) for k in steps)
    first = steps[0]
    assert answered[first].model == WallForce.MODEL_IMAGES
    assert latest_simulator(probe)['yaw_mode'] == 'free'


def test_a_free_simulator_refuses_a_wall_aero_with_yaw_locked(ros_graph, tmp_path):
    params, config = yaw_case_file(tmp_path, duration_s=1.0)
    probe = ros_graph.probe
    simulator = start_pair(ros_graph, locked_file(tmp_path, config), params, listeners=1)
    wait_for_output(probe, simulator, r'it has no yaw moment', 30)
    line = next(text for text in simulator.output().splitlines() if 'no yaw moment' in text)
    assert 'yaw_mode free' in line and 'start wall_aero with the same parameter file' in line
    assert latest_simulator(probe)['step_index'] == '0'


def test_a_locked_simulator_publishes_yaw_zero_and_says_it_ignores_a_yaw_moment(
        ros_graph, tmp_path):
    params, config = yaw_case_file(tmp_path, yaw=YawConfig(), duration_s=0.5)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    simulator = start_pair(ros_graph, params, locked_file(tmp_path, config), listeners=2)
    wait_for_output(probe, simulator, r'run_state finished', 60)
    assert 'the moment is ignored' in simulator.output()
    assert simulator.output().count('the moment is ignored') == 1
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    assert all(m.yaw_angle_rad == 0.0 and m.yaw_rate_rad_s == 0.0 for m in states)


def test_free_yaw_with_a_yaw_stand_in_is_refused_at_start(ros_graph, tmp_path):
    params, _ = yaw_case_file(tmp_path, duration_s=1.0)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'forcing': 'wall_derivative'})
    assert simulator.wait_for_exit(30) == 2
    errors = [line for line in simulator.output().splitlines() if 'error' in line.lower()]
    assert len(errors) == 1, simulator.output()
    assert "forcing='wall_derivative' with yaw_mode free" in errors[0]
    assert 'set forcing: none' in errors[0]


def test_a_typo_in_a_yaw_parameter_is_refused_with_the_nearest_name(ros_graph, tmp_path):
    wall_aero = ros_graph.start('slung_sim', 'wall_aero',
                                parameters={'yaw_mod': 'free'})
    assert wall_aero.wait_for_exit(30) == 2
    assert "yaw_mod" in wall_aero.output() and "yaw_mode" in wall_aero.output()


def test_a_free_wall_aero_answers_a_source_without_yaw_with_a_nan_force(ros_graph, tmp_path):
    params, config = yaw_case_file(tmp_path)
    probe = ros_graph.probe
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, 100)
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    publisher = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, 20, 'wall_aero')
    probe.wait_for_topic(qos.WALL_FORCE_TOPIC)
    # A camera: the swing angle only. Then the whole state. One at a time: wall_aero
    # answers the newest state it has (qos.CONTROL_QOS).
    publisher.publish(load_state_message(1, 0.1, 0.2, math.nan, config.centre_distance_m,
                                         source=LoadState.SOURCE_VISION))
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, 1, timeout_s=20)
    publisher.publish(load_state_message(2, 0.2, 0.2, 0.0, config.centre_distance_m,
                                         yaw_angle_rad=0.3, yaw_rate_rad_s=0.0))
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, 2, timeout_s=20)
    # A camera above the box: the same yaw known modulo a half turn, given as 0.3 - pi
    # folded back to 0.3 (the box and its airload are the same turned by pi). A camera
    # along the axis: |yaw| only, whose sign the side force needs: refused.
    publisher.publish(load_state_message(3, 0.3, 0.2, 0.0, config.centre_distance_m,
                                         yaw_angle_rad=0.3, yaw_rate_rad_s=0.0,
                                         yaw_ambiguity=LoadState.YAW_MODULO_HALF_TURN))
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, 3, timeout_s=20)
    probe.spin_for(1.1)     # past the warning's throttle (one a second)
    publisher.publish(load_state_message(4, 0.4, 0.2, 0.0, config.centre_distance_m,
                                         yaw_angle_rad=0.3, yaw_rate_rad_s=0.0,
                                         yaw_ambiguity=LoadState.YAW_MAGNITUDE_ONLY))
    probe.wait_for_messages(qos.WALL_FORCE_TOPIC, 4, timeout_s=20)
    by_step = {m.step_index: m for m in forces}
    assert math.isnan(by_step[1].lateral_force_n) and math.isnan(by_step[1].yaw_moment_n_m)
    assert math.isfinite(by_step[2].yaw_moment_n_m) and by_step[2].yaw_moment_n_m != 0.0
    assert by_step[3].yaw_moment_n_m == by_step[2].yaw_moment_n_m
    assert math.isnan(by_step[4].lateral_force_n) and math.isnan(by_step[4].yaw_moment_n_m)
    wait_for_output(probe, wall_aero, r'state 4 has no wall force', 10)
    assert 'a source that does not measure yaw' in wall_aero.output()
    assert 'the yaw is a magnitude only' in wall_aero.output()


def test_realtime_with_free_yaw_holds_the_newest_force_and_moment(ros_graph, tmp_path):
    """The real-time loop holds the yaw moment with the force: the yaw moves as the
    moments it was given say (its health is the real-time loop's, measured elsewhere)."""
    params, config = yaw_case_file(tmp_path, duration_s=1.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'autostart': False, 'mode': 'realtime'})
    start_when_listening(probe, listeners=2)
    wait_for_output(probe, simulator, r'run_state finished', 60)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count, timeout_s=30)
    yaw = np.array([m.yaw_angle_rad for m in unique_states(states)])
    assert np.isfinite(yaw).all() and yaw[0] == YAW.initial_yaw_rad
    # Started at 0.25 rad turning at 0.1 rad/s on a soft sling: without the moment the
    # yaw would drift to 0.35 rad in 1 s; the lockstep run's Munk moment turns it to
    # 1.8 rad. Held forces a few steps old move it nearly as far, never to the drift.
    drift = YAW.initial_yaw_rad + YAW.initial_yaw_rate_rad_s * config.duration_s
    lockstep = simulate_coupled(config, YAW, Scheme.HELD).yaw_angle_rad[-1]
    assert lockstep > drift + 1.0
    assert yaw[-1] > 0.5 * (drift + lockstep)
    assert latest_simulator(probe)['yaw_mode'] == 'free'
