"""``recorder``: record topics of the graph into a rosbag2 bag, as they arrive.

Message types come from the graph, polled every ``discovery_period_s`` so topics that
appear later are picked up. Subscriptions are raw: the CDR bytes DDS delivers are
written unchanged (no deserialize/serialize round trip), each with the time DDS
received it as its log time (the ROS clock's time at the take with ``use_sim_time``).
All bag logic is in ``slung_sim.bag.writer``; this node holds parameters and wires
subscriptions.

Off the loop's hot path: the subscriptions live on a reader node that no executor
spins, and a timer takes everything they hold every ``take_period_s`` (10 ms: ten
states of a 1 kHz loop per take), so the recorder wakes 100 times a second, not twice
per step. Each reader's history is the stream QoS's ten seconds, so nothing is lost
between takes.

SIGINT and SIGTERM end the spin between callbacks (``slung_sim.ros_common.runner``),
never inside a write. Then :meth:`RecorderNode.drain` writes every message DDS has
delivered: it takes until the readers stay empty for ``DRAIN_IDLE_S``, however long
messages published before the stop keep arriving (a reliable publisher resending a
backlog); only messages published after the stop (a source still running) end it
after ``DRAIN_AFTER_STOP_LIMIT_S``. The bag is closed in ``destroy_node``. After a
SIGKILL, ``slung-bag-recover <bag>`` makes the bag readable, losing at most the last
``flush_interval_s`` of data.

Every ``status_period_s`` it publishes on ``~/diagnostics`` (``/recorder/diagnostics``,
a DiagnosticArray ``recorder: bag``; not /diagnostics, which it records) how many
messages of each topic it has written (``messages /slung/load_state`` ...), so a
launcher can wait until the bag holds a whole run before it stops the recorder.

Faults, reported where the user looks (docs/bags.md, "Faults"):

- every parameter is checked (a misspelt name refused) before the bag folder is made,
  so the corrected command is not refused as "already exists";
- while it records, ``<bag>/recorder.lock`` holds its pid (``slung_sim.bag.lock``):
  recovery and the player refuse the bag until it has stopped;
- a write that fails (a full disk) stops the recording: one ERROR line, an ERROR
  status on ``~/diagnostics`` and on ``/diagnostics`` (so the main job and a viewer see
  it), the node stops and exits with status 1, and ``slung-bag-recover`` makes what
  was flushed readable once there is space;
- the ``step_index`` of every LoadState and WallForce topic is followed
  (``slung_sim.monitor.continuity``, one call per message): a late start, gaps, and
  an index going back (a second source on the topic) are logged as they happen,
  counted in the status values (``gaps <topic>``, ``missing <topic>``, ``reversals
  <topic>``, ``first step_index <topic>``, level WARN) and reported at the stop; two
  publishers on one of those topics are logged too.

Run: ``ros2 run slung_sim recorder --ros-args -p output:=/data/run1``.
"""
from __future__ import annotations

import importlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from slung_sim.bag.writer import (
    COMPRESSIONS,
    STORAGE_PLUGINS,
    BagWriter,
    BagWriterOptions,
    refuse_existing,
)
from slung_sim.errors import SlungSimError
from slung_sim.monitor.continuity import IndexEvent, TopicContinuity
from slung_sim.ros_common.conversions import diagnostic_status
from slung_sim.ros_common.executors import take_waiting
from slung_sim.ros_common.parameters import (
    ParameterSpec,
    declare_parameters,
    install_validation,
    parameter_values,
    refuse_undeclared,
)
from slung_sim.ros_common.qos import STATUS_QOS, STREAM_QOS
from slung_sim.ros_common.runner import request_stop, run_node, side_publisher
from slung_sim.topics import (
    FREESTREAM_SPEED_TOPIC,
    LOAD_STATE_TOPIC,
    TRACKED_ANGLE_TOPIC,
    WALL_FORCE_TOPIC,
    is_live_copy,
)

