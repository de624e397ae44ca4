"""No silent misconfiguration: every node refuses, at start-up, what it cannot take.

Each case runs the real executable (as ``ros2 run`` finds it) and checks the exit
status and the one ``[ERROR]`` line: unknown names from ``-p`` and from parameter
files (with the nearest known name), wrong-typed overrides over a parameter file
(which rclpy drops silently), a missing file, range messages; and that the ROS
conventions (``use_sim_time``, ``/**`` and node-name keys) and a preset shared by the
simulator and wall_aero keep working.
"""
from __future__ import annotations

import math
import re
import signal
import sys
import time
from pathlib import Path

import pytest
from message_samples import NO_MARGIN_TREND
from vision.vision_helpers import pendulum_trace, small_geometry

from slung_interfaces.msg import DivergenceStatus
from slung_sim import topics
from slung_sim.bag.typestore import project_typestore
from slung_sim.bag.writer import BagWriter
from slung_sim.nodes.player_node import RECORDED_DIVERGENCE_TOPIC
from slung_sim.ros_common import qos
from slung_sim.ros_common.runner import ACK_WAIT_S
from slung_vision.render.planar import render_video

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parents[1] / 'ros_ws' / 'src' / 'slung_sim' / 'config'
VISION_CONFIG = HERE.parents[1] / 'ros_ws' / 'src' / 'slung_vision' / 'config'
PRESET = CONFIG / 'conex_42in.yaml'
DIVERGENCE_TYPE = 'slung_interfaces/msg/DivergenceStatus'


def error_line(process) -> str:
    """The one [ERROR] line of a process that refused to start."""
    output = process.output()
    lines = [line for line in output.splitlines() if line.startswith('[ERROR]')]
    assert len(lines) == 1, output
    assert 'Traceback' not in output, output
    return lines[0]


def refused(process) -> str:
    assert process.wait_for_exit(60) == 2, process.output()
    return error_line(process)


@pytest.fixture(scope='module')
def video(tmp_path_factory) -> tuple[Path, object]:
    """A 4 s swing, 320x240 px at 30 fps, and its scene geometry."""
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 4.0)
    geometry = small_geometry(amplitude)
    path = tmp_path_factory.mktemp('video') / 'swing.mkv'
    render_video(path, t, theta, geometry)
    return path, geometry


