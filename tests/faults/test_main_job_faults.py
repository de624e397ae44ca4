"""Issue 25, items 6, 12 and the main job's summary: a run knows its graph.

- item 12: a rejected flag leaves no empty run folder;
- item 6: ``kill -9`` of the main job takes its nodes with it (PR_SET_PDEATHSIG);
- the summary says "bag incomplete" when the recorder reported an error or gaps, and
  names statuses of another run (another run id) seen on the domain.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from ros_harness import process_alive as alive

from slung_sim.ros_common.processes import die_with_parent
from slung_sim.tools.closed_loop_summary import RunReport, bag_problems, print_summary


@pytest.mark.parametrize('flags, message', [
    (['--duration-s', '-5'], 'duration_s'),
    (['--preset', 'nosuch'], "preset 'nosuch' not found"),
    (['--yaw', 'free', '--airload-map', 'no_such_map.csv'], 'no_such_map.csv'),
])
def test_a_rejected_flag_leaves_no_run_folder(tmp_path, flags, message):
    pytest.importorskip('rclpy')
    out = tmp_path / 'out'
    done = subprocess.run([sys.executable, '-m', 'slung_sim.tools.closed_loop', *flags,
                           '--out-dir', str(out)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith('error:')]
    assert len(errors) == 1 and message in errors[0], done.stderr
    assert not out.exists() or not list(out.iterdir()), list(out.iterdir())


def test_a_child_started_with_die_with_parent_dies_with_a_killed_parent(tmp_path):
    # A parent (killed by SIGKILL) whose child would otherwise sleep on as an orphan.
    script = ('import subprocess, sys, time; from slung_sim.ros_common.processes import '
              'die_with_parent; child = subprocess.Popen([sys.executable, "-c", '
              '"import time; time.sleep(600)"], preexec_fn=die_with_parent(), '
              'start_new_session=True); print(child.pid, flush=True); time.sleep(600)')
    parent = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE,
                              text=True, env=os.environ)
    child_pid = int(parent.stdout.readline())
    assert alive(child_pid)
    parent.send_signal(signal.SIGKILL)
    parent.wait(timeout=30)
    parent.stdout.close()
    deadline = time.monotonic() + 30.0
    while alive(child_pid):
        if time.monotonic() > deadline:
            os.kill(child_pid, signal.SIGKILL)
            pytest.fail('the child outlived its killed parent')
        time.sleep(0.05)
    assert callable(die_with_parent())


@pytest.mark.ros
def test_kill_9_of_the_main_job_leaves_no_node_running(ros_graph, tmp_path):
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '50',
                          '--out-dir', str(tmp_path), '--no-record')
    job.wait_for_output(r'running: simulator', timeout_s=180)
    pids = {name: int(pid) for name, pid in
            re.findall(r'started (\w+) \(pid (\d+)\)', job.output())}
    assert {'simulator', 'wall_aero', 'monitor'} <= set(pids)
    job.popen.send_signal(signal.SIGKILL)
    job.popen.wait(timeout=30)
    deadline = time.monotonic() + 60.0
    while [pid for pid in pids.values() if alive(pid)]:
        assert time.monotonic() < deadline, \
            f'orphans: {[name for name, pid in pids.items() if alive(pid)]}'
        time.sleep(0.1)
    assert re.search(r'run id: [0-9a-f]{12}', job.output())


def test_the_summary_says_bag_incomplete_from_the_recorders_status(tmp_path):
    complete = {'messages /slung/load_state': '3001', 'first step_index /slung/load_state':
                '0', 'gaps /slung/load_state': '0', 'missing /slung/load_state': '0',
                'reversals /slung/load_state': '0'}
    assert bag_problems(complete) == []
    failed = {**complete, 'error': 'recording stopped: cannot write to bag: No space left'}
    assert bag_problems(failed) == ['recording stopped: cannot write to bag: No space left']
    mixed = {**complete, 'first step_index /slung/load_state': '33',
             'gaps /slung/wall_force': '1', 'missing /slung/wall_force': '25',
             'reversals /slung/load_state': '53'}
    assert sorted(bag_problems(mixed)) == [
        '/slung/load_state starts at step 33',
        '/slung/load_state step_index went back 53 times (a second source)',
        '/slung/wall_force misses 25 messages in 1 gaps']
    lines: list[str] = []
    report = RunReport(recorder=failed, bag_path=tmp_path / 'bag', run_id='a' * 12,
                       other_runs={'simulator: loop': 'b' * 12})
    print_summary(report, lines.append)
    (bag_line,) = [line for line in lines if 'bag:' in line]
    assert '(bag incomplete: recording stopped' in bag_line
    assert any(f'simulator: loop (run id {"b" * 12})' in line for line in lines)


@pytest.mark.ros
def test_statuses_of_another_run_are_reported_and_never_taken_for_this_runs(ros_graph,
                                                                            tmp_path):
    # Items 6 and 7: an orphan's (or a second graph's) simulator on the same domain.
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from slung_sim.ros_common import qos

    other = 'f' * 12
    publisher = ros_graph.probe.node.create_publisher(DiagnosticArray, '/diagnostics',
                                                      qos.STATUS_QOS)
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '2',
                          '--out-dir', str(tmp_path), '--no-record', '--no-plot')
    foreign = DiagnosticArray()
    # Says the run has ended: taken for this run's simulator, it would end the wait.
    foreign.status = [DiagnosticStatus(name='simulator: loop', message='finished', values=[
        KeyValue(key='run_state', value='finished'), KeyValue(key='run_id', value=other)])]
    deadline = time.monotonic() + 240.0
    while job.is_running():
        assert time.monotonic() < deadline, job.output()
        publisher.publish(foreign)
        ros_graph.probe.spin_for(0.1)
    output = job.output()
    assert job.wait_for_exit(10) == 0, output
    assert f"'simulator: loop' of another run (run id {other})" in output, output
    assert 'run:        finished at t=2.000 s' in output, output
    assert f'other runs: simulator: loop (run id {other})' in output, output
