"""The workspace foundation: executables found as ``ros2 run`` finds them, and every
project message crossing a process boundary unchanged."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_resource
from message_samples import PROJECT_MESSAGES, message_class, message_differences, sample_message

from slung_sim.ros_common.processes import ExecutableNotFound, find_executable, package_executables

REPO_ROOT = Path(__file__).resolve().parents[2]

#: Every console script the packages declare, by package (from their setup.py).
def declared_console_scripts(package: str) -> list[str]:
    setup_py = REPO_ROOT / 'ros_ws' / 'src' / package / 'setup.py'
    scripts = []
    for line in setup_py.read_text().splitlines():
        line = line.strip()
        if line.startswith("'") and ' = ' in line and ':main' in line:
            scripts.append(line.strip("',").split(' = ')[0])
    assert scripts, f'no console_scripts found in {setup_py}'
    return scripts


@pytest.mark.parametrize('package', ['slung_sim', 'slung_vision'])
def test_every_executable_is_where_ros2_run_looks(package: str) -> None:
    # ros2 run: the ament index 'packages' resource names the prefix...
    _content, prefix = get_resource('packages', package)
    assert Path(prefix) == Path(get_package_prefix(package))
    assert Path(prefix).name == package, 'a colcon isolated install: install/<pkg>'
    # ...and the executable is <prefix>/lib/<pkg>/<exe>.
    for script in declared_console_scripts(package):
        path = find_executable(package, script)
        assert path == Path(prefix) / 'lib' / package / script
        assert os.access(path, os.X_OK), f'{path} is not executable'
    assert set(declared_console_scripts(package)) <= set(package_executables(package))


def test_unknown_executable_is_a_clear_error() -> None:
    with pytest.raises(ExecutableNotFound, match="no executable 'nope' in package 'slung_sim'"):
        find_executable('slung_sim', 'nope')
    with pytest.raises(ExecutableNotFound, match="package 'no_such_pkg' is not in the ament index"):
        find_executable('no_such_pkg', 'x')


def test_ros2_shim_runs_an_executable_through_the_index() -> None:
    shim = REPO_ROOT / 'tools' / 'bin' / 'ros2'
    listed = subprocess.run([sys.executable, str(shim), 'pkg', 'executables', 'slung_sim'],
                            capture_output=True, text=True, check=True).stdout.split('\n')
    assert 'slung_sim simulator' in listed
    missing = subprocess.run([sys.executable, str(shim), 'run', 'slung_sim', 'nope'],
                             capture_output=True, text=True)
    assert missing.returncode == 1 and "no executable 'nope'" in missing.stderr


@pytest.mark.parametrize('name', PROJECT_MESSAGES)
def test_message_definition_documents_units_and_stamp(name: str) -> None:
    share = Path(get_package_prefix('slung_interfaces')) / 'share' / 'slung_interfaces' / 'msg'
    text = (share / f'{name}.msg').read_text()
    assert text.startswith('#'), 'a message file opens with a comment saying what it is'
    assert 'header.stamp' in text and 'header.frame_id' in text
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith('#'):
            continue
        _field_type, rest = line.split(None, 1)
        if '=' in rest:
            constant = rest.split('=')[0]
            assert constant.isupper(), f'{name}: constant {constant} is not UPPER_CASE'


@pytest.mark.ros
def test_every_message_crosses_processes_unchanged(ros_graph) -> None:
    seed = 'roundtrip-1'
    sender = ros_graph.start_argv(
        [sys.executable, str(Path(__file__).with_name('message_sender.py')), seed],
        'message_sender')
    sender.wait_for_output('published all samples')
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe = ros_graph.probe
    for name in PROJECT_MESSAGES:
        probe.subscribe(f'/roundtrip/{name}', message_class(name), latched)
    for name in PROJECT_MESSAGES:
        received = probe.wait_for_messages(f'/roundtrip/{name}', 1, timeout_s=20)
        expected = sample_message(message_class(name), seed)
        assert message_differences(expected, received[0]) == [], name
    assert sender.stop() == 0, sender.output()


def test_samples_exercise_non_default_values() -> None:
    # A round trip of default-constructed messages would prove little.
    for name in PROJECT_MESSAGES:
        cls = message_class(name)
        assert message_differences(cls(), sample_message(cls, 'x')), name