@pytest.fixture(scope='module')
def verdict_bag(tmp_path_factory) -> Path:
    """A bag of 20 DivergenceStatus messages, one every 50 ms, on each verdict topic
    (the swing monitor's, the yaw monitor's and the pitch monitor's)."""
    path = tmp_path_factory.mktemp('bags') / 'verdicts'
    store = project_typestore()
    types = store.types
    with BagWriter(path) as bag:
        for topic in qos.VERDICT_TOPICS:
            bag.add_topic(topic, DIVERGENCE_TYPE)
        for k, topic in ((k, topic) for k in range(20) for topic in qos.VERDICT_TOPICS):
            stamp_ns = 10**9 + k * 50_000_000
            message = types[DIVERGENCE_TYPE](
                header=types['std_msgs/msg/Header'](
                    stamp=types['builtin_interfaces/msg/Time'](
                        sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=''),
                state=1, trigger=0, amplitude_rad=0.1, growth_rate_per_s=0.0,
                growth_factor_per_cycle=1.0, damping_ratio=0.0, frequency_rad_s=4.5,
                time_to_threshold_s=math.inf, amplitude_threshold_rad=0.7,
                growth_rate_threshold_per_s=0.004, growth_rate_clear_per_s=0.002,
                min_cycles=5.0, source_topic='/slung/load_state', window_sample_count=k,
                nan_sample_count=0, loop_health=0,
                watched_angle=qos.VERDICT_TOPICS.index(topic), **NO_MARGIN_TREND)
            bag.write(topic, stamp_ns,
                      bytes(store.serialize_cdr(message, DIVERGENCE_TYPE)))
    return path


def node_arguments(name: str, video, verdict_bag, tmp_path: Path) -> tuple[str, dict]:
    """(package, parameters) that start each node cleanly."""
    path, geometry = video
    return {
        'simulator': ('slung_sim', {'autostart': False}),
        'wall_aero': ('slung_sim', {}),
        'monitor': ('slung_sim', {}),
        'recorder': ('slung_sim', {'output': str(tmp_path / 'bag')}),
        'player': ('slung_sim', {'bag': str(verdict_bag), 'start_delay_s': 5.0}),
        'vision': ('slung_vision', {'video_path': str(path), 'pivot_u_px': geometry.pivot_u_px,
                                    'pivot_v_px': geometry.pivot_v_px,
                                    'calibrate_pivot': False}),
    }[name]


NODES = ('simulator', 'wall_aero', 'monitor', 'recorder', 'player', 'vision')
#: A misspelling of one of each node's own parameters, and the name it should suggest.
MISSPELLED = {'simulator': ('timout_s', 'timeout_s'), 'wall_aero': ('nan_polcy', 'nan_policy'),
              'monitor': ('window_sec', 'window_s'), 'recorder': ('ouput', 'output'),
              'player': ('rat', 'rate'), 'vision': ('min_confidense', 'min_confidence')}


@pytest.mark.parametrize('name', NODES)
def test_every_node_refuses_an_unknown_name_from_p_naming_the_nearest(
        ros_graph, tmp_path, name, video, verdict_bag) -> None:
    package, parameters = node_arguments(name, video, verdict_bag, tmp_path)
    typo, meant = MISSPELLED[name]
    process = ros_graph.start(package, name, parameters={**parameters, typo: 1.0})
    line = refused(process)
    assert f"unknown parameter '{typo}' (from -p; did you mean '{meant}'?)" in line, line
    assert line.startswith(f'[ERROR] {name}: rejected parameters:'), line


@pytest.mark.parametrize('name, typo, meant', [
    ('encoder', 'prot', 'port'), ('player', 'bga', 'bag')])
def test_a_misspelt_name_is_refused_before_its_default_is_acted_on(
        ros_graph, name, typo, meant) -> None:
    # Without the check in the constructor, the encoder reports the default port
    # missing and the player reports no bag: true, but not the user's mistake.
    process = ros_graph.start('slung_sim', name, parameters={typo: '/tmp/nowhere'})
    line = refused(process)
    assert f"unknown parameter '{typo}' (from -p; did you mean '{meant}'?)" in line, line


@pytest.mark.parametrize('name', NODES)
def test_every_node_refuses_an_unknown_name_from_its_own_section(
        ros_graph, tmp_path, name, video, verdict_bag) -> None:
    package, parameters = node_arguments(name, video, verdict_bag, tmp_path)
    typo, meant = MISSPELLED[name]
    params_file = tmp_path / 'node.yaml'
    params_file.write_text(f'/{name}:\n  ros__parameters:\n    {typo}: 1.0\n')
    process = ros_graph.start(package, name, params_file=params_file, parameters=parameters)
    line = refused(process)
    assert f"unknown parameter '{typo}' (from {params_file} [/{name}]; did you mean " \
           f"'{meant}'?)" in line, line


def test_a_misspelled_name_in_a_wildcard_section_is_refused(ros_graph, tmp_path) -> None:
    params_file = tmp_path / 'preset.yaml'
    params_file.write_text(PRESET.read_text().replace('tunnel_width_m:', 'tunnel_widht_m:'))
    process = ros_graph.start('slung_sim', 'wall_aero', params_file=params_file)
    line = refused(process)
    assert "unknown parameter 'tunnel_widht_m'" in line and "'tunnel_width_m'" in line, line


def test_the_issue_s_example_a_misspelled_p_over_the_preset(ros_graph) -> None:
    process = ros_graph.start('slung_sim', 'wall_aero', params_file=PRESET,
                              parameters={'tunnel_widht_m': 2.0})
    line = refused(process)
    assert "unknown parameter 'tunnel_widht_m' (from -p; did you mean 'tunnel_width_m'?)" \
        in line, line


def test_a_wrong_typed_p_over_a_parameter_file_is_refused(ros_graph) -> None:
    # rclpy keeps the file's 1.0668 m and drops 'wide' without a word.
    process = ros_graph.start('slung_sim', 'wall_aero', params_file=PRESET,
                              parameters={'tunnel_width_m': 'wide'})
    line = refused(process)
    assert "tunnel_width_m='wide': expected a float, got a string (from -p)" in line, line


def test_the_vision_node_refuses_a_wrong_typed_p_over_its_file(ros_graph, video) -> None:
    path, geometry = video
    process = ros_graph.start(
        'slung_vision', 'vision', params_file=VISION_CONFIG / 'vision_axial.yaml',
        parameters={'video_path': str(path), 'pivot_u_px': geometry.pivot_u_px,
                    'pivot_v_px': geometry.pivot_v_px, 'calibrate_pivot': False,
                    'min_confidence': 'abc'})
    line = refused(process)
    assert "min_confidence='abc': expected a float, got a string (from -p)" in line, line


def test_a_wrong_typed_value_in_a_file_under_a_p_is_refused_too(ros_graph, tmp_path) -> None:
    params_file = tmp_path / 'monitor.yaml'
    params_file.write_text('/monitor:\n  ros__parameters:\n    window_s: long\n')
    process = ros_graph.start('slung_sim', 'monitor', params_file=params_file,
                              parameters={'window_s': 10.0})
    line = refused(process)
    assert f"window_s='long': expected a float, got a string (from {params_file} " \
           "[/monitor])" in line, line


def test_a_missing_parameter_file_is_named_before_rcl_parses(ros_graph, tmp_path) -> None:
    missing = tmp_path / 'nope.yaml'
    process = ros_graph.start('slung_sim', 'wall_aero', params_file=missing)
    assert refused(process) == f"[ERROR] --params-file '{missing}': file does not exist"


@pytest.mark.parametrize('name, value, message', [
    ('mass_kg', -1.0, 'mass_kg=-1.0 must be > 0'),
    ('mass_kg', 0.0, 'mass_kg=0.0 must be > 0'),
    ('damping_n_m_s_per_rad', -1.0, 'damping_n_m_s_per_rad=-1.0 must be >= 0'),
])
def test_range_messages_are_worded_from_the_real_bound(ros_graph, name, value,
                                                       message) -> None:
    process = ros_graph.start('slung_sim', 'wall_aero', params_file=PRESET,
                              parameters={name: value})
    line = refused(process)
    assert line == f'[ERROR] wall_aero: rejected parameters: {message}', line


_SWING_TOPIC_IS_TAKEN = (f"status_topic {qos.DIVERGENCE_TOPIC} is the swing verdicts' "
                        f"topic, and this monitor watches the yaw (watched_angle); leave "
                        f"status_topic empty for {qos.YAW_DIVERGENCE_TOPIC}")


@pytest.mark.parametrize('parameters, ros_args, message', [
    ({'watched_angle': 'roll'}, [], "watched_angle='roll' must be one of swing, yaw, pitch"),
    ({'watched_angle': 'Yaw'}, [], "watched_angle='Yaw' must be one of swing, yaw, pitch"),
    ({'watched_angle': 'yaw', 'source_type': 'TrackedAngle'}, [],
     f'watched_angle=yaw needs a LoadState source, and {qos.LOAD_STATE_TOPIC} carries '
     f'TrackedAngle, which has no yaw_angle_rad (the vision tracker measures the swing only)'),
    ({'watched_angle': 'yaw', 'source_topic': qos.TRACKED_ANGLE_TOPIC}, [],
     f'watched_angle=yaw needs a LoadState source, and {qos.TRACKED_ANGLE_TOPIC} carries '
     f'TrackedAngle, which has no yaw_angle_rad (the vision tracker measures the swing only)'),
    ({'watched_angle': 'yaw', 'status_topic': qos.DIVERGENCE_TOPIC}, [], _SWING_TOPIC_IS_TAKEN),
    ({'watched_angle': 'yaw'}, ['-r', f'{qos.YAW_DIVERGENCE_TOPIC}:={qos.DIVERGENCE_TOPIC}'],
     _SWING_TOPIC_IS_TAKEN),
    ({'status_topic': qos.YAW_DIVERGENCE_TOPIC}, [],
     f"status_topic {qos.YAW_DIVERGENCE_TOPIC} is the yaw verdicts' topic, and this monitor "
     f"watches the swing (watched_angle); leave status_topic empty for "
     f"{qos.DIVERGENCE_TOPIC}"),
])
def test_the_monitor_refuses_an_angle_it_cannot_watch_or_a_verdict_topic_it_would_mix(
        ros_graph, parameters, ros_args, message) -> None:
    process = ros_graph.start('slung_sim', 'monitor', parameters=parameters,
                              ros_args=['-r', '__node:=yaw_monitor', *ros_args])
    assert refused(process) == f'[ERROR] yaw_monitor: rejected parameters: {message}'


def test_the_shared_preset_starts_simulator_and_wall_aero_and_use_sim_time_works(
        ros_graph) -> None:
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=PRESET,
                                parameters={'use_sim_time': True})
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=PRESET,
                                parameters={'autostart': False})
    wall_aero.wait_for_output(r'wall_aero ready', timeout_s=60)
    simulator.wait_for_output(r'\[simulator\]', timeout_s=60)
    ros_graph.probe.wait_for_topic(qos.WALL_FORCE_TOPIC, timeout_s=60)
    time.sleep(1.0)   # past the start-up check, which runs before the first spin
    assert wall_aero.is_running() and simulator.is_running()
    assert wall_aero.stop(signal.SIGINT, timeout_s=30) == 0, wall_aero.output()
    assert simulator.stop(signal.SIGINT, timeout_s=30) == 0, simulator.output()


