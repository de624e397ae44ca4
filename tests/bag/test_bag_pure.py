"""Pure tests of slung_sim.bag (no rclpy): typestore, writer, reader, recovery, playback
scheduling, compare and the two CLIs."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # --import-mode=importlib: the helpers beside this file
from bag_samples import (  # noqa: E402 (helpers path first)
    LOAD_STATE,
    TOPIC,
    expected_columns,
    load_state,
    serialized_load_state,
    write_stream,
)

from slung_sim.bag.compare import Trace, compare_traces  # noqa: E402 (helpers path first)
from slung_sim.bag.playback import (  # noqa: E402 (helpers path first)
    SOURCE_PLAYBACK,
    PlaybackOptions,
    parse_remaps,
    pass_duration_s,
    playback_window_ns,
    played_topics,
    schedule_pass,
    with_playback_source,
)
from slung_sim.bag.reader import BagReader, RawMessage, TopicInfo, read_topic_arrays  # noqa: E402 (helpers path first)
from slung_sim.bag.recover import recover_bag  # noqa: E402 (helpers path first)
from slung_sim.bag.typestore import PROJECT_MESSAGE_NAMES, find_message_dir, project_typestore  # noqa: E402 (helpers path first)
from slung_sim.bag.writer import BagWriter, BagWriterOptions  # noqa: E402 (helpers path first)
from slung_sim.errors import SlungSimError  # noqa: E402 (helpers path first)
from slung_sim.tools import compare_cli, recover_cli  # noqa: E402 (helpers path first)


# -- typestore ----------------------------------------------------------------------------
@pytest.mark.parametrize('name', PROJECT_MESSAGE_NAMES)
def test_typestore_registers_every_field_of_the_msg_file(name):
    store = project_typestore()
    typename = f'slung_interfaces/msg/{name}'
    _, fields = store.fielddefs[typename]
    text = (find_message_dir() / f'{name}.msg').read_text()
    declared = [line.split()[1] for line in text.splitlines()
                if line.strip() and not line.lstrip().startswith('#') and '=' not in line]
    assert [f[0] for f in fields] == declared


# -- writer and reader --------------------------------------------------------------------
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_round_trip_keeps_bytes_and_field_values(tmp_path, storage, compression):
    count = 300
    sent = write_stream(tmp_path / 'bag', count,
                        options=BagWriterOptions(storage=storage, compression=compression))
    with BagReader(tmp_path / 'bag') as bag:
        assert bag.topics == {TOPIC: TopicInfo(TOPIC, LOAD_STATE, count)}
        assert [m.data for m in bag.messages()] == sent
    arrays = read_topic_arrays(tmp_path / 'bag', TOPIC)
    for name, values in expected_columns(count).items():
        np.testing.assert_array_equal(arrays[name], values, err_msg=name)
    np.testing.assert_array_equal(arrays['log_time_ns'], arrays['stamp_ns'])
    assert set(arrays['header.frame_id']) == {'tunnel'}


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_mcap_ros2_support_decodes_every_split_file(tmp_path, compression):
    # An independent reader (mcap-ros2-support) on the files alone, without
    # metadata.yaml: each split is a complete mcap with its schemas.
    from mcap_ros2.reader import read_ros2_messages

    write_stream(tmp_path / 'bag', 600, options=BagWriterOptions(
        compression=compression, split_duration_s=0.25))
    files = sorted((tmp_path / 'bag').glob('*.mcap'), key=lambda p: int(p.stem.split('_')[-1]))
    assert len(files) == 3
    decoded = [m.ros_msg for f in files for m in read_ros2_messages(str(f))]
    expected = expected_columns(600)
    np.testing.assert_array_equal([m.step_index for m in decoded], expected['step_index'])
    np.testing.assert_array_equal([m.swing_angle_rad for m in decoded],
                                  expected['swing_angle_rad'])
    np.testing.assert_array_equal([m.centre_position_m.y for m in decoded],
                                  expected['centre_position_m.y'])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_split_by_duration_makes_one_file_per_interval(tmp_path, storage):
    # 1000 messages 1 ms apart span 0.999 s; 0.25 s splits give files starting at
    # 0, 250, 500 and 750 ms.
    write_stream(tmp_path / 'bag', 1000, options=BagWriterOptions(
        storage=storage, split_duration_s=0.25))
    files = sorted(p.name for p in (tmp_path / 'bag').iterdir() if p.name != 'metadata.yaml')
    suffix = '.mcap' if storage == 'mcap' else '.db3'
    assert files == [f'bag_{k}{suffix}' for k in range(4)]
    for k in range(4):
        with BagReader(tmp_path / 'bag' / f'bag_{k}{suffix}') as part:
            assert part.message_count == 250
    np.testing.assert_array_equal(read_topic_arrays(tmp_path / 'bag', TOPIC)['step_index'],
                                  np.arange(1000))


def test_split_by_size_closes_files_at_the_size(tmp_path):
    split_size = 64 * 1024
    write_stream(tmp_path / 'bag', 3000, options=BagWriterOptions(
        split_size_bytes=split_size, flush_interval_s=0.001))
    files = sorted((p for p in (tmp_path / 'bag').glob('*.mcap')),
                   key=lambda p: int(p.stem.split('_')[-1]))
    assert len(files) >= 3
    one_message = len(serialized_load_state(0, 0))
    for file in files[:-1]:
        # A file closes at the first message at or past the size; the summary written
        # on close comes on top, so only the lower bound is exact.
        assert file.stat().st_size >= split_size
    np.testing.assert_array_equal(read_topic_arrays(tmp_path / 'bag', TOPIC)['step_index'],
                                  np.arange(3000))
    assert one_message < split_size


def test_writer_refuses_an_existing_path_and_leaves_it_alone(tmp_path):
    existing = tmp_path / 'bag'
    existing.mkdir()
    (existing / 'keep.txt').write_text('mine')
    with pytest.raises(SlungSimError, match='already exists; refusing to overwrite'):
        BagWriter(existing)
    assert [p.name for p in existing.iterdir()] == ['keep.txt']


@pytest.mark.parametrize('bad, match', [
    ('storage', 'storage'), ('compression', 'compression'),
    ('split_size_bytes', 'split_size_bytes'), ('split_duration_s', 'split_duration_s'),
    ('flush_interval_s', 'flush_interval_s')])
def test_writer_options_are_checked(bad, match):
    values = {'storage': 'rosbag1', 'compression': 'lz4', 'split_size_bytes': -1,
              'split_duration_s': math.nan, 'flush_interval_s': 0.0}
    with pytest.raises(SlungSimError, match=match):
        BagWriterOptions(**{bad: values[bad]})


def test_reader_errors_name_the_problem(tmp_path):
    with pytest.raises(SlungSimError, match='no such file or directory'):
        BagReader(tmp_path / 'missing')
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(os.urandom(4096))
    with pytest.raises(SlungSimError, match='corrupt or unreadable'):
        BagReader(garbage)
    write_stream(tmp_path / 'bag', 10)
    (tmp_path / 'bag' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [')
    with pytest.raises(SlungSimError, match=r'corrupt or unreadable.*slung-bag-recover'):
        BagReader(tmp_path / 'bag')
    # The storage file is intact, so recovery rebuilds the metadata from it.
    assert recover_bag(tmp_path / 'bag') == []
    np.testing.assert_array_equal(read_topic_arrays(tmp_path / 'bag', TOPIC)['step_index'],
                                  np.arange(10))
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(SlungSimError, match='not a bag'):
        BagReader(empty)
    write_stream(tmp_path / 'other', 10)
    with BagReader(tmp_path / 'other') as bag, \
            pytest.raises(SlungSimError, match=r"no topic \['/nope'\]"):
        list(bag.messages(['/nope']))


def test_reader_refuses_a_type_without_definition(tmp_path):
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/thing', 'other_pkg/msg/Thing', msgdef='', rihs01='RIHS01_' + '0' * 64)
        bag.write('/thing', 1, b'\x00\x01\x00\x00')
    with pytest.raises(SlungSimError, match="'other_pkg/msg/Thing': unknown to the typestore"):
        BagReader(tmp_path / 'bag')


# -- recovery after a SIGKILL -------------------------------------------------------------
def kill_writer_after_flush(bag_dir: Path, storage: str, compression: str, flushed: int,
                            unflushed: int) -> None:
    """Run kill_writer.py until it has written everything, then SIGKILL it."""
    process = subprocess.Popen(
        [sys.executable, str(HERE / 'kill_writer.py'), str(bag_dir), storage, compression,
         str(flushed), str(unflushed)], stdout=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline().strip() == f'flushed {flushed}'
        assert process.stdout.readline().strip() == 'waiting'
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
        process.stdout.close()


@pytest.mark.parametrize('storage, compression, unflushed', [
    ('mcap', 'none', 50), ('mcap', 'zstd', 50),
    # 20000 unflushed sqlite3 rows overflow SQLite's page cache into the file, so the
    # rollback of the hot journal is exercised.
    ('sqlite3', 'none', 50), ('sqlite3', 'zstd', 20000)])
def test_killed_writer_recovers_exactly_what_was_flushed(tmp_path, storage, compression,
                                                        unflushed):
    flushed = 400
    bag_dir = tmp_path / 'bag'
    kill_writer_after_flush(bag_dir, storage, compression, flushed, unflushed)
    with pytest.raises(SlungSimError, match=f'slung-bag-recover {bag_dir}'):
        BagReader(bag_dir)
    assert recover_cli.main([str(bag_dir)]) == 0
    arrays = read_topic_arrays(bag_dir, TOPIC)
    np.testing.assert_array_equal(arrays['step_index'], np.arange(flushed))
    assert recover_cli.main([str(bag_dir)]) == 0  # a second run finds it complete
    np.testing.assert_array_equal(read_topic_arrays(bag_dir, TOPIC)['step_index'],
                                  np.arange(flushed))


def test_killed_mcap_writer_past_a_chunk_keeps_every_complete_chunk(tmp_path):
    # 20000 messages pass rosbags' 1 MiB chunk size, so chunks close without a flush:
    # more than the flushed part survives, always as an unbroken prefix.
    flushed, unflushed = 400, 20000
    bag_dir = tmp_path / 'bag'
    kill_writer_after_flush(bag_dir, 'mcap', 'none', flushed, unflushed)
    (result,) = recover_bag(bag_dir)
    steps = read_topic_arrays(bag_dir, TOPIC)['step_index']
    assert flushed < steps.size < flushed + unflushed
    np.testing.assert_array_equal(steps, np.arange(steps.size))
    assert result.message_count == steps.size
    assert result.original.name.endswith('.mcap.killed') and result.original.exists()


def test_recover_cli_errors_are_one_line(tmp_path, capsys):
    assert recover_cli.main([str(tmp_path / 'missing')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and err.count('\n') == 1


# -- playback scheduling ------------------------------------------------------------------
def _raw(times_ns, topic='/a'):
    return [RawMessage(topic, LOAD_STATE, t, bytes([k % 256])) for k, t in enumerate(times_ns)]


@pytest.mark.parametrize('rate', [0.5, 1.0, 2.0, 10.0])
def test_schedule_scales_recorded_spacing_by_the_rate(rate):
    rng = np.random.default_rng(4)
    times = 7 * 10**9 + np.cumsum(rng.integers(1, 10**7, size=200))
    options = PlaybackOptions(rate=rate)
    schedule = list(schedule_pass(_raw(times), int(times[0]), options, pass_offset_s=3.0))
    offsets = np.array([s.wall_offset_s for s in schedule])
    np.testing.assert_allclose(offsets, 3.0 + (times - times[0]) * 1e-9 / rate, rtol=0,
                               atol=1e-12)
    assert [s.data for s in schedule] == [m.data for m in _raw(times)]
    assert [s.log_time_ns for s in schedule] == list(times)


def test_as_fast_as_possible_publishes_at_once_and_loops_back_to_back():
    options = PlaybackOptions(as_fast_as_possible=True, rate=3.0)
    schedule = list(schedule_pass(_raw([10, 20, 30]), 10, options, 1.5))
    assert [s.wall_offset_s for s in schedule] == [1.5, 1.5, 1.5]
    assert pass_duration_s((10, 31), options) == 0.0
    assert pass_duration_s((0, 4 * 10**9), PlaybackOptions(rate=2.0)) == 2.0


def _fields(message) -> dict:
    """Every field of a rosbags message, nested ones flattened, NaN made comparable."""
    values = {}
    for name in message.__dataclass_fields__:
        value = getattr(message, name)
        if hasattr(value, '__dataclass_fields__'):
            values.update({f'{name}.{k}': v for k, v in _fields(value).items()})
        else:
            values[name] = 'nan' if isinstance(value, float) and math.isnan(value) else value
    return values


@pytest.mark.parametrize('frame_id', ['', 'tunnel', 'a-thirteen-ch'])
@pytest.mark.parametrize('little_endian', [True, False])
def test_mark_playback_rewrites_only_the_source(frame_id, little_endian):
    store = project_typestore()
    assert SOURCE_PLAYBACK == store.types[LOAD_STATE].SOURCE_PLAYBACK
    original = load_state(7, 123_456_789)
    original.header.frame_id = frame_id
    data = bytes(store.serialize_cdr(original, LOAD_STATE, little_endian=little_endian))
    marked = store.deserialize_cdr(with_playback_source(data), LOAD_STATE)
    expected = _fields(original)
    assert expected['source'] != SOURCE_PLAYBACK
    expected['source'] = SOURCE_PLAYBACK
    assert _fields(marked) == expected


def test_mark_playback_in_the_schedule_touches_load_states_only():
    state = serialized_load_state(3, 10)
    messages = [RawMessage('/slung/load_state', LOAD_STATE, 10, state),
                RawMessage('/other', 'std_msgs/msg/String', 11, b'\x00\x01\x00\x00abc')]
    plain, marked = (list(schedule_pass(messages, 10, PlaybackOptions(mark_playback=mark)))
                     for mark in (False, True))
    assert [s.data for s in plain] == [m.data for m in messages]
    assert marked[0].data == with_playback_source(state) != state
    assert marked[1].data == messages[1].data


@pytest.mark.parametrize('data, match', [
    (b'\x00\x01\x00\x00', 'not a CDR LoadState'),
    (b'\x07\x07' + bytes(20), 'not a CDR LoadState'),
    (b'\x00\x01\x00\x00' + bytes(8) + (100).to_bytes(4, 'little') + bytes(4), 'overruns'),
])
def test_mark_playback_refuses_bytes_that_are_not_a_load_state(data, match):
    with pytest.raises(SlungSimError, match=match):
        with_playback_source(data)


def test_window_applies_offset_and_duration():
    start, end = 10 * 10**9, 20 * 10**9
    assert playback_window_ns(start, end, PlaybackOptions()) == (start, end)
    assert playback_window_ns(start, end, PlaybackOptions(start_offset_s=2.5)) == (
        start + 2_500_000_000, end)
    assert playback_window_ns(start, end, PlaybackOptions(start_offset_s=2.0,
                                                          duration_s=3.0)) == (
        start + 2 * 10**9, start + 5 * 10**9)
    assert playback_window_ns(start, end, PlaybackOptions(duration_s=30.0))[1] == end
    with pytest.raises(SlungSimError, match='beyond the bag'):
        playback_window_ns(start, end, PlaybackOptions(start_offset_s=10.0))


def test_topic_filter_and_remap():
    topics = {n: TopicInfo(n, LOAD_STATE, 1) for n in ('/a', '/b', '/c')}
    options = PlaybackOptions(topics=('/a', '/b'), remap={'/a': '/x'})
    assert sorted(played_topics(topics, options)) == ['/a', '/b']
    schedule = list(schedule_pass(_raw([1, 2], '/a') + _raw([3], '/b'), 1, options))
    assert [s.topic for s in schedule] == ['/x', '/x', '/b']
    with pytest.raises(SlungSimError, match=r"\['/z'\] are not in the bag"):
        played_topics(topics, PlaybackOptions(topics=('/z',)))
    with pytest.raises(SlungSimError, match='not among the played topics'):
        played_topics(topics, PlaybackOptions(topics=('/a',), remap={'/b': '/y'}))
    with pytest.raises(SlungSimError, match="would both be published on '/b'"):
        played_topics(topics, PlaybackOptions(remap={'/a': '/b'}))


@pytest.mark.parametrize('rules, match', [
    (['/a=/b'], 'not of the form'), (['/a:=/b', '/a:=/c'], 'remapped twice')])
def test_parse_remaps_rejects_bad_rules(rules, match):
    with pytest.raises(SlungSimError, match=match):
        parse_remaps(rules)
    assert parse_remaps(['/a:=/b', ' /c := /d ']) == {'/a': '/b', '/c': '/d'}


@pytest.mark.parametrize('bad', [{'rate': 0.0}, {'rate': math.inf}, {'start_offset_s': -1.0},
                                 {'duration_s': math.nan}, {'remap': {'a': '/b'}}])
def test_playback_options_are_checked(bad):
    with pytest.raises(SlungSimError):
        PlaybackOptions(**bad)


# -- compare ------------------------------------------------------------------------------
@pytest.mark.parametrize('lag_s', [-0.037, 0.0, 0.0213, 0.120])
@pytest.mark.parametrize('gain', [0.8, 1.0, 1.3])
def test_compare_recovers_lag_gain_frequency_and_phase(lag_s, gain):
    omega = 4.51  # the paper's simulated small-angle frequency [rad/s]
    rng = np.random.default_rng(11)
    t_a = np.arange(0.0, 20.0, 0.002)  # a 500 Hz encoder
    t_b = 0.3 + np.cumsum(rng.uniform(0.025, 0.041, size=600))  # a jittery ~30 fps video
    a = Trace(t_a, 0.2 * np.sin(omega * t_a), 'encoder')
    b_value = gain * 0.2 * np.sin(omega * (t_b - lag_s))
    b_value[::37] = np.nan  # lost tracks
    result = compare_traces(a, Trace(t_b, b_value, 'vision'), max_lag_s=0.5)
    # Linear interpolation of a 33 ms-sampled sine at 4.5 rad/s errs by up to
    # (omega dt)^2 / 8 of the amplitude: 0.3 %; the lag is found far more closely.
    assert result.lag_s == pytest.approx(lag_s, abs=1e-3)
    assert result.amplitude_ratio == pytest.approx(gain, rel=5e-3)
    assert result.frequency_a_rad_s == pytest.approx(omega, rel=1e-3)
    assert result.frequency_b_rad_s == pytest.approx(omega, rel=1e-2)
    assert result.phase_lag_rad == pytest.approx(result.frequency_a_rad_s * result.lag_s,
                                                 rel=1e-12)
    # After alignment b - a = (gain - 1) a: RMS (gain - 1) 0.2 / sqrt(2), plus the RMS
    # of linear interpolation over steps h, omega^2 A sqrt(<h^4>) / (2 sqrt(60)) with
    # <.> the time-weighted mean, plus what the lag tolerance allows, omega A 1 ms / sqrt 2.
    steps = np.diff(t_b[np.isfinite(b_value)])
    interpolation_rms = (omega ** 2 * gain * 0.2 * math.sqrt(np.sum(steps ** 5) / np.sum(steps))
                         / (2.0 * math.sqrt(60.0)))
    lag_rms = omega * 0.2 * 1e-3 / math.sqrt(2.0)
    assert result.rms_error == pytest.approx(abs(gain - 1.0) * 0.2 / math.sqrt(2.0),
                                             abs=interpolation_rms + lag_rms)
    # The maximum adds the interpolation error at a peak, (omega dt)^2 / 8 of b's
    # amplitude for the longest step (a lost track doubles one), and what the lag
    # tolerance allows, omega 1 ms.
    longest_step_s = np.max(steps)
    budget = 0.2 * (gain * (omega * longest_step_s) ** 2 / 8.0 + omega * 1e-3)
    assert result.max_error == pytest.approx(abs(gain - 1.0) * 0.2, abs=budget)
    assert result.time_s[0] >= max(t_a[0], t_b[0] - lag_s) - 1e-12


def test_compare_uses_the_project_frequency_estimator():
    # One estimator in the project: compare must call physics.analysis's.
    from slung_sim.physics import analysis
    t = np.arange(0.0, 10.0, 0.01)
    x = np.sin(3.0 * t)
    result = compare_traces(Trace(t, x, 'a'), Trace(t, x, 'b'))
    # The same estimator on the same samples (the resampled grid may differ from t by
    # rounding only).
    assert result.frequency_a_rad_s == pytest.approx(analysis.dominant_frequency_rad_s(t, x),
                                                     rel=1e-9)
    assert result.lag_s == 0.0 and result.rms_error == 0.0 and result.max_error == 0.0


@pytest.mark.parametrize('time_s, value, match', [
    (np.arange(5.0), np.arange(5.0), 'at least'),
    (np.array([0, 1, 1, 2, 3, 4, 5, 6, 7, 8.0]), np.arange(10.0), 'increase strictly'),
    (np.arange(10.0), np.arange(9.0), 'shape'),
    (np.r_[np.arange(9.0), np.nan], np.arange(10.0), 'not finite')])
def test_compare_rejects_bad_traces(time_s, value, match):
    good = Trace(np.arange(100.0), np.sin(np.arange(100.0)), 'good')
    with pytest.raises(SlungSimError, match=match):
        compare_traces(good, Trace(time_s, value, 'bad'))


def test_compare_cli_writes_the_overlay(tmp_path, capsys):
    write_stream(tmp_path / 'a', 3000)
    write_stream(tmp_path / 'b', 3000, start_ns=5 * 10**9 + 40_000_000)
    png = tmp_path / 'overlay.png'
    code = compare_cli.main([str(tmp_path / 'a'), str(tmp_path / 'b'), '--output', str(png),
                             '--json'])
    assert code == 0, capsys.readouterr().err
    import json
    report = json.loads(capsys.readouterr().out)
    assert report['lag_s'] == pytest.approx(0.040, abs=1e-6)
    assert report['rms_error'] == pytest.approx(0.0, abs=1e-9)
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_compare_cli_errors_are_one_line(tmp_path, capsys):
    write_stream(tmp_path / 'a', 100)
    assert compare_cli.main([str(tmp_path / 'a')]) == 2
    assert capsys.readouterr().err.startswith('error: a and b are the same trace')
    assert compare_cli.main([str(tmp_path / 'a'), str(tmp_path / 'missing')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: bag') and err.count('\n') == 1
    assert compare_cli.main([str(tmp_path / 'a'), '--field-b', 'nope']) == 2
    assert "field 'nope'" in capsys.readouterr().err
