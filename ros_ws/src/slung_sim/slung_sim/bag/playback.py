"""Pure playback scheduling: which recorded message goes out when, on which topic.

The player node only sleeps until each ``ScheduledMessage.wall_offset_s`` and
publishes its bytes; everything that decides timing (rate, as fast as possible, start
offset, duration, loop) and routing (topic filter, remapping) is here, without rclpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

from slung_sim.bag.reader import RawMessage, TopicInfo
from slung_sim.errors import SlungSimError

#: Topic of the simulated clock.
CLOCK_TOPIC: str = '/clock'
#: The message type whose ``source`` field ``mark_playback`` rewrites.
LOAD_STATE_TYPE: str = 'slung_interfaces/msg/LoadState'
#: LoadState.SOURCE_PLAYBACK (LoadState.msg).
SOURCE_PLAYBACK: int = 3


@dataclass(frozen=True)
class PlaybackOptions:
    """How a bag is replayed.

    Attributes
    ----------
    rate
        Speed factor on the recorded timing [-]; 2 plays twice as fast. Must be > 0.
    as_fast_as_possible
        Ignore the recorded timing and publish back to back (``rate`` is then unused).
    start_offset_s
        Skip this much of the bag from its first message [s]; >= 0.
    duration_s
        Play only this much bag time after the start offset [s]; 0 = to the end.
    loop
        Start again from the start offset after the end, forever.
    topics
        Play only these recorded topics; empty = all.
    remap
        Recorded topic -> published topic.
    mark_playback
        Set ``source`` to SOURCE_PLAYBACK in every LoadState played, so that consumers
        can tell a replay from a live source; off by default (the recorded bytes go out
        unchanged, as ``ros2 bag play`` sends them).
    """

    rate: float = 1.0
    as_fast_as_possible: bool = False
    start_offset_s: float = 0.0
    duration_s: float = 0.0
    loop: bool = False
    topics: tuple[str, ...] = ()
    remap: Mapping[str, str] = field(default_factory=dict)
    mark_playback: bool = False

    def __post_init__(self) -> None:
        """Check every option at the boundary."""
        if not math.isfinite(self.rate) or self.rate <= 0.0:
            raise SlungSimError(f'rate: {self.rate!r} must be finite and > 0')
        if not math.isfinite(self.start_offset_s) or self.start_offset_s < 0.0:
            raise SlungSimError(
                f'start_offset_s: {self.start_offset_s!r} must be finite and >= 0')
        if not math.isfinite(self.duration_s) or self.duration_s < 0.0:
            raise SlungSimError(f'duration_s: {self.duration_s!r} must be finite and >= 0')
        for source, target in self.remap.items():
            for name in (source, target):
                if not name.startswith('/') or name.endswith('/') or ' ' in name:
                    raise SlungSimError(
                        f'remap: {source!r} -> {target!r}: topic names must be absolute '
                        '(start with "/"), not end with "/" and hold no spaces')


@dataclass(frozen=True)
class ScheduledMessage:
    """One message to publish.

    Attributes
    ----------
    wall_offset_s
        When to publish it, after playback started [s].
    log_time_ns
        Its recorded log time, the bag time ``/clock`` carries [ns].
    topic
        Topic to publish on (after remapping).
    msgtype
        ``pkg/msg/Name``.
    data
        The recorded CDR bytes (a LoadState's ``source`` byte rewritten under
        ``mark_playback``).
    """

    wall_offset_s: float
    log_time_ns: int
    topic: str
    msgtype: str
    data: bytes


def with_playback_source(data: bytes) -> bytes:
    """A serialized LoadState with its ``source`` set to SOURCE_PLAYBACK.

    The CDR layout after the 4-byte encapsulation header is ``header.stamp`` (two
    4-byte integers), ``header.frame_id`` (a 4-byte length n, counting the NUL, then n
    bytes), then the ``uint8 source``; so one byte at offset ``16 + n`` changes, and no
    deserialization is needed.

    Raises
    ------
    SlungSimError
        When the bytes are too short or name an unknown encapsulation to be a LoadState.
    """
    if len(data) < 17 or data[0] != 0 or data[1] not in (0, 1):
        raise SlungSimError(f'mark_playback: {len(data)} bytes with encapsulation '
                            f'{bytes(data[:2]).hex()} are not a CDR LoadState')
    order: Literal['little', 'big'] = 'little' if data[1] == 1 else 'big'
    offset = 16 + int.from_bytes(data[12:16], order)
    if offset >= len(data):
        raise SlungSimError(f'mark_playback: a frame_id of {offset - 16} bytes overruns a '
                            f'{len(data)}-byte LoadState')
    marked = bytearray(data)
    marked[offset] = SOURCE_PLAYBACK
    return bytes(marked)


def parse_remaps(rules: Sequence[str]) -> dict[str, str]:
    """Parse ``['/from:=/to', ...]`` into a mapping.

    Raises
    ------
    SlungSimError
        When a rule lacks ``:=`` or names the same source twice.
    """
    remap: dict[str, str] = {}
    for rule in rules:
        if ':=' not in rule:
            raise SlungSimError(f'remap: {rule!r} is not of the form /recorded:=/published')
        source, target = (part.strip() for part in rule.split(':=', 1))
        if source in remap:
            raise SlungSimError(f'remap: {source!r} is remapped twice')
        remap[source] = target
    return remap


def played_topics(bag_topics: Mapping[str, TopicInfo],
                  options: PlaybackOptions) -> dict[str, TopicInfo]:
    """Return the recorded topics to play, by recorded name.

    Raises
    ------
    SlungSimError
        When the filter names a topic the bag lacks, a remap source is not played,
        or two played topics would be published on one name.
    """
    missing = sorted(set(options.topics) - set(bag_topics))
    if missing:
        raise SlungSimError(f'topics: {missing} are not in the bag, which holds '
                            f'{sorted(bag_topics)}')
    chosen = {name: info for name, info in bag_topics.items()
              if not options.topics or name in options.topics}
    unused = sorted(set(options.remap) - set(chosen))
    if unused:
        raise SlungSimError(f'remap: {unused} are not among the played topics '
                            f'{sorted(chosen)}')
    targets: dict[str, str] = {}
    for name in chosen:
        target = options.remap.get(name, name)
        if target in targets:
            raise SlungSimError(f'remap: {targets[target]!r} and {name!r} would both be '
                                f'published on {target!r}')
        targets[target] = name
    return chosen


def playback_window_ns(bag_start_ns: int, bag_end_ns: int,
                       options: PlaybackOptions) -> tuple[int, int]:
    """Return the log-time window ``[start, stop)`` to play [ns].

    Raises
    ------
    SlungSimError
        When the start offset lies beyond the end of the bag.
    """
    start = bag_start_ns + round(options.start_offset_s * 1e9)
    if start >= bag_end_ns:
        raise SlungSimError(
            f'start_offset_s: {options.start_offset_s} s lies beyond the bag, which lasts '
            f'{(bag_end_ns - bag_start_ns) * 1e-9:.6f} s')
    stop = bag_end_ns
    if options.duration_s > 0.0:
        stop = min(stop, start + round(options.duration_s * 1e9))
    return start, stop


def schedule_pass(messages: Iterable[RawMessage], window_start_ns: int,
                  options: PlaybackOptions, pass_offset_s: float = 0.0,
                  upgrades: Mapping[str, Callable[[bytes], bytes]] | None = None,
                  ) -> Iterator[ScheduledMessage]:
    """Schedule one pass over the messages of the playback window.

    Parameters
    ----------
    messages
        The window's messages in log-time order (from ``BagReader.messages`` with the
        window and the played topics).
    window_start_ns
        Log time that maps to ``pass_offset_s`` [ns].
    options
        Rate, as fast as possible, remapping and mark_playback.
    pass_offset_s
        Wall offset at which this pass starts (loops add one pass duration each) [s].
    upgrades
        ``{msgtype: convert}`` for types recorded with an older definition
        (``bag.upgrade.MessageUpgrade``): their bytes are converted before publishing.

    Yields
    ------
    ScheduledMessage
        ``wall_offset_s = pass_offset_s + (log_time - window_start) / rate``, or
        ``pass_offset_s`` for every message when playing as fast as possible.
    """
    for message in messages:
        if options.as_fast_as_possible:
            offset = pass_offset_s
        else:
            offset = pass_offset_s + (message.log_time_ns - window_start_ns) * 1e-9 / options.rate
        data = message.data
        upgrade = upgrades.get(message.msgtype) if upgrades else None
        if upgrade is not None:
            data = upgrade(data)
        if options.mark_playback and message.msgtype == LOAD_STATE_TYPE:
            data = with_playback_source(data)
        yield ScheduledMessage(offset, message.log_time_ns,
                               options.remap.get(message.topic, message.topic),
                               message.msgtype, data)


def pass_duration_s(window_ns: tuple[int, int], options: PlaybackOptions) -> float:
    """Wall time one pass over the window takes at the given rate [s] (0 when as fast
    as possible: the next pass starts as soon as the last one is out)."""
    if options.as_fast_as_possible:
        return 0.0
    return (window_ns[1] - window_ns[0]) * 1e-9 / options.rate