#: The recorder's own status (messages written per topic), relative to its name.
STATUS_TOPIC: str = '~/diagnostics'
#: Where the graph's statuses go; the recorder publishes there only when it has stopped
#: writing (it records that topic).
GRAPH_DIAGNOSTICS_TOPIC: str = '/diagnostics'
#: Exit status of a recorder that stopped because a write failed.
EXIT_RECORDING_FAILED: int = 1
#: Gaps logged per topic as they happen (every one is counted).
GAPS_LOGGED: int = 5
#: The node name the graph gives a publisher whose participant's node list has not
#: arrived yet (rmw's placeholder).
UNKNOWN_NODE_NAME: str = '_NODE_NAME_UNKNOWN_'
#: How long a second publisher's warning waits for the publishers' node names [s].
NODE_NAMES_WAIT_S: float = 5.0

#: Topics recorded when ``topics`` is empty: every /slung/* topic plus these.
DEFAULT_PREFIX: str = '/slung/'
DEFAULT_EXTRA_TOPICS: tuple[str, ...] = ('/clock', '/diagnostics', FREESTREAM_SPEED_TOPIC)
#: The graph's own streams, subscribed at start-up with their known types and QoS, so
#: that what a source publishes before the next discovery poll is not lost (a vision
#: node starts publishing frames at once). Every other topic waits for discovery.
KNOWN_STREAMS: dict[str, str] = {
    LOAD_STATE_TOPIC: 'slung_interfaces/msg/LoadState',
    WALL_FORCE_TOPIC: 'slung_interfaces/msg/WallForce',
    TRACKED_ANGLE_TOPIC: 'slung_interfaces/msg/TrackedAngle',
}


RECORDER_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('output', '', read_only=True,
                  description='Bag directory to create; it must not exist. Empty: '
                              'rosbag2_<date>-<time> in the working directory.'),
    ParameterSpec('storage', 'mcap', read_only=True, choices=tuple(STORAGE_PLUGINS),
                  description='Storage plugin: mcap (opens in mcap tools, Foxglove, '
                              'PlotJuggler) or sqlite3.'),
    ParameterSpec('compression', 'none', read_only=True, choices=COMPRESSIONS,
                  description='none or zstd (mcap: per chunk; sqlite3: per message).'),
    ParameterSpec('split_size_bytes', 0, read_only=True, minimum=0, maximum=2**62,
                  description='Start a new file at this size; 0 = never [bytes].'),
    ParameterSpec('split_duration_s', 0.0, read_only=True, minimum=0.0, maximum=1e9,
                  description='Start a new file after this much log time; 0 = never [s].'),
    ParameterSpec('flush_interval_s', 1.0, read_only=True, minimum=0.01, maximum=60.0,
                  description='Longest time data stays in memory before reaching the '
                              'file, so the most a SIGKILL can lose [s].'),
    ParameterSpec('status_period_s', 1.0, minimum=0.01, maximum=3600.0, read_only=True,
                  description='Period of the /diagnostics status (messages written per '
                              'topic), on the steady clock [s].'),
    ParameterSpec('discovery_period_s', 0.5, minimum=0.01, maximum=60.0,
                  description='How often the graph is polled for new topics [s].'),
    ParameterSpec('take_period_s', 0.01, minimum=0.001, maximum=1.0, read_only=True,
                  description='How often everything delivered is taken from the '
                              'subscriptions and written (one wake-up per period, not '
                              'per message) [s].'),
)

#: The drain at a stop ends once the readers have stayed empty this long [s].
DRAIN_IDLE_S: float = 0.25
#: ... or, while only messages published after the stop arrive (a source still
#: running), this long after the stop [s]. Messages published before the stop are
#: taken for as long as they keep coming.
DRAIN_AFTER_STOP_LIMIT_S: float = 2.0
#: The drain looks at the readers this often while they are empty [s].
_DRAIN_POLL_S: float = 0.005
#: The parameters that may change while recording.
RUNTIME_PARAMETERS: tuple[str, ...] = ('discovery_period_s',)


def declare_string_array(node: Node, name: str, description: str) -> None:
    """Declare a read-only STRING_ARRAY parameter without default (ParameterSpec
    covers scalars only); read it with ``string_array_parameter``."""
    node.declare_parameter(name, Parameter.Type.STRING_ARRAY,
                           ParameterDescriptor(description=description, read_only=True))


