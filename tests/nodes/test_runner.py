"""The node runner's stop path (slung_sim.ros_common.runner), in separate processes."""
import re
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

RACE_ROUNDS = 200


@pytest.mark.both_executors
def test_a_signal_racing_the_teardown_never_touches_the_destroyed_node(ros_graph) -> None:
    # A vision node that ended on SIGINT printed "Exception in thread stop-on-signal"
    # (InvalidHandle): the watcher thread triggered the guard condition of a node the
    # main thread had already destroyed. Without the watcher's close, all 200 rounds fail.
    race = ros_graph.start_argv(
        [sys.executable, str(Path(__file__).with_name('signal_race.py')), str(RACE_ROUNDS)],
        'signal_race')
    # A watchdog, not a measurement: 200 rounds of node creation took 60 s at load 12.
    assert race.wait_for_exit(300) == 0, race.output()
    summary = re.search(r'rounds (\d+) stop_requested (\w+) thread_errors (\d+)',
                        race.output())
    assert summary is not None, race.output()
    assert summary.groups() == (str(RACE_ROUNDS), 'True', '0'), race.output()
    assert 'Traceback' not in race.output()
