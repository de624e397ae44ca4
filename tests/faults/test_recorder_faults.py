"""Issue 25, items 1, 7-11: the recorder at a tunnel night's faults, as real processes.

- item 11: a recorder refused for a misspelt parameter leaves no folder behind;
- item 1: while it records, recovery refuses its bag (the lock file);
- item 10: a full disk (a file-size limit on the recorder's process: every write past
  it fails with an OSError as ENOSPC does) stops it with one ERROR line, an ERROR on
  /diagnostics and status 1, and recovery then makes the flushed part readable;
- items 7-9: a late start, gaps and a second source on /slung/load_state are logged,
  counted on its status and named at the stop ("bag incomplete").
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from slung_sim.bag.lock import LOCK_FILE
from slung_sim.bag.reader import read_topic_arrays
from slung_sim.ros_common.processes import find_executable
from slung_sim.ros_common.qos import STATUS_QOS
from slung_sim.tools import recover_cli

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
STREAM_PUBLISHER = str(HERE.parent / 'bag' / 'stream_publisher.py')
INDEX_PUBLISHER = str(HERE / 'index_publisher.py')

#: Runs the recorder with a file-size limit (a "full disk") and SIGXFSZ ignored, so a
#: write past the limit fails with EFBIG instead of killing the process.
LIMITED = ('import os, resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); '
           'resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), '
           'resource.RLIM_INFINITY)); os.execv(sys.argv[2], sys.argv[2:])')


def test_a_misspelt_parameter_leaves_no_bag_folder(ros_graph, tmp_path):
    output = tmp_path / 'run1'
    recorder = ros_graph.start('slung_sim', 'recorder',
                               parameters={'output': str(output), 'stoarge': 'sqlite3'})
    assert recorder.wait_for_exit(timeout_s=60) == 2
    assert "unknown parameter 'stoarge'" in recorder.output()
    assert not output.exists()   # item 11: the corrected command is not refused
    corrected = ros_graph.start('slung_sim', 'recorder',
                                parameters={'output': str(output), 'storage': 'sqlite3'})
    corrected.wait_for_output('recording to ', timeout_s=60)
    # Item 1: while it records, recovery refuses the bag, one line, and touches nothing.
    assert (output / LOCK_FILE).read_text().split()[0] == str(corrected.pid)
    assert recover_cli.main([str(output)]) == 2
    assert corrected.stop() == 0
    assert not (output / LOCK_FILE).exists()


def test_a_full_disk_stops_the_recorder_with_an_error_everyone_sees(ros_graph, tmp_path):
    bag = tmp_path / 'full'
    statuses = ros_graph.probe.subscribe('/diagnostics', DiagnosticArray, STATUS_QOS)
    argv = [sys.executable, '-c', LIMITED, '300000',
            str(find_executable('slung_sim', 'recorder')), '--ros-args',
            '-p', f'output:={bag}', '-p', 'flush_interval_s:=0.1']
    recorder = ros_graph.start_argv(argv, 'recorder')
    recorder.wait_for_output('recording to ', timeout_s=60)
    # The error status must reach the probe: matched before the disk can fill (about a
    # second into the stream).
    ros_graph.probe.wait_for_match('/diagnostics')
    publisher = ros_graph.start_argv([sys.executable, STREAM_PUBLISHER, 'stream',
                                      '--rate-hz', '1000', '--count', '20000'], 'publisher')
    status = recorder.wait_for_exit(timeout_s=120)
    output = recorder.output()
    assert status == 1, output
    assert 'Traceback' not in output, output
    errors = [line for line in output.splitlines() if 'recording stopped' in line]
    assert len(errors) == 1 and f'slung-bag-recover {bag}' in errors[0], output
    ros_graph.probe.wait_for_messages(
        '/diagnostics', predicate=lambda array: any(
            s.name == 'recorder: bag' and s.level == DiagnosticStatus.ERROR
            for s in array.status), timeout_s=30)
    assert statuses
    publisher.stop()
    # Recovery (with space again) makes what was flushed readable, in order from 0.
    done = subprocess.run([str(find_executable('slung_sim', 'slung-bag-recover')), str(bag)],
                          capture_output=True, text=True, env=ros_graph.env, timeout=120)
    assert done.returncode == 0, done.stderr
    steps = read_topic_arrays(bag, '/slung/load_state')['step_index']
    assert 0 < steps.size < 20000
    np.testing.assert_array_equal(steps, np.arange(steps.size))
    assert not [p for p in bag.rglob('*') if p.is_file() and p.stat().st_size == 0]


def test_a_late_start_gaps_and_a_second_source_are_reported(ros_graph, tmp_path):
    bag = tmp_path / 'mixed'
    recorder = ros_graph.start('slung_sim', 'recorder',
                               parameters={'output': str(bag), 'status_period_s': 0.1})
    recorder.wait_for_output('recording to ', timeout_s=60)
    status = ros_graph.probe.subscribe('/recorder/diagnostics', DiagnosticArray, STATUS_QOS)
    # Starts at 33 (item 8) and publishes nothing for 41-44 (a skip of its own: DDS's
    # sequence numbers run on, nothing is lost). A second writer, as a restarted source
    # would be, goes on at 55: 51-54 were never received from anyone (item 9, a gap).
    # Then it starts again at 0 (items 6, 7).
    first = ros_graph.start_argv([sys.executable, INDEX_PUBLISHER, '33-40,45-50'],
                                 'publisher')
    first.wait_for_output('published 14', timeout_s=60)
    second = ros_graph.start_argv([sys.executable, INDEX_PUBLISHER, '55-60,0-9'],
                                  'publisher')
    second.wait_for_output('published 16', timeout_s=60)

    def counted(array) -> bool:
        values = {v.key: v.value for s in array.status for v in s.values}
        return values.get('messages /slung/load_state') == '30'

    arrays = ros_graph.probe.wait_for_messages('/recorder/diagnostics', predicate=counted,
                                               timeout_s=60)
    (last,) = arrays[-1].status
    values = {v.key: v.value for v in last.values}
    assert last.level == DiagnosticStatus.WARN
    assert values['first step_index /slung/load_state'] == '33'
    assert values['gaps /slung/load_state'] == '1'
    assert values['missing /slung/load_state'] == '4'
    assert values['skipped by the source /slung/load_state'] == '4'
    assert values['reversals /slung/load_state'] == '1'
    assert status
    assert recorder.stop() == 0
    output = recorder.output()
    assert 'misses the start of the run (first step_index 33;' in output
    assert 'its source published nothing for step_index 41..44' in output
    assert 'gap in step_index before 55' in output
    assert 'step_index went back to 0: a second source' in output
    closing = [line for line in output.splitlines() if 'closed bag' in line]
    assert len(closing) == 1 and 'bag incomplete: /slung/load_state misses the start' \
        in closing[0], output


def test_two_publishers_on_the_state_topic_are_named(ros_graph, tmp_path):
    recorder = ros_graph.start('slung_sim', 'recorder',
                               parameters={'output': str(tmp_path / 'two'),
                                           'discovery_period_s': 0.1})
    recorder.wait_for_output('recording to ', timeout_s=60)
    for _ in range(2):
        ros_graph.start_argv([sys.executable, INDEX_PUBLISHER, '0-3'], 'publisher')
    recorder.wait_for_output(r'/slung/load_state has 2 publishers \(.*index_publisher',
                             timeout_s=180)   # two rclpy processes starting, under load
    assert recorder.stop() == 0


def test_the_monitor_flags_two_sources_taking_turns(ros_graph):
    # Item 7: an orphaned simulator at step 3000 and a new one from 0 on one topic.
    steps = ','.join(f'{3000 + k},{k}' for k in range(200))
    monitor = ros_graph.start('slung_sim', 'monitor')
    monitor.wait_for_output('monitoring LoadState', timeout_s=60)
    statuses = ros_graph.probe.subscribe('/diagnostics', DiagnosticArray, STATUS_QOS)
    ros_graph.start_argv([sys.executable, INDEX_PUBLISHER, steps], 'publisher')
    monitor.wait_for_output(r'/slung/load_state: two sources take turns on this topic',
                            timeout_s=60)

    def flagged(array) -> bool:
        return any(s.name.startswith('monitor') and s.level == DiagnosticStatus.WARN
                   and 'two sources take turns' in s.message for s in array.status)

    ros_graph.probe.wait_for_messages('/diagnostics', predicate=flagged, timeout_s=60)
    assert statuses
    assert monitor.output().count('two sources take turns') == 1
