"""Issue 25, items 6, 12 and the main job's summary: a run knows its graph.

- item 12: a rejected flag leaves no empty run folder;
- item 6: ``kill -9`` of the main job takes its nodes with it (PR_SET_PDEATHSIG), and a
  node whose stop hangs is ended by its watchdog; what outlives a graph anyway is
  killed by the harness, never met by the next test;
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
from pathlib import Path

import pytest
from ros_harness import process_alive as alive

from slung_sim.ros_common.processes import die_with_parent
from slung_sim.tools.closed_loop.summary import RunReport, bag_problems, print_summary


@pytest.mark.parametrize('flags, message', [
    (['--duration-s', '-5'], 'duration_s'),
    (['--preset', 'nosuch'], "preset 'nosuch' not found"),
    (['--yaw', 'free', '--airload-map', 'no_such_map.csv'], 'no_such_map.csv'),
])
def test_a_rejected_flag_leaves_no_run_folder(tmp_path, flags, message):
    pytest.importorskip('rclpy')
    out = tmp_path / 'out'
    done = subprocess.run([sys.executable, '-m', 'slung_sim.tools.closed_loop.run', *flags,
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
    from slung_sim.ros_common.runner import STOP_DEADLINE_S

    job.popen.send_signal(signal.SIGKILL)
    job.popen.wait(timeout=30)
    # A node's stop ends within runner.STOP_DEADLINE_S, or its watchdog ends it.
    deadline = time.monotonic() + STOP_DEADLINE_S + 30.0
    while [pid for pid in pids.values() if alive(pid)] and time.monotonic() < deadline:
        time.sleep(0.1)
    orphans = [name for name, pid in pids.items() if alive(pid)]
    logs = {path.stem: path.read_text(errors='replace')
            for path in tmp_path.glob('closed_loop_*/logs/*.log')}
    if orphans:
        # Their faulthandler (the events executor enables it) writes every thread's
        # stack to the log on SIGABRT: the failure shows where they hung.
        for name in orphans:
            os.kill(pids[name], signal.SIGABRT)
        time.sleep(2.0)
        logs = {path.stem: path.read_text(errors='replace')
                for path in tmp_path.glob('closed_loop_*/logs/*.log')}
    assert not orphans, f'orphans: {orphans}; their logs:\n' + '\n'.join(
        f'--- {name}\n{logs.get(name, "(no log)")[-6000:]}' for name in orphans)
    watchdog = [name for name, text in logs.items() if 'Timeout (' in text]
    if watchdog:
        # Not a failure of this test (no node kept running), but a hang at the stop
        # that only the watchdog ended: shown with -s, and in the nodes' logs.
        print(f'the stop watchdog ended: {watchdog}')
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


HUNG_STOP_NODE = str(Path(__file__).with_name('hung_stop_node.py'))


@pytest.mark.ros
def test_a_stop_that_hangs_is_ended_by_the_watchdog_with_every_stack(ros_graph):
    """A node whose teardown hangs (here ``finish_on_stop`` sleeps for ten minutes)
    still exits: the stop's watchdog (runner.STOP_DEADLINE_S, 2 s here) writes every
    thread's stack to the log, naming where it hung, and exits with status 1."""
    node = ros_graph.start_argv([sys.executable, HUNG_STOP_NODE, '2.0'], 'hung_stop_node')
    node.wait_for_output('spinning', timeout_s=60)
    started = time.monotonic()
    node.send_signal(signal.SIGTERM)
    code = node.wait_for_exit(timeout_s=30)
    took_s = time.monotonic() - started
    output = node.output()
    assert code == 1, output
    assert 'finishing, for ten minutes' in output
    assert 'Timeout (0:00:02)!' in output and 'in finish_on_stop' in output, output
    assert 2.0 <= took_s < 20.0, took_s


@pytest.mark.ros
def test_the_harness_kills_what_outlived_a_graph(ros_graph):
    """A grandchild in a session of its own (a node whose main job died without taking
    it along) carries the graph's marker: the harness' teardown asks it to stop, and
    kills and names it when it does not (this one ignores SIGTERM), so that the next
    test's graph never meets it."""
    from ros_harness import GRAPH_VARIABLE, SURVIVORS, kill_survivors

    script = ('import subprocess, sys, time; child = subprocess.Popen([sys.executable, '
              '"-c", "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); '
              'print(flush=True); time.sleep(600)"], start_new_session=True, '
              'stdout=subprocess.PIPE); child.stdout.readline(); print(child.pid, flush=True)')
    parent = ros_graph.start_argv([sys.executable, '-c', script], 'parent')
    parent.wait_for_exit(timeout_s=30)
    grandchild = int(parent.output().split()[0])
    assert alive(grandchild)
    killed = kill_survivors(ros_graph.env[GRAPH_VARIABLE], grace_s=0.5)
    try:
        assert killed == [f'{Path(sys.executable).name} (pid {grandchild})'], killed
        deadline = time.monotonic() + 10.0
        while alive(grandchild):
            assert time.monotonic() < deadline, 'the survivor is still alive'
            time.sleep(0.05)
    finally:
        for name in killed:
            SURVIVORS.remove(name)
