"""The recorder and player as processes on a private ROS domain (tests/ros_harness.py).

A test-owned publisher (stream_publisher.py) stands in for the simulator; bags for the
player are written with the pure BagWriter, so their exact content is known.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # --import-mode=importlib: the helpers beside this file
from bag_samples import LOAD_STATE, serialized_load_state  # noqa: E402
from message_samples import PROJECT_MESSAGES, message_class, message_differences, sample_message  # noqa: E402
from stream_publisher import SAMPLE_TOPIC_PREFIX, stream_values  # noqa: E402

from slung_sim.bag.reader import BagReader, read_topic_arrays, unfinished_storage_files  # noqa: E402
from slung_sim.bag.writer import BagWriter  # noqa: E402
from slung_sim.errors import SlungSimError  # noqa: E402
from slung_sim.ros_common.processes import find_executable  # noqa: E402


def _workspace_sourced() -> bool:
    try:
        find_executable('slung_sim', 'recorder')
    except Exception:  # no AMENT_PREFIX_PATH, or the workspace is not built
        return False
    return True


# The pure command (PYTHONPATH only) runs tests/bag too; these need `source env.sh`,
# and -ra names them as skipped with that reason. run-tests.sh and CI source it.
pytestmark = [pytest.mark.ros, pytest.mark.skipif(
    not _workspace_sourced(), reason='needs the built workspace: source env.sh')]

PUBLISHER = str(HERE / 'stream_publisher.py')


def start_recorder(ros_graph, output: Path, **parameters):
    recorder = ros_graph.start('slung_sim', 'recorder',
                               parameters={'output': str(output), **parameters})
    recorder.wait_for_output(r'recording to ')
    return recorder


def start_publisher(ros_graph, *args: str):
    return ros_graph.start_argv([sys.executable, PUBLISHER, *args], 'publisher')


def test_recorded_samples_decode_identically_in_mcap_ros2(ros_graph, tmp_path):
    """Every project message, with NaN/inf/-0.0 and non-ASCII strings, recorded by the
    default topic selection, decodes in mcap-ros2-support (an independent reader) with
    the field values that were published."""
    from mcap_ros2.reader import read_ros2_messages

    bag = tmp_path / 'samples'
    recorder = start_recorder(ros_graph, bag)
    publisher = start_publisher(ros_graph, 'samples', '--count', '3', '--seed', 'rec',
                                '--subscribers', '1')
    publisher.wait_for_output('all acknowledged', timeout_s=60)
    assert recorder.stop(signal.SIGINT) == 0
    received = defaultdict(list)
    for file in sorted(bag.glob('*.mcap')):
        for message in read_ros2_messages(str(file)):
            received[message.channel.topic].append(message.ros_msg)
    assert sorted(received) == sorted(SAMPLE_TOPIC_PREFIX + n for n in PROJECT_MESSAGES)
    for name in PROJECT_MESSAGES:
        decoded = received[SAMPLE_TOPIC_PREFIX + name]
        assert len(decoded) == 3
        for k, actual in enumerate(decoded):
            expected = sample_message(message_class(name), f'rec/{k}')
            assert message_differences(expected, actual) == [], (name, k)
    with BagReader(bag) as reader:
        assert {t: i.message_count for t, i in reader.topics.items()} == {
            SAMPLE_TOPIC_PREFIX + n: 3 for n in PROJECT_MESSAGES}


def test_sqlite3_zstd_split_keeps_every_message_and_closes_on_sigterm(ros_graph, tmp_path):
    bag = tmp_path / 'stream'
    rate_hz, count = 500.0, 1500
    recorder = start_recorder(ros_graph, bag, storage='sqlite3', compression='zstd',
                              split_duration_s=1.0,
                              topics=['/slung/load_state', '/slung/wall_force'])
    publisher = start_publisher(ros_graph, 'stream', '--rate-hz', str(rate_hz), '--count',
                                str(count))
    publisher.wait_for_output('all acknowledged', timeout_s=60)
    assert recorder.stop(signal.SIGTERM) == 0
    assert 'closed bag' in recorder.output()
    assert len(list(bag.glob('*.db3'))) >= 3  # 3 s of log time in 1 s files
    state = read_topic_arrays(bag, '/slung/load_state')
    force = read_topic_arrays(bag, '/slung/wall_force')
    np.testing.assert_array_equal(state['step_index'], np.arange(count))
    np.testing.assert_array_equal(force['step_index'], np.arange(count))
    expected = [stream_values(k, rate_hz) for k in range(count)]
    np.testing.assert_array_equal(state['swing_angle_rad'],
                                  [v['swing_angle_rad'] for v in expected])
    np.testing.assert_array_equal(force['lateral_force_n'],
                                  [v['lateral_force_n'] for v in expected])


@pytest.mark.both_executors
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigterm_in_a_backlog_writes_every_delivered_message_and_closes(ros_graph, tmp_path,
                                                                        storage):
    """A burst the recorder cannot keep up with, split every 0.1 s of log time, and a
    SIGTERM as soon as DDS has delivered it all: the stop waits for the write (and the
    split rotation) under way, writes what was delivered, then closes every file."""
    bag = tmp_path / 'burst'
    rate_hz, count = 20000.0, 3000
    recorder = start_recorder(ros_graph, bag, storage=storage, split_duration_s=0.1,
                              topics=['/slung/load_state', '/slung/wall_force'])
    publisher = start_publisher(ros_graph, 'stream', '--rate-hz', str(rate_hz), '--count',
                                str(count))
    publisher.wait_for_output('all acknowledged', timeout_s=60)
    assert recorder.stop(signal.SIGTERM) == 0, recorder.output()
    assert unfinished_storage_files(bag) == []
    for topic in ('/slung/load_state', '/slung/wall_force'):
        np.testing.assert_array_equal(read_topic_arrays(bag, topic)['step_index'],
                                      np.arange(count), err_msg=topic)


def test_sigkilled_recorder_bag_is_made_readable_by_the_recovery_command(ros_graph, tmp_path):
    bag = tmp_path / 'killed'
    recorder = start_recorder(ros_graph, bag, flush_interval_s=0.2)
    publisher = start_publisher(ros_graph, 'stream', '--rate-hz', '500', '--count', '5000')
    publisher.wait_for_output('publishing 5000', timeout_s=30)
    staging = bag / 'killed_0' / 'killed_0.mcap'
    deadline = time.monotonic() + 30.0
    # Wait until a few flushes have put data in the file (never a fixed sleep).
    while not (staging.exists() and staging.stat().st_size > 20_000):
        assert time.monotonic() < deadline, 'the recorder never flushed'
        time.sleep(0.05)
    recorder.popen.send_signal(signal.SIGKILL)
    recorder.popen.wait(timeout=10)
    assert 'published 5000' not in publisher.output(), 'killed too late to lose anything'
    with pytest.raises(SlungSimError, match=f'run `slung-bag-recover {bag}`'):
        BagReader(bag)
    result = subprocess.run([str(find_executable('slung_sim', 'slung-bag-recover')), str(bag)],
                            capture_output=True, text=True, env=ros_graph.env, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'recovered' in result.stdout
    steps = read_topic_arrays(bag, '/slung/load_state')['step_index']
    assert 0 < steps.size < 5000
    np.testing.assert_array_equal(steps, np.arange(steps.size))


def test_recorder_refuses_an_existing_output_path(ros_graph, tmp_path):
    existing = tmp_path / 'existing'
    existing.mkdir()
    (existing / 'keep.txt').write_text('mine')
    recorder = ros_graph.start('slung_sim', 'recorder', parameters={'output': str(existing)})
    assert recorder.wait_for_exit(timeout_s=30) == 2
    # One line, the project's node convention (slung_sim.ros_common.runner), no traceback.
    assert f"[ERROR] bag output path: '{existing}' already exists" in recorder.output()
    assert 'Traceback' not in recorder.output()
    assert [p.name for p in existing.iterdir()] == ['keep.txt']


def _write_unknown_type_bag(path: Path) -> None:
    with BagWriter(path) as bag:
        bag.add_topic('/slung/thing', 'fake_msgs/msg/Thing', msgdef='float64 x',
                      rihs01='RIHS01_' + '1' * 64)
        bag.write('/slung/thing', 1, b'\x00\x01\x00\x00' + bytes(8))


@pytest.mark.parametrize('case, match', [
    ('missing', 'no such file or directory'),
    ('corrupt', 'corrupt or unreadable'),
    ('unknown_type', "'fake_msgs/msg/Thing': no Python class is installed")])
def test_player_errors_are_clear(ros_graph, tmp_path, case, match):
    path = tmp_path / case
    if case == 'corrupt':
        path.mkdir()
        (path / 'corrupt_0.mcap').write_bytes(os.urandom(2048))
        (path / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    elif case == 'unknown_type':
        _write_unknown_type_bag(path)
    player = ros_graph.start('slung_sim', 'player', parameters={'bag': str(path)})
    assert player.wait_for_exit(timeout_s=30) == 2
    output = player.output()
    assert '[ERROR] ' in output and match in output, output
    assert 'Traceback' not in output


#: Every third message of the timed bag is this much late [ns].
IRREGULARITY_NS: int = 3_000_000
#: Regular spacing of the timed bag [ns]: 100 Hz, a rate that the player, DDS and the
#: recorder meet with a wide margin even when the machine is shared.
SPACING_NS: int = 10_000_000


def _write_timed_bag(path: Path, count: int, topics=('/slung/load_state',)) -> list[int]:
    """Log times SPACING_NS apart, every third one late by IRREGULARITY_NS; stamps equal."""
    times = [10**9 + SPACING_NS * k + (IRREGULARITY_NS if k % 3 == 1 else 0)
             for k in range(count)]
    with BagWriter(path) as bag:
        for topic in topics:
            bag.add_topic(topic, LOAD_STATE)
        for k, t in enumerate(times):
            for topic in topics:
                bag.write(topic, t, serialized_load_state(k, t))
    return times


@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_playback_replays_every_message_in_order_with_its_clock(ros_graph, tmp_path, rate):
    """The deterministic part of a timed playback: every message, byte for byte, in
    order, /clock monotonic within the bag's span. How closely the replay keeps the
    recorded spacing (the slope of replay time on recorded time within 0.5 % of
    1 / rate) depends on the machine's load, so it is measured in bench/bench_bag.py;
    the schedule it follows is tested exactly in test_bag_pure
    (test_schedule_scales_recorded_spacing_by_the_rate)."""
    original = tmp_path / 'original'
    times = np.array(_write_timed_bag(original, 200))
    replay = tmp_path / 'replay'
    recorder = start_recorder(ros_graph, replay)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(original), 'rate': rate, 'wait_for_subscribers': ['/slung/load_state']})
    assert player.wait_for_exit(timeout_s=60) == 0, player.output()
    recorder.stop(signal.SIGINT)
    with BagReader(original) as bag:
        sent = [m.data for m in bag.messages()]
    with BagReader(replay) as bag:
        assert [m.data for m in bag.messages(['/slung/load_state'])] == sent
    replayed = read_topic_arrays(replay, '/slung/load_state')['log_time_ns']
    assert np.all(np.diff(replayed) >= 0)
    clock = read_topic_arrays(replay, '/clock')['clock']
    assert clock.size > 0
    assert np.all(np.diff(clock) >= 0)
    assert times[0] <= clock.min() and clock.max() <= times[-1]


def test_playback_filters_remaps_and_windows_topics(ros_graph, tmp_path):
    original = tmp_path / 'original'
    times = np.array(_write_timed_bag(original, 400, ('/slung/load_state', '/slung/other')))
    replay = tmp_path / 'replay'
    recorder = start_recorder(ros_graph, replay)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(original), 'topics': ['/slung/load_state'],
        # Quoted, since rcl would read the ':=' inside the value as the override's own.
        'remap': "['/slung/load_state:=/slung/replayed']", 'start_offset_s': 0.5,
        'duration_s': 0.75, 'as_fast_as_possible': True, 'clock_rate_hz': 0.0,
        'wait_for_subscribers': ['/slung/replayed']})
    assert player.wait_for_exit(timeout_s=60) == 0, player.output()
    recorder.stop(signal.SIGINT)
    with BagReader(replay) as bag:
        assert list(bag.topics) == ['/slung/replayed']
        played = [m.data for m in bag.messages()]
    window = (times >= times[0] + 500_000_000) & (times < times[0] + 1_250_000_000)
    assert 0 < np.count_nonzero(window) < times.size
    expected = [serialized_load_state(k, int(t)) for k, t in enumerate(times) if window[k]]
    assert played == expected


def test_mark_playback_sets_the_source_of_replayed_states(ros_graph, tmp_path):
    original = tmp_path / 'original'
    _write_timed_bag(original, 50)
    replay = tmp_path / 'replay'
    recorder = start_recorder(ros_graph, replay)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(original), 'mark_playback': True, 'as_fast_as_possible': True,
        'clock_rate_hz': 0.0, 'wait_for_subscribers': ['/slung/load_state']})
    assert player.wait_for_exit(timeout_s=60) == 0, player.output()
    recorder.stop(signal.SIGINT)
    recorded = read_topic_arrays(original, '/slung/load_state')
    replayed = read_topic_arrays(replay, '/slung/load_state')
    assert set(recorded['source']) == {2} and np.all(replayed['source'] == 3)
    for name in ('step_index', 'swing_angle_rad', 'swing_rate_rad_s', 'stamp_ns',
                 'centre_position_m.y'):
        np.testing.assert_array_equal(replayed[name], recorded[name], err_msg=name)


@pytest.mark.slow
def test_replayed_live_run_gets_the_live_verdict(ros_graph, tmp_path):
    """A live closed-loop run (simulator, wall_aero, monitor and the recorder, started
    by ``slung-closed-loop``) is played back into a fresh monitor, which must publish
    the very statuses the live monitor published: same stamps, states, triggers and
    estimates, since it judges the same samples on their own (bag) stamps."""
    from rclpy.qos import QoSProfile

    from slung_interfaces.msg import DivergenceStatus
    from slung_sim.ros_common.qos import DIVERGENCE_TOPIC, STATUS_QOS

    run = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '12',
                          '--out-dir', str(tmp_path / 'live'))
    assert run.wait_for_exit(timeout_s=300) == 0, run.output()
    (bag,) = (tmp_path / 'live').glob('closed_loop_*/bag')
    live = read_topic_arrays(bag, DIVERGENCE_TOPIC)
    assert live['state'].size > 10
    assert live['state'][-1] != DivergenceStatus.STATE_INSUFFICIENT_DATA  # a real verdict

    # Deep enough to keep every status of the replay (one per 0.1 s of source time).
    statuses = ros_graph.probe.subscribe(DIVERGENCE_TOPIC, DivergenceStatus, QoSProfile(
        depth=10_000, reliability=STATUS_QOS.reliability, durability=STATUS_QOS.durability))
    ros_graph.start('slung_sim', 'monitor')
    player = ros_graph.start('slung_sim', 'player', parameters={
        # At the recorded pace, as on a replayed tunnel run.
        'bag': str(bag), 'topics': ['/slung/load_state'],
        'wait_for_subscribers': ['/slung/load_state']})
    assert player.wait_for_exit(timeout_s=300) == 0, player.output()
    last_stamp_ns = int(live['stamp_ns'][-1])
    ros_graph.probe.spin_until(
        lambda: statuses and (statuses[-1].header.stamp.sec * 10**9
                              + statuses[-1].header.stamp.nanosec) >= last_stamp_ns,
        timeout_s=60, what='the replayed monitor to reach the end of the run')

    def rows(stamps_ns, states, triggers, amplitudes, growths):
        return [(int(s), int(st), int(tr), float(a), float(g))
                for s, st, tr, a, g in zip(stamps_ns, states, triggers, amplitudes, growths)]

    replayed = rows([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in statuses],
                    [m.state for m in statuses], [m.trigger for m in statuses],
                    [m.amplitude_rad for m in statuses],
                    [m.growth_rate_per_s for m in statuses])
    expected = rows(live['stamp_ns'], live['state'], live['trigger'], live['amplitude_rad'],
                    live['growth_rate_per_s'])
    # NaN estimates (too few cycles yet) compare equal to NaN.
    normalise = [tuple('nan' if isinstance(v, float) and np.isnan(v) else v for v in row)
                 for row in replayed]
    assert normalise == [tuple('nan' if isinstance(v, float) and np.isnan(v) else v
                               for v in row) for row in expected]


def test_looping_playback_repeats_the_window_until_stopped(ros_graph, tmp_path):
    original = tmp_path / 'original'
    _write_timed_bag(original, 50)
    with BagReader(original) as bag:
        sent = [m.data for m in bag.messages()]
    from slung_interfaces.msg import LoadState
    from slung_sim.ros_common.qos import STATE_QOS

    received = ros_graph.probe.subscribe('/slung/load_state', LoadState, STATE_QOS, raw=True)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(original), 'loop': True, 'rate': 4.0,
        'wait_for_subscribers': ['/slung/load_state']})
    ros_graph.probe.wait_for_messages('/slung/load_state', count=2 * len(sent) + 10,
                                      timeout_s=60)
    assert player.stop(signal.SIGINT) == 0
    assert player.is_running() is False
    # Pass after pass, the same messages in the same order.
    assert received[:2 * len(sent) + 10] == (sent * 3)[:2 * len(sent) + 10]
