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
