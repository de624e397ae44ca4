"""Issue 25, item 17: range errors are worded from the real bound, under the usual
prefix, and every bad value is named.

``amplitude_threshold_rad:=-1`` said "must be >= 0" and then ``0.0`` was refused as
"must be > 0" without the "monitor: rejected parameters:" prefix; two bad encoder
values (one of the node's, one of its stream's) got only one named.
"""
from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros

PREFIX = '[ERROR] {}: rejected parameters: '


def error_line(process) -> str:
    assert process.wait_for_exit(60) == 2, process.output()
    lines = [line for line in process.output().splitlines() if line.startswith('[ERROR]')]
    assert len(lines) == 1 and 'Traceback' not in process.output(), process.output()
    return lines[0]


@pytest.mark.parametrize('value', [-1.0, 0.0])
def test_the_monitors_threshold_is_refused_alike_below_and_at_zero(ros_graph, value):
    monitor = ros_graph.start('slung_sim', 'monitor',
                              parameters={'amplitude_threshold_rad': value})
    assert error_line(monitor) == (PREFIX.format('monitor')
                                   + f'amplitude_threshold_rad={value!r} must be > 0')


def test_a_consistency_refusal_of_the_monitor_has_the_prefix(ros_graph):
    monitor = ros_graph.start('slung_sim', 'monitor', parameters={
        'amplitude_threshold_rad': 0.1, 'min_amplitude_rad': 0.2})
    assert error_line(monitor).startswith(PREFIX.format('monitor') + 'min_amplitude_rad=0.2')


def test_two_bad_encoder_values_are_both_named(ros_graph, tmp_path):
    encoder = ros_graph.start('slung_sim', 'encoder', parameters={
        'input': 'csv', 'csv_path': str(tmp_path / 'log.csv'),
        'baud_rate': 1, 'counts_per_revolution': 0.0})
    line = error_line(encoder)
    assert line.startswith(PREFIX.format('encoder')), line
    assert 'baud_rate=1' in line and 'counts_per_revolution=0.0 must be > 0' in line, line
