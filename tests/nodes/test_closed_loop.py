"""The main job, ``slung-closed-loop``, as a user runs it: a process that starts the
graph, reports the alert and a summary, and leaves nothing behind."""
from __future__ import annotations

import re
import signal
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros


def started_pids(output: str) -> dict[str, int]:
    return {name: int(pid) for name, pid in re.findall(r'started (\w+) \(pid (\d+)\)', output)}


def alive(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().split(')')[-1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != 'Z'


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
