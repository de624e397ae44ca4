"""The main job, ``slung-closed-loop``, as a user runs it: a process that starts the
graph, reports the alert and a summary, and leaves nothing behind."""
from __future__ import annotations

import re
import signal
from pathlib import Path

import pytest
from ros_harness import process_alive as alive

pytestmark = pytest.mark.ros


def started_pids(output: str) -> dict[str, int]:
    return {name: int(pid) for name, pid in re.findall(r'started (\w+) \(pid (\d+)\)', output)}


@pytest.mark.slow
def test_main_job_reports_the_case4_alert_and_exits_cleanly(ros_graph, tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '12',
                          '--out-dir', str(tmp_path))
    assert job.wait_for_exit(240) == 0, job.output()
    output = job.output()
    assert 'Traceback' not in output
    pids = started_pids(output)
    assert {'simulator', 'wall_aero', 'monitor'} <= set(pids), output
    assert not [name for name, pid in pids.items() if alive(pid)], 'children left running'
    alert = re.search(r'ALERT t=([0-9.]+) s \(sim time\): GROWING', output)
    assert alert, output
    assert 0.0 < float(alert.group(1)) < 12.0
    for line in ('run:        finished at t=12.000 s', 'frequency:', 'growth:', 'alert:'):
        assert line in output, output
    frequency = float(re.search(r'frequency:\s+([0-9.]+) rad/s', output).group(1))
    assert 4.0 < frequency < 4.6, 'the 42-inch preset swings near 4.5 rad/s at 30 deg'
    if 'recorder' in pids:
        bag = Path(re.search(r'bag:\s+(\S+)', output).group(1))
        assert (bag / 'metadata.yaml').is_file()
        plot = Path(re.search(r'plot:\s+(\S+)', output).group(1))
        assert plot == bag.parent / 'run.png' and plot.read_bytes()[:4] == b'\x89PNG'


@pytest.mark.slow
def test_no_plot_draws_none(ros_graph, tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '1',
                          '--out-dir', str(tmp_path), '--no-plot')
    assert job.wait_for_exit(240) == 0, job.output()
    assert 'plot:' not in job.output()
    assert not list(tmp_path.glob('closed_loop_*/run.png'))
    assert list(tmp_path.glob('closed_loop_*/bag/metadata.yaml')), job.output()


def test_a_failed_start_is_one_error_line_and_status_2(ros_graph, tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--preset', 'no_such_preset',
                          '--out-dir', str(tmp_path))
    assert job.wait_for_exit(60) == 2, job.output()
    errors = [line for line in job.output().splitlines() if line.startswith('error:')]
    assert len(errors) == 1 and "preset 'no_such_preset' not found" in errors[0]
    assert 'Traceback' not in job.output()


def test_main_job_tears_everything_down_on_ctrl_c(ros_graph, tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '50',
                          '--out-dir', str(tmp_path), '--no-record')
    job.wait_for_output(r'running: simulator', timeout_s=120)
    job.send_signal(signal.SIGINT)
    assert job.wait_for_exit(60) == 130, job.output()
    output = job.output()
    assert 'interrupted: every process stopped' in output and 'Traceback' not in output
    pids = started_pids(output)
    assert len(pids) == 3
    assert not [name for name, pid in pids.items() if alive(pid)]


def test_main_job_with_free_yaw_reports_the_yaw_monitors_alert_as_offline(
        ros_graph, tmp_path: Path) -> None:
    """``--yaw free``: the case file carries the yaw, a second monitor judges it, and its
    alert comes at the time the offline detector gives on the offline coupled run."""
    import math

    from slung_sim.monitor.divergence import STATE_DIVERGED
    from slung_sim.monitor.watched_angle import WatchedAngle, detect_angle_over_trace
    from slung_sim.physics.presets import load_preset
    from slung_sim.physics.yaw.dynamics import Scheme, YawConfig, simulate_coupled

    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--yaw', 'free', '--case', '2',
                          '--duration-s', '3', '--out-dir', str(tmp_path))
    assert job.wait_for_exit(240) == 0, job.output()
    output = job.output()
    assert 'Traceback' not in output
    assert {'simulator', 'wall_aero', 'monitor', 'yaw_monitor'} <= set(started_pids(output))
    case_file = next(tmp_path.glob('closed_loop_*/case2.yaml')).read_text()
    assert "yaw_mode: 'free'" in case_file and "forcing: 'none'" in case_file
    config = load_preset('conex_42in').replace(wall_model='images', forcing='none',
                                               duration_s=3.0)
    offline = simulate_coupled(config, YawConfig(initial_yaw_rad=math.radians(5.0)),
                               Scheme.HELD)
    trace = detect_angle_over_trace(offline.time_s, offline.yaw_angle_rad, WatchedAngle.YAW)
    expected = next(v for v in trace.transitions if v.state == STATE_DIVERGED)
    alert = re.search(r'YAW ALERT t=([0-9.]+) s \(sim time\): DIVERGED', output)
    assert alert, output
    assert float(alert.group(1)) == pytest.approx(expected.time_s, abs=5e-4)
    assert re.search(r'yaw alert:  DIVERGED at t=', output), output
    assert 'yaw:        DIVERGED' in output


def test_yaw_options_without_free_yaw_are_one_error_line(ros_graph, tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--sling-yaw-stiffness', '0.1',
                          '--out-dir', str(tmp_path))
    assert job.wait_for_exit(60) == 2, job.output()
    errors = [line for line in job.output().splitlines() if 'error:' in line]
    assert len(errors) == 1 and '--sling-yaw-stiffness need --yaw free' in errors[0], \
        job.output()


def test_four_leg_without_free_yaw_is_one_error_line(ros_graph, tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--four-leg', '0.02,0.05,0.25',
                          '--out-dir', str(tmp_path))
    assert job.wait_for_exit(60) == 2, job.output()
    errors = [line for line in job.output().splitlines() if 'error:' in line]
    assert len(errors) == 1 and '--four-leg need --yaw free' in errors[0], job.output()
