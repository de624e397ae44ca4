"""Issue 25, items 13 and 14: Ctrl-C at any instant of a node's start-up, and the vision
node stopped early.

- item 13: a SIGINT or SIGTERM while the node's module is still being imported (rclpy,
  numpy, scipy: a second or more) printed a 40-line KeyboardInterrupt traceback and
  exited 130; now every node's console script (``ros_common.launch``) handles both
  from its first line. The signal is sent as soon as the process has its handler (its
  SigCgt in /proc shows SIGTERM caught, which plain Python never does), then after a
  few delays inside the import; the outcome must be 0 without traceback at every one.
- item 14: stopped with Ctrl-C, the vision node called its video truncated ("48 frames
  decoded of 121"), and printed "inf frames/s" when stopped before the first frame.
"""
from __future__ import annotations

import importlib
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from vision.vision_helpers import pendulum_trace, small_geometry

from slung_vision.render.planar import render_video

pytestmark = pytest.mark.ros
HERE = Path(__file__).resolve().parent


def catches_sigterm(pid: int) -> bool:
    """Whether the process has a handler for SIGTERM (Python alone has none)."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False
    caught = int(next(line for line in status.splitlines()
                      if line.startswith('SigCgt:')).split()[1], 16)
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def wait_for_handler(process, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not catches_sigterm(process.pid):
        assert process.is_running(), process.output()
        assert time.monotonic() < deadline, 'no SIGTERM handler was installed'
        time.sleep(0.002)


LAUNCH = ('import sys; sys.path.insert(0, sys.argv[1]); '
          'from slung_sim.ros_common.launch import run_module_main; '
          'run_module_main("slow_import_node")')


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_the_node_modules_import_exits_0_without_traceback(tmp_path, sig):
    # Deterministic: the signal lands while the module is being imported.
    process = subprocess.Popen([sys.executable, '-c', LAUNCH, str(HERE)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert process.stdout.readline().strip() == 'importing'
        process.send_signal(sig)
        output = process.communicate(timeout=30)[0]
    finally:
        process.kill()
    assert process.returncode == 0, output
    assert 'Traceback' not in output and 'KeyboardInterrupt' not in output, output


@pytest.mark.parametrize('package, executable', [
    ('slung_sim', name) for name in ('simulator', 'wall_aero', 'monitor', 'recorder',
                                     'player', 'encoder', 'live_view')] + [
    ('slung_vision', 'vision')])
def test_every_node_console_script_goes_through_the_launcher(package, executable):
    from importlib.metadata import distribution

    (entry,) = [e for e in distribution(package.replace('_', '-')).entry_points
                if e.group == 'console_scripts' and e.name == executable]
    assert entry.value == f'slung_sim.ros_common.launch:{executable}'
    module, _, attribute = entry.value.partition(':')
    assert callable(getattr(importlib.import_module(module), attribute))


@pytest.mark.parametrize('name', ['simulator', 'recorder'])
@pytest.mark.parametrize('sig, delay_s', [(signal.SIGINT, 0.0), (signal.SIGINT, 0.2),
                                          (signal.SIGTERM, 0.05)])
def test_a_signal_during_start_up_exits_0_without_traceback(ros_graph, tmp_path, name, sig,
                                                           delay_s):
    parameters = {'output': str(tmp_path / 'bag')} if name == 'recorder' else {}
    process = ros_graph.start('slung_sim', name, parameters=parameters)
    wait_for_handler(process)
    time.sleep(delay_s)
    process.popen.send_signal(sig)
    assert process.wait_for_exit(60) == 0, process.output()
    assert 'Traceback' not in process.output() and 'KeyboardInterrupt' not in process.output()


@pytest.fixture(scope='module')
def short_video(tmp_path_factory):
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 30.0, dt_s=1.0 / 30.0)
    geometry = small_geometry(amplitude)
    path = tmp_path_factory.mktemp('stop') / 'short.mkv'
    render_video(path, t, theta, geometry)
    return path, geometry


def start_vision(ros_graph, video, geometry, **parameters):
    return ros_graph.start('slung_vision', 'vision', parameters={
        'video_path': str(video), 'pivot_u_px': geometry.pivot_u_px,
        'pivot_v_px': geometry.pivot_v_px, 'calibrate_pivot': False, **parameters})


def test_the_vision_node_stopped_before_its_first_frame_gives_no_rate(ros_graph, short_video):
    video, geometry = short_video
    # Waits for 5 readers that never come: stopped before the first frame.
    from diagnostic_msgs.msg import DiagnosticArray

    from slung_sim.ros_common import qos

    ros_graph.probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    vision = start_vision(ros_graph, video, geometry, wait_for_subscribers=5)
    # Its periodic status says it is spinning (constructed, waiting for its readers).
    ros_graph.probe.wait_for_messages('/diagnostics', timeout_s=120, predicate=lambda a: any(
        s.name.startswith('vision') for s in a.status))
    vision.send_signal(signal.SIGINT)
    assert vision.wait_for_exit(60) == 0, vision.output()
    output = vision.output()
    assert 'stopped: 0 frames, 0 lost, before the first frame' in output, output
    assert 'inf' not in output and 'truncated' not in output, output


def test_the_vision_node_stopped_mid_video_does_not_call_it_truncated(ros_graph, short_video):
    video, geometry = short_video
    vision = start_vision(ros_graph, video, geometry, realtime=True)
    vision.wait_for_output(r'first frame after', timeout_s=60)
    vision.send_signal(signal.SIGINT)
    assert vision.wait_for_exit(60) == 0, vision.output()
    output = vision.output()
    assert 'stopped: ' in output and 'truncated' not in output, output


DROPPED_INTERRUPT = '''
import os, signal, sys, weakref
sys.path.insert(0, sys.argv[1])
from slung_sim.ros_common.launch import STOP, handle_stop_signals
handle_stop_signals()

class Held:
    pass

def callback(reference):
    # The signal arrives inside a weakref callback, as inside importlib's module lock:
    # its KeyboardInterrupt is raised here, and Python drops it.
    os.kill(os.getpid(), signal.SIGTERM)
    for _ in range(1000):
        pass

held = Held()
reference = weakref.ref(held, callback)
del held
print('went on; stop flag', STOP.is_set(), flush=True)
from rclpy.node import Node
from slung_sim.ros_common.runner import run_node

def build():
    print('built the node', flush=True)
    return Node('never_built')

sys.exit(run_node(build, [sys.argv[0]]))
'''


def test_a_signal_whose_interrupt_python_drops_still_stops_the_node(tmp_path):
    """In CI a SIGTERM during a recorder's start-up raised its KeyboardInterrupt inside
    importlib's module-lock weakref callback; Python dropped it ("Exception ignored"),
    the import went on, and the recorder ran on for 60 s. Now the signal also sets the
    stop flag: the node is never built, the exit is 0, and nothing is printed of it."""
    sim_path = str(HERE.parents[1] / 'ros_ws' / 'src' / 'slung_sim')
    done = subprocess.run([sys.executable, '-c', DROPPED_INTERRUPT, sim_path],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'went on; stop flag True' in done.stdout, done.stdout
    assert 'built the node' not in done.stdout, done.stdout
    assert 'Traceback' not in done.stderr and 'Exception ignored' not in done.stderr, \
        done.stderr