def message_class(msgtype: str) -> type:
    """Import the Python class of ``pkg/msg/Name``.

    Raises
    ------
    SlungSimError
        When the package or the message is not installed.
    """
    try:
        package, kind, name = msgtype.split('/')
        cls: type = getattr(importlib.import_module(f'{package}.{kind}'), name)
        return cls
    except (ValueError, ImportError, AttributeError) as exc:
        raise SlungSimError(f'message type {msgtype!r}: no Python class is installed for it '
                            f'({exc})') from exc


def string_array_parameter(node: Node, name: str) -> list[str]:
    """Value of a STRING_ARRAY parameter declared without default; [] when unset."""
    try:
        return list(node.get_parameter(name).value or [])
    except ParameterUninitializedException:
        return []


def is_default_topic(name: str) -> bool:
    """Whether the default selection records ``name`` (never the live view's thinned
    copies: the full-rate topics are recorded, and recording a copy would make its
    publisher send it)."""
    return (name.startswith(DEFAULT_PREFIX) and not is_live_copy(name)) \
        or name in DEFAULT_EXTRA_TOPICS


def _never_called(data: bytes) -> None:
    """The subscriptions' callback: their node is never spun (the take timer reads
    them)."""


@dataclass
class _RecordedTopic:
    """A recorded topic's subscription, and whether the bag has its topic yet (it gets
    it with the first message, so a stream subscribed in advance that never comes
    leaves no empty topic behind)."""

    topic: str
    msgtype: str
    subscription: Subscription
    declared: bool = False
    #: Whether its step_index is followed (LoadState, WallForce: monitor.continuity).
    indexed: bool = False