def test_a_node_given_the_preset_says_which_shared_names_it_does_not_use(ros_graph) -> None:
    monitor = ros_graph.start('slung_sim', 'monitor', params_file=PRESET)
    monitor.wait_for_output(r'not used by monitor: \d+ shared physics parameter\(s\) of a '
                            r'wildcard', timeout_s=60)
    assert monitor.stop(signal.SIGINT, timeout_s=30) == 0, monitor.output()


def test_a_section_for_another_node_does_not_apply(ros_graph) -> None:
    # monitor.yaml's /monitor: section is not wall_aero's business, as in rcl.
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=PRESET,
                                ros_args=['--params-file', str(CONFIG / 'monitor.yaml')])
    wall_aero.wait_for_output(r'wall_aero ready', timeout_s=60)
    time.sleep(1.0)
    assert wall_aero.stop(signal.SIGINT, timeout_s=30) == 0, wall_aero.output()


def test_playback_keeps_recorded_verdicts_off_the_live_topic(ros_graph, verdict_bag) -> None:
    probe = ros_graph.probe
    yaw_recorded_topic = qos.YAW_DIVERGENCE_TOPIC + '/recorded'
    pitch_recorded_topic = topics.PITCH_DIVERGENCE_TOPIC + '/recorded'
    live = probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    recorded = probe.subscribe(RECORDED_DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    live_yaw = probe.subscribe(qos.YAW_DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    recorded_yaw = probe.subscribe(yaw_recorded_topic, DivergenceStatus, qos.STATUS_QOS)
    live_pitch = probe.subscribe(topics.PITCH_DIVERGENCE_TOPIC, DivergenceStatus,
                                 qos.STATUS_QOS)
    recorded_pitch = probe.subscribe(pitch_recorded_topic, DivergenceStatus, qos.STATUS_QOS)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(verdict_bag),
        'wait_for_subscribers': [RECORDED_DIVERGENCE_TOPIC, yaw_recorded_topic,
                                 pitch_recorded_topic]})
    probe.wait_for_messages(RECORDED_DIVERGENCE_TOPIC, 20, timeout_s=60)
    probe.wait_for_messages(yaw_recorded_topic, 20, timeout_s=60)
    probe.wait_for_messages(pitch_recorded_topic, 20, timeout_s=60)
    assert player.wait_for_exit(60) == 0, player.output()
    probe.spin_for(0.5)
    assert len(recorded) == 20 and not live, (len(recorded), len(live))
    assert len(recorded_yaw) == 20 and not live_yaw, (len(recorded_yaw), len(live_yaw))
    assert len(recorded_pitch) == 20 and not live_pitch, (len(recorded_pitch),
                                                          len(live_pitch))
    assert [m.window_sample_count for m in recorded] == list(range(20))
    assert {m.watched_angle for m in recorded_yaw} == {DivergenceStatus.WATCHED_YAW}
    assert {m.watched_angle for m in recorded_pitch} == {DivergenceStatus.WATCHED_PITCH}
    assert f'{qos.DIVERGENCE_TOPIC} -> {RECORDED_DIVERGENCE_TOPIC}' in player.output()
    assert f'{qos.YAW_DIVERGENCE_TOPIC} -> {yaw_recorded_topic}' in player.output()
    assert f'{topics.PITCH_DIVERGENCE_TOPIC} -> {pitch_recorded_topic}' in player.output()


