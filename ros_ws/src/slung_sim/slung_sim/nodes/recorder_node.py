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
from rclpy.clock import Clock, ClockType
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
from slung_sim.ros_common.conversions import diagnostic_status
from slung_sim.ros_common.parameters import (
    ParameterSpec,
    declare_parameters,
    install_validation,
    parameter_values,
)
from slung_sim.ros_common.qos import (
    LOAD_STATE_TOPIC,
    STATUS_QOS,
    STREAM_QOS,
    TRACKED_ANGLE_TOPIC,
    WALL_FORCE_TOPIC,
)
from slung_sim.ros_common.runner import node_main, side_publisher
from slung_sim.topics import is_live_copy

#: The recorder's own status (messages written per topic), relative to its name.
STATUS_TOPIC: str = '~/diagnostics'

#: Topics recorded when ``topics`` is empty: every /slung/* topic plus these.
DEFAULT_PREFIX: str = '/slung/'
DEFAULT_EXTRA_TOPICS: tuple[str, ...] = ('/clock', '/diagnostics')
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
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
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
        options = BagWriterOptions(
            storage=values['storage'], compression=values['compression'],
            split_size_bytes=values['split_size_bytes'],
            split_duration_s=values['split_duration_s'],
            flush_interval_s=values['flush_interval_s'])
        refuse_existing(Path(output))
        self.writer: BagWriter | None = BagWriter(output, options)
        self.writer.open()
        try:
            self._start(output, options, values['discovery_period_s'],
                        values['take_period_s'])
            self._diagnostics = side_publisher(self, DiagnosticArray, STATUS_TOPIC,
                                               STATUS_QOS)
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

    def _discover(self) -> None:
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
        try:
            cls = message_class(msgtype)
            self.writer.check_topic(name, msgtype)
        except SlungSimError as exc:
            self._refused.add(name)
            self.get_logger().error(f'not recording {name}: {exc}')
            return
        subscription = self._reader.create_subscription(
            cls, name, _never_called, qos, raw=True)
        self._raw_subscriptions[name] = _RecordedTopic(name, msgtype, subscription)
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
        if writer is None:
            return 0, 0
        # The log time is DDS's reception time (the system clock), or with sim time
        # the ROS clock's now (rclpy's Clock.now() builds a Time object: once a take).
        sim_now_ns = (self.get_clock().now().nanoseconds if self._use_sim_time else None)
        stop_ns = self._stop_ns
        written = before_stop = 0
        for recorded in self._raw_subscriptions.values():
            handle = recorded.subscription.handle
            msg_type = recorded.subscription.msg_type
            while True:
                with handle:
                    taken = handle.take_message(msg_type, True)
                if taken is None:
                    break
                data, info = taken
                if not recorded.declared:
                    writer.add_topic(recorded.topic, recorded.msgtype)
                    recorded.declared = True
                writer.write(recorded.topic, info['received_timestamp'] if sim_now_ns is None
                             else sim_now_ns, data)
                written += 1
                if stop_ns is not None and info['source_timestamp'] <= stop_ns:
                    before_stop += 1
        return written, before_stop

    def _take_and_flush(self) -> None:
        self._take_all()
        if self.writer is not None:
            self.writer.flush_if_due()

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
        values = {f'messages {topic}': count
                  for topic, count in self.writer.message_counts.items()}
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(
            f'{self.get_name()}: bag', DiagnosticStatus.OK,
            f'{sum(values.values())} messages in {self.writer.path}', values)]
        self._diagnostics.publish(array)

    def destroy_node(self) -> None:
        """Close the bag first: ``runner.run_node`` calls this on every way out."""
        self.close()
        self._reader.destroy_node()
        super().destroy_node()

    def close(self) -> None:
        """Close the bag (idempotent) and report what it holds."""
        if self.writer is None:
            return
        self.writer.close()
        counts = dict(self.writer.message_counts)
        report = f'closed bag {self.writer.path}: {sum(counts.values())} messages {counts}'
        if self.context.ok():
            self.get_logger().info(report)
        else:  # after a signal the context is gone and /rosout with it
            print(f'[recorder] {report}', file=sys.stderr, flush=True)
        self.writer = None


#: Console script ``recorder``: spin until SIGINT/SIGTERM, the bag closed in
#: ``destroy_node``; a rejected parameter exits with status 2 (see ``runner``).
main = node_main(RecorderNode)


if __name__ == '__main__':
    main()
