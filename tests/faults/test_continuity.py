"""Issue 25, items 6-9 (the pure part): gaps and reversals of a stream's step_index,
read from the raw CDR bytes the recorder gets, for LoadState and WallForce."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bag'))
from bag_samples import serialized_load_state

from slung_sim.monitor.continuity import (
    IndexContinuity,
    IndexEvent,
    TopicContinuity,
)

WALL_FORCE = 'slung_interfaces/msg/WallForce'


def serialized_wall_force(step: int, frame_id: str = 'tunnel') -> bytes:
    """A WallForce as DDS delivers it (rclpy's serializer, not the typestore's)."""
    serialization = pytest.importorskip('rclpy.serialization')
    from slung_interfaces.msg import WallForce

    message = WallForce()
    message.header.frame_id = frame_id
    message.step_index = step
    message.model_name = 'images'
    return bytes(serialization.serialize_message(message))


def test_one_run_of_one_source_is_complete():
    stream = IndexContinuity()
    assert [stream.observe(i) for i in range(3)] == [IndexEvent.FIRST, IndexEvent.NEXT,
                                                     IndexEvent.NEXT]
    assert stream.complete and stream.problems() == []


def test_a_late_start_gaps_and_a_second_source_are_counted():
    stream = IndexContinuity()
    events = [stream.observe(i) for i in (33, 34, 40, 41, 5, 42, 42)]
    assert events == [IndexEvent.FIRST, IndexEvent.NEXT, IndexEvent.GAP, IndexEvent.NEXT,
                      IndexEvent.REVERSAL, IndexEvent.GAP, IndexEvent.REVERSAL]
    # 35..39 missing, then 6..41 "missing" after the other source's 5: counted as seen.
    assert (stream.first_index, stream.gaps, stream.missing, stream.reversals) \
        == (33, 2, 5 + 36, 2)
    problems = stream.problems()
    assert not stream.complete
    assert problems[0] == 'misses the start (first step_index 33)'
    assert '2 gaps' in problems[1] and 'went back 2 times' in problems[2]


def test_two_sources_taking_turns_are_told_from_a_restart():
    restarted = IndexContinuity()
    for i in [*range(100), *range(50)]:   # a reset (or a looping replay): back, then on
        restarted.observe(i)
    assert (restarted.reversals, restarted.interleavings) == (1, 0)
    assert not restarted.interleaved
    mixed = IndexContinuity()
    # An orphaned simulator at 3000 and a new one from 0, at about the same rate.
    for a, b in zip(range(3000, 3010), range(10)):
        mixed.observe(a)
        mixed.observe(b)
    assert mixed.interleaved and mixed.interleavings == 9 and mixed.reversals == 10
    assert 'two sources interleave' in mixed.problems()[-1]


@pytest.mark.parametrize('frame_id', ['', 'tunnel', 'a' * 61])
def test_step_index_is_read_from_the_bytes_of_both_types(frame_id):
    topics = TopicContinuity()
    assert topics.follow('/slung/load_state', 'slung_interfaces/msg/LoadState')
    assert topics.follow('/slung/wall_force', WALL_FORCE)
    assert not topics.follow('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
    for step in (0, 1, 2, 7, 2**40):
        topics.observe('/slung/wall_force', serialized_wall_force(step, frame_id))
    for step in (0, 1, 2, 3):
        topics.observe('/slung/load_state', serialized_load_state(step, 10**9))
    assert topics.observe('/diagnostics', b'\x00\x01\x00\x00') is None
    wall = topics.streams['/slung/wall_force']
    assert (wall.last_index, wall.gaps, wall.missing) == (2**40, 2, 4 + 2**40 - 8)
    assert topics.streams['/slung/load_state'].complete
    assert list(topics.problems()) == ['/slung/wall_force']


def test_a_forward_jump_of_the_next_published_message_is_a_skip_not_a_loss():
    # wall_aero in real time answers the newest state only: states 3 and 4 get no
    # WallForce, and the WallForce of 5 is the next it published (sequence 4 -> 5).
    stream = IndexContinuity()
    events = [stream.observe(index, sequence)
              for index, sequence in ((0, 1), (1, 2), (2, 3), (5, 4), (6, 5))]
    assert events[3] is IndexEvent.SKIP
    assert (stream.skips, stream.skipped, stream.gaps, stream.missing) == (1, 2, 0, 0)
    assert stream.complete and stream.problems() == []
    # A jump of the sequence number too: the reader lost what was published between.
    lost = IndexContinuity()
    for index, sequence in ((0, 1), (1, 2), (4, 5)):
        lost.observe(index, sequence)
    assert (lost.gaps, lost.missing, lost.skips) == (1, 2, 0)
    # Without sequence numbers (a reader that has none) every jump is a gap.
    unknown = IndexContinuity()
    for index in (0, 1, 4):
        unknown.observe(index)
    assert (unknown.gaps, unknown.missing, unknown.skips) == (1, 2, 0)


def test_topic_continuity_reports_skips_apart_from_problems():
    continuity = TopicContinuity()
    assert continuity.follow('/slung/wall_force', WALL_FORCE)
    for index, sequence in ((0, 1), (1, 2), (3, 3)):
        continuity.observe('/slung/wall_force', serialized_wall_force(index), sequence)
    assert continuity.problems() == {}
    assert continuity.skips() == {
        '/slung/wall_force': '1 step indices never published (1 skips by the source, '
                             'nothing lost)'}