def test_a_dead_reader_is_noticed_not_waited_out(ros_graph) -> None:
    monitor = ros_graph.start('slung_sim', 'monitor', parameters={'status_period_s': 0.05})
    reader = ros_graph.start_argv(
        [sys.executable, str(HERE / 'idle_reader.py'), qos.DIVERGENCE_TOPIC], 'reader')
    reader.wait_for_output(r'received', timeout_s=60)
    reader.popen.send_signal(signal.SIGKILL)
    reader.wait_for_exit(10)
    time.sleep(0.3)   # the monitor publishes a few verdicts the dead reader never acknowledges
    started = time.monotonic()
    assert monitor.stop(signal.SIGINT, timeout_s=30) == 0, monitor.output()
    stop_s = time.monotonic() - started
    output = monitor.output()
    warnings = [line for line in output.splitlines() if 'acknowledgement' in line]
    assert len(warnings) == 1, output
    assert re.search(rf'{qos.DIVERGENCE_TOPIC}: reader .*\(pid {reader.pid & 0xFFFF}\) is gone',
                     warnings[0]), warnings[0]
    # Waiting it out would take the whole bound.
    assert stop_s < ACK_WAIT_S, (stop_s, output)


def test_the_player_names_a_folder_of_random_bytes_as_unreadable(ros_graph, tmp_path) -> None:
    folder = tmp_path / 'noise'
    folder.mkdir()
    (folder / 'run.mcap').write_bytes(bytes(range(256)) * 16)
    player = ros_graph.start('slung_sim', 'player', parameters={'bag': str(folder)})
    line = refused(player)
    assert 'run.mcap (not mcap: it does not start with the mcap magic)' in line, line
    assert 'without mcap/db3 files' not in line
