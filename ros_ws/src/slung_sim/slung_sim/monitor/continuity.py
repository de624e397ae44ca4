"""Is a stream whole and from one source? Gaps and reversals of its ``step_index``.

One simulator numbers its LoadStates 0, 1, 2, ... and wall_aero answers each with a
WallForce of the same ``step_index``; so on one topic from one run each index is the
last one plus one. What else is seen means:

- a *gap* (the index jumps forward): messages the reader never got (a recorder that
  matched late, a wall_aero killed and restarted);
- a *skip* (the index jumps forward, but DDS's publication sequence number of the
  message is the previous one's plus one): the source published nothing for those
  indices, so the reader lost nothing (wall_aero in real time answers only the newest
  state; a state it never saw gets no WallForce);
- a *late start* (the first index is not 0): the reader missed the run's start;
- a *reversal* (the index goes back or repeats): a second source on the topic (an
  orphaned graph of an earlier run, a second simulator on the domain), or a restart;
- an *interleaving* (after a reversal, the index jumps forward past where it was before
  it): two sources taking turns, which a restart or a looping replay never does.

:class:`IndexContinuity` follows one topic, one index at a time (the recorder calls it
per message, from wherever it takes messages); :class:`TopicContinuity` holds one per
topic and reads the index from the raw CDR bytes. Pure: no rclpy.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

from slung_sim.monitor.cdr import index_from_cdr

#: Topics whose messages carry a ``step_index`` and LoadState's layout (a source byte
#: before the index) or not, by message type.
INDEXED_TYPES: dict[str, bool] = {
    'slung_interfaces/msg/LoadState': True,
    'slung_interfaces/msg/WallForce': False,
}


class IndexEvent(enum.Enum):
    """What one index says about its stream."""

    FIRST = 'first'          #: the first index seen
    NEXT = 'next'            #: the last one plus one
    GAP = 'gap'              #: further ahead: messages missing between
    SKIP = 'skip'            #: further ahead, yet the next message its source published
    REVERSAL = 'reversal'    #: back or repeated: a second source, or a restart


@dataclass
class IndexContinuity:
    """Counts of one topic's index stream (every count starts at zero)."""

    first_index: int = -1           #: the first index seen; -1 before any
    last_index: int = -1            #: the latest index seen; -1 before any
    messages: int = 0               #: indices observed
    gaps: int = 0                   #: forward jumps
    missing: int = 0                #: indices skipped by those jumps
    reversals: int = 0              #: indices that went back or repeated
    interleavings: int = 0          #: jumps back ahead of the index before a reversal
    skips: int = 0                  #: forward jumps its source made (nothing lost)
    skipped: int = 0                #: indices the source published nothing for
    _before_reversal: int = -1      #: the index just before the latest reversal
    _last_sequence: int | None = None   #: the latest message's publication sequence number

    def observe(self, index: int, sequence: int | None = None) -> IndexEvent:
        """Take the next index of the stream, with its DDS publication sequence number
        where the reader has it (None: every forward jump counts as a gap); say what it
        was."""
        self.messages += 1
        last, self.last_index = self.last_index, index
        last_sequence, self._last_sequence = self._last_sequence, sequence
        if last < 0:
            self.first_index = index
            return IndexEvent.FIRST
        if index == last + 1:
            return IndexEvent.NEXT
        if (index > last + 1 and sequence is not None and last_sequence is not None
                and sequence == last_sequence + 1):
            self.skips += 1
            self.skipped += index - last - 1
            return IndexEvent.SKIP
        if index > last + 1:
            self.gaps += 1
            self.missing += index - last - 1
            if 0 <= self._before_reversal < index:
                self.interleavings += 1
            return IndexEvent.GAP
        self.reversals += 1
        self._before_reversal = last
        return IndexEvent.REVERSAL

    @property
    def interleaved(self) -> bool:
        """Whether two sources have taken turns on the stream."""
        return self.interleavings > 0

    @property
    def complete(self) -> bool:
        """From index 0, without gap or reversal (a whole run of one source)."""
        return self.first_index == 0 and self.gaps == 0 and self.reversals == 0

    def problems(self) -> list[str]:
        """What is wrong with the stream, one phrase each; empty when complete."""
        found = []
        if self.first_index > 0:
            found.append(f'misses the start (first step_index {self.first_index})')
        if self.gaps:
            found.append(f'{self.missing} missing in {self.gaps} gaps')
        if self.interleaved:
            found.append(f'two sources interleave (step_index went back {self.reversals} '
                         'times and ahead again)')
        elif self.reversals:
            found.append(f'step_index went back {self.reversals} times (a second source '
                         'on the topic, or a restarted one)')
        return found


@dataclass
class TopicContinuity:
    """:class:`IndexContinuity` of every indexed topic, fed with raw CDR messages."""

    streams: dict[str, IndexContinuity] = field(default_factory=dict)
    _has_source_byte: dict[str, bool] = field(default_factory=dict)

    def follow(self, topic: str, msgtype: str) -> bool:
        """Follow ``topic`` if its type carries a ``step_index``; return whether it does."""
        if msgtype not in INDEXED_TYPES:
            return False
        self._has_source_byte[topic] = INDEXED_TYPES[msgtype]
        self.streams.setdefault(topic, IndexContinuity())
        return True

    def observe(self, topic: str, data: bytes | memoryview,
                sequence: int | None = None) -> IndexEvent | None:
        """Take one serialized message of ``topic`` (with its publication sequence number,
        if known: :meth:`IndexContinuity.observe`); None for a topic not followed.

        Raises
        ------
        SlungSimError
            If the bytes are not a message of the followed layout.
        """
        has_source_byte = self._has_source_byte.get(topic)
        if has_source_byte is None:
            return None
        return self.streams[topic].observe(index_from_cdr(data, has_source_byte), sequence)

    def problems(self) -> dict[str, list[str]]:
        """The problems of each topic that has any."""
        return {topic: stream.problems() for topic, stream in self.streams.items()
                if stream.problems()}

    def skips(self) -> dict[str, str]:
        """Of each topic whose source skipped indices: how many, in one phrase."""
        return {topic: f'{stream.skipped} step indices never published ({stream.skips} '
                       'skips by the source, nothing lost)'
                for topic, stream in self.streams.items() if stream.skips}


__all__ = ['INDEXED_TYPES', 'IndexContinuity', 'IndexEvent', 'TopicContinuity']
