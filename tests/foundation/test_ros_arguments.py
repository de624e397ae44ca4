"""The command line read as rcl reads it (slung_sim.ros_common.ros_arguments), no ROS."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.ros_arguments import (
    command_line_value,
    node_pattern_matches,
    parameter_overrides,
)


@pytest.mark.parametrize('pattern, name, matches', [
    ('/**', '/wall_aero', True), ('/**', '/lab/wall_aero', True),
    ('wall_aero', '/wall_aero', True), ('/wall_aero', '/wall_aero', True),
    ('/wall_aero', '/simulator', False), ('/*', '/wall_aero', True),
    ('/*', '/lab/wall_aero', False), ('/**/wall_aero', '/lab/wall_aero', True),
    ('/**/wall_aero', '/wall_aero', True), ('/lab/*', '/lab/wall_aero', True),
    ('/lab/*', '/wall_aero', False), ('/wall_*', '/wall_aero', True),
])
def test_node_keys_match_as_rcl_matches_them(pattern, name, matches) -> None:
    assert node_pattern_matches(pattern, name) is matches


@pytest.mark.parametrize('text, value', [
    ('wide', 'wide'), ('1', 1), ('1.5', 1.5), ('1e3', 1000.0), ('true', True), ('On', True),
    ('no', False), ("'1.0'", '1.0'), ('"true"', 'true'), ('[1, 2]', [1, 2]),
    ("['/a:=/b']", ['/a:=/b']), ('', ''), ('0x10', 16), ('-.inf', -math.inf),
])
def test_command_line_values_are_typed_as_rcl_types_them(text, value) -> None:
    assert command_line_value(text) == value
    assert type(command_line_value(text)) is type(value)


def test_every_occurrence_is_kept_with_its_source(tmp_path: Path) -> None:
    shared = tmp_path / 'shared.yaml'
    shared.write_text('/**:\n  ros__parameters:\n    tunnel_width_m: 1.0668\n'
                      '    nested:\n      depth: 3\n'
                      '/monitor:\n  ros__parameters:\n    window_s: 20.0\n'
                      'lab:\n  wall_aero:\n    ros__parameters:\n      nan_policy: skip\n')
    argv = ['wall_aero', '--ros-args', '--params-file', str(shared), '-p',
            'tunnel_width_m:=wide', '-r', '__ns:=/lab', '-p', 'monitor:window_s:=1.0',
            '--', '--ros-args', '-p', 'wall_aero:nan_policy:=publish_nan']
    found = [(o.name, o.value, o.source, o.shared)
             for o in parameter_overrides(argv, '/lab/wall_aero')]
    assert found == [
        ('tunnel_width_m', 1.0668, f'{shared} [/**]', True),
        ('nested.depth', 3, f'{shared} [/**]', True),
        ('nan_policy', 'skip', f'{shared} [/lab/wall_aero]', False),
        ('tunnel_width_m', 'wide', '-p', False),
        ('nan_policy', 'publish_nan', '-p', False)]


def test_arguments_outside_ros_args_are_not_parameters() -> None:
    assert parameter_overrides(['node', '-p', 'x:=1', '--ros-args', '--', '-p', 'y:=2'],
                               '/node') == []


def test_a_missing_or_broken_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(SlungSimError, match='file does not exist'):
        parameter_overrides(['n', '--ros-args', '--params-file', str(tmp_path / 'x.yaml')],
                            '/n')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('/**:\n  ros__parameters: [\n')
    with pytest.raises(SlungSimError, match='is not valid YAML'):
        parameter_overrides(['n', '--ros-args', '--params-file', str(broken)], '/n')