def default_output_path() -> Path:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the working directory, as ``ros2 bag`` names it."""
    return Path(time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S'))


class RecorderNode(Node):
    """Subscribe raw to the selected topics and write every message to a bag."""

    def __init__(self) -> None:
        super().__init__('recorder')
        # The subscriptions' node: never spun; the take timer reads it.
        self._reader = Node(f'{self.get_name()}_reader', context=self.context,
                            start_parameter_services=False)
        values = declare_parameters(self, RECORDER_SPECS)
        declare_string_array(self, 'topics', 'Topics to record; unset or empty: every '
                             '/slung/* topic plus /clock and /diagnostics.')
        declare_string_array(self, 'exclude_topics', 'Topics never recorded, even when '
                             'selected (e.g. /clock, which a simulator then need not '
                             'publish: the states carry their sim time).')
        install_validation(self, RECORDER_SPECS,
                           current=lambda: parameter_values(self, RUNTIME_PARAMETERS),
                           check_consistency=lambda merged: None,
                           apply=self._apply_runtime_parameters)

        output = values['output'] or str(default_output_path())
        topics = string_array_parameter(self, 'topics')
        self._wanted: tuple[str, ...] = tuple(topics) if topics else ()
        self._excluded = frozenset(string_array_parameter(self, 'exclude_topics'))
        for name in (*self._wanted, *self._excluded):
            if not name.startswith('/'):
                raise SlungSimError(f'topics: {name!r} must be an absolute topic name')
        # Every parameter checked before the bag folder exists: a misspelt name must not
        # leave a folder that the corrected command then refuses.
        refuse_undeclared(self)
        options = BagWriterOptions(
            storage=values['storage'], compression=values['compression'],
            split_size_bytes=values['split_size_bytes'],
            split_duration_s=values['split_duration_s'],
            flush_interval_s=values['flush_interval_s'])
        refuse_existing(Path(output))
        #: Why writing stopped (a full disk); None while recording.
        self.failure: str | None = None
        self._continuity = TopicContinuity()
        self._gaps_logged: dict[str, int] = {}
        self._reversal_logged: set[str] = set()
        self._several_publishers: set[str] = set()
        #: When several publishers were first seen on a topic whose node names the
        #: graph did not know yet [monotonic s].
        self._unnamed_publishers_since: dict[str, float] = {}
        self.writer: BagWriter | None = BagWriter(output, options)
        self.writer.open()
        try:
            self._diagnostics = side_publisher(self, DiagnosticArray, STATUS_TOPIC,
                                               STATUS_QOS)
            self._graph_diagnostics = side_publisher(self, DiagnosticArray,
                                                     GRAPH_DIAGNOSTICS_TOPIC, STATUS_QOS)
            self._start(output, options, values['discovery_period_s'],
                        values['take_period_s'])
            self.create_timer(values['status_period_s'], self._publish_status,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        except BaseException:
            self.close()  # what was opened is closed, and stays a readable (empty) bag
            raise

    def _start(self, output: str, options: BagWriterOptions,
               discovery_period_s: float, take_period_s: float) -> None:
        self._raw_subscriptions: dict[str, _RecordedTopic] = {}
        self._refused: set[str] = set()
        self._use_sim_time: bool = self.get_parameter('use_sim_time').value
        #: The stop request's system time [ns]; None while recording.
        self._stop_ns: int | None = None
        self.get_logger().info(
            f'recording to {output} ({options.storage}, compression {options.compression}, '
            f'flush every {options.flush_interval_s} s); topics: '
            f'{list(self._wanted) or "every /slung/* plus /clock, /diagnostics"}')
        self._discovery_timer = self.create_timer(discovery_period_s, self._discover)
        # The take also flushes when due, so data does not wait in memory while
        # nothing arrives.
        self._take_timer = self.create_timer(take_period_s, self._take_and_flush,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        for name, msgtype in KNOWN_STREAMS.items():
            if self._wants(name):
                self._subscribe(name, msgtype, STREAM_QOS)
        self._discover()

    def _apply_runtime_parameters(self, values: dict[str, Any]) -> None:
        # Only discovery_period_s may change at run time: restart its timer.
        self._discovery_timer.cancel()
        self.destroy_timer(self._discovery_timer)
        self._discovery_timer = self.create_timer(values['discovery_period_s'],
                                                  self._discover)

    def _wants(self, name: str) -> bool:
        if name in self._excluded:
            return False
        return name in self._wanted if self._wanted else is_default_topic(name)

    def _stop_writing(self, exc: OSError) -> None:
        """A write failed (a full disk): stop recording, say so everywhere, stop the node."""
        path = self.writer.path if self.writer is not None else '?'
        self.failure = (f'recording stopped: cannot write to {path}: '
                        f'{exc.strerror or exc}; the bag holds what was flushed before '
                        f'(run slung-bag-recover {path} once there is space)')
        self.get_logger().error(self.failure)
        array = self._status_array()
        self._diagnostics.publish(array)
        self._graph_diagnostics.publish(array)
        request_stop()

    def _observe_index(self, topic: str, data: bytes, sequence: int | None) -> None:
        """Follow the step_index of an indexed topic (one call per message written, with
        its DDS publication sequence number)."""
        try:
            event = self._continuity.observe(topic, data, sequence)
        except SlungSimError:
            return   # not the followed layout (an older contract): not followed
        if event is None or event is IndexEvent.NEXT:
            return
        stream = self._continuity.streams[topic]
        if event is IndexEvent.FIRST and stream.first_index > 0:
            self.get_logger().warning(
                f'{topic}: the bag misses the start of the run (first step_index '
                f'{stream.first_index}; the recorder was not matched before it started)')
        elif event is IndexEvent.GAP:
            logged = self._gaps_logged.get(topic, 0)
            if logged < GAPS_LOGGED:
                self._gaps_logged[topic] = logged + 1
                self.get_logger().warning(
                    f'{topic}: gap in step_index before {stream.last_index} (gap '
                    f'{stream.gaps}; {stream.missing} missing so far)'
                    + (' (further gaps are counted, not logged)'
                       if logged + 1 == GAPS_LOGGED else ''))
        elif event is IndexEvent.SKIP and stream.skips == 1:
            self.get_logger().info(
                f'{topic}: its source published nothing for step_index '
                f'{stream.last_index - stream.skipped}..{stream.last_index - 1} (the next '
                'message it published came next: a source answering only the newest '
                'state skips some in real time; nothing is lost; further skips are counted)')
        elif event is IndexEvent.REVERSAL and topic not in self._reversal_logged:
            self._reversal_logged.add(topic)
            self.get_logger().warning(
                f'{topic}: step_index went back to {stream.last_index}: a second source '
                'on this topic (another run on the domain, an orphaned node) or a '
                'restarted one; the bag mixes them')

    def _check_publishers(self) -> None:
        """Log a second publisher on an indexed topic (once per topic)."""
        for topic in self._continuity.streams:
            if topic in self._several_publishers:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if len(publishers) > 1:
                # A participant is seen before its node names arrive: wait for them, a
                # bounded time, so the warning names the culprits.
                unnamed = any(p.node_name == UNKNOWN_NODE_NAME for p in publishers)
                first_seen = self._unnamed_publishers_since.setdefault(topic,
                                                                       time.monotonic())
                if unnamed and time.monotonic() - first_seen < NODE_NAMES_WAIT_S:
                    continue
                self._several_publishers.add(topic)
                names = ', '.join(sorted(f'{p.node_namespace.rstrip("/")}/{p.node_name}'
                                         for p in publishers))
                self.get_logger().warning(
                    f'{topic} has {len(publishers)} publishers ({names}): two sources '
                    'on one topic, the bag mixes them')

    def _discover(self) -> None:
        self._check_publishers()
        for name, types in self.get_topic_names_and_types():
            if name in self._raw_subscriptions or name in self._refused or not self._wants(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far: the type may still change
            if len(types) > 1:
                self.get_logger().warning(
                    f'topic {name} carries several types {types}; recording {types[0]}')
            self._subscribe(name, types[0], self._subscription_qos(publishers))

    def _subscribe(self, name: str, msgtype: str, qos: QoSProfile) -> None:
        """Subscribe raw to ``name``; the bag gets the topic with its first message, so
        a stream subscribed in advance that never comes leaves no empty topic behind."""
        writer = self.writer
        if writer is None:   # the bag is closed (a discovery after close): nothing to add
            return
        try:
            cls = message_class(msgtype)
            writer.check_topic(name, msgtype)
        except SlungSimError as exc:
            self._refused.add(name)
            self.get_logger().error(f'not recording {name}: {exc}')
            return
        subscription = self._reader.create_subscription(
            cls, name, _never_called, qos, raw=True)
        self._raw_subscriptions[name] = _RecordedTopic(
            name, msgtype, subscription, indexed=self._continuity.follow(name, msgtype))
        self.get_logger().info(f'subscribed to {name} ({msgtype})')

    @staticmethod
    def _subscription_qos(publishers: list[Any]) -> QoSProfile:
        """The project's stream QoS, adapted to what every publisher offers.

        Transient-local when every publisher is (so latched status messages are
        recorded too); best effort when any publisher is (a reliable subscription
        would not match it).
        """
        qos = QoSProfile(history=STREAM_QOS.history, depth=STREAM_QOS.depth,
                         reliability=STREAM_QOS.reliability, durability=STREAM_QOS.durability)
        if all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
               for p in publishers):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        if any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
               for p in publishers):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        return qos

    def _take_all(self) -> tuple[int, int]:
        """Write everything the subscriptions hold; (messages written, of which
        published before ``self._stop_ns``)."""
        writer = self.writer
        if writer is None or self.failure is not None:
            return 0, 0
        # The log time is DDS's reception time (the system clock), or with sim time
        # the ROS clock's now (rclpy's Clock.now() builds a Time object: once a take).
        sim_now_ns = (self.get_clock().now().nanoseconds if self._use_sim_time else None)
        stop_ns = self._stop_ns
        written = before_stop = 0
        for recorded in self._raw_subscriptions.values():
            for data, info in take_waiting(recorded.subscription):
                try:
                    if not recorded.declared:
                        writer.add_topic(recorded.topic, recorded.msgtype)
                        recorded.declared = True
                    writer.write(recorded.topic, info['received_timestamp']
                                 if sim_now_ns is None else sim_now_ns, data)
                except OSError as exc:   # a full disk: the recording stops, said once
                    self._stop_writing(exc)
                    return written, before_stop
                written += 1
                if recorded.indexed:
                    self._observe_index(recorded.topic, data,
                                        info.get('publication_sequence_number'))
                if stop_ns is not None and info['source_timestamp'] <= stop_ns:
                    before_stop += 1
        return written, before_stop

    def _take_and_flush(self) -> None:
        self._take_all()
        if self.writer is None or self.failure is not None:
            return
        try:
            self.writer.flush_if_due()
        except OSError as exc:
            self._stop_writing(exc)

    def drain(self) -> None:
        """At a stop (``runner``): write every message DDS has delivered, and those
        still coming that were published before the stop (module docstring)."""
        self._stop_ns = time.time_ns()
        stopped_s = last_s = last_before_stop_s = time.monotonic()
        while self.writer is not None:
            written, before_stop = self._take_all()
            now_s = time.monotonic()
            if written:
                last_s = now_s
            if before_stop:
                last_before_stop_s = now_s
            if now_s - last_s >= DRAIN_IDLE_S:
                return
            if now_s - stopped_s >= DRAIN_AFTER_STOP_LIMIT_S \
                    and now_s - last_before_stop_s >= DRAIN_IDLE_S:
                self.get_logger().info(
                    f'stopped taking after {DRAIN_AFTER_STOP_LIMIT_S:g} s of messages '
                    f'published after the stop (a source is still running)')
                return
            if not written:
                time.sleep(_DRAIN_POLL_S)

    def _publish_status(self) -> None:
        if self.writer is None:
            return
        self._diagnostics.publish(self._status_array())

    def _status_array(self) -> DiagnosticArray:
        """The status: messages written per topic, the continuity of the indexed ones,
        and ``error`` when writing stopped (level ERROR; WARN for continuity problems)."""
        assert self.writer is not None
        counts = dict(self.writer.message_counts)
        values: dict[str, Any] = {f'messages {topic}': count for topic, count in counts.items()}
        for topic, stream in self._continuity.streams.items():
            if stream.messages:
                values[f'first step_index {topic}'] = stream.first_index
                values[f'gaps {topic}'] = stream.gaps
                values[f'missing {topic}'] = stream.missing
                values[f'reversals {topic}'] = stream.reversals
                values[f'skipped by the source {topic}'] = stream.skipped
        problems = self._continuity.problems()
        message = f'{sum(counts.values())} messages in {self.writer.path}'
        level = DiagnosticStatus.OK
        if problems:
            level = DiagnosticStatus.WARN
            message += '; incomplete: ' + continuity_text(problems)
        if self.failure is not None:
            level = DiagnosticStatus.ERROR
            values['error'] = self.failure
            message = self.failure
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(f'{self.get_name()}: bag', level, message, values)]
        return array

    def destroy_node(self) -> None:
        """Close the bag first: ``runner.run_node`` calls this on every way out."""
        self.close()
        self._reader.destroy_node()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy's Node.destroy_node is unannotated

    def close(self) -> None:
        """Close the bag (idempotent) and report what it holds."""
        if self.writer is None:
            return
        try:
            self.writer.close()
        except OSError as exc:
            report = (f'could not close bag {self.writer.path}: {exc.strerror or exc}; run '
                      f'slung-bag-recover {self.writer.path} once there is space')
        else:
            counts = dict(self.writer.message_counts)
            report = f'closed bag {self.writer.path}: {sum(counts.values())} messages {counts}'
            problems = self._continuity.problems()
            if problems:
                report += '; bag incomplete: ' + continuity_text(problems)
            skips = self._continuity.skips()
            if skips:
                report += '; ' + '; '.join(f'{topic}: {text}' for topic, text in skips.items())
        if self.context.ok():
            self.get_logger().info(report)
        else:  # after a signal the context is gone and /rosout with it
            print(f'[recorder] {report}', file=sys.stderr, flush=True)
        self.writer = None


def continuity_text(problems: dict[str, list[str]]) -> str:
    """``/slung/wall_force 25 missing in 1 gaps; /slung/load_state ...`` in one line."""
    return '; '.join(f'{topic} {", ".join(found)}' for topic, found in problems.items())


_NODES: list[RecorderNode] = []


def _make_node() -> RecorderNode:
    node = RecorderNode()
    _NODES.append(node)
    return node


def main(args: list[str] | None = None) -> None:
    """Console script ``recorder``: spin until SIGINT/SIGTERM, the bag closed in
    ``destroy_node``; a rejected parameter exits with status 2 (see ``runner``), a
    recording stopped by a failed write with :data:`EXIT_RECORDING_FAILED`."""
    status = run_node(_make_node, args)
    if status == 0 and any(node.failure is not None for node in _NODES):
        status = EXIT_RECORDING_FAILED
    sys.exit(status)


if __name__ == '__main__':
    main()
