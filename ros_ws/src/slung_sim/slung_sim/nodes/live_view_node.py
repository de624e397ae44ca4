"""``live_view``: serve the graph's topics to Foxglove over its WebSocket protocol.

    ros2 run slung_sim live_view [--ros-args -p port:=8765 -p topics:='/slung/*']

then, in Foxglove, Open connection > Foxglove WebSocket > ``ws://127.0.0.1:8765`` and
import the layout ``share/slung_sim/config/slung_live_view.json``.

The server is the Foxglove SDK's (``foxglove.start_server``), in this process. Every
selected topic that has a publisher in the graph (polled every ``discovery_period_s``,
so the bridge and the graph may start in any order) is advertised as a channel with
its type's ``ros2msg`` schema, read from the installed ``.msg`` files
(``slung_sim.liveview.schemas``); Foxglove decodes LoadState, WallForce,
DivergenceStatus, TrackedAngle, DragEstimate, /diagnostics and sensor_msgs/Image from it.

It never slows the loop it watches:

- a topic is subscribed only while some viewer subscribes to its channel, so with no
  viewer (or one that left) the bridge is not a reader of anything;
- the 1 kHz streams are read from their thinned copies while the simulator and
  wall_aero publish them (``/slung/live/load_state`` and ``/slung/live/wall_force``,
  every ``live_view_period_steps``-th message, 50 Hz by default; served under the
  full-rate names, so the layout is the same): a reader of the full-rate topic costs
  the loop's publisher a delivery at every step, on its critical path. A source with no
  copy (a bag being played, vision) is read at its own rate;
- a subscription is raw (the CDR bytes DDS delivers are forwarded, never decoded) and,
  on a stream, best effort and shallow (``qos.VIEWER_STREAM_QOS``): the graph's writers
  never wait for, or resend to, the bridge, and a starved bridge skips to the newest;
- the subscriptions belong to a second node that no executor spins: every
  ``poll_period_s`` a thread of the bridge's own takes what has arrived and forwards
  it, so the bridge wakes 50 times a second however fast the loop runs (a callback per
  message cost ~0.45 ms of CPU each on the test machine, as much as a step of the loop;
  a wake-up of the rclpy executor for a timer ~0.34 ms, against ~13 us a message
  forwarded: hence a plain thread, not a timer);
- handing a message to the SDK never blocks: the SDK queues up to
  ``message_backlog_size`` messages per viewer and drops the oldest for a viewer that
  does not read;
- every thread of the bridge runs under SCHED_IDLE (``idle_priority``) and
  ``nice_increment`` nicer than it was started: it runs on CPU nothing else wants, and a
  waking loop process preempts it at once (the lockstep loop is bound by the latency of
  its wake-ups, which a normal-priority bridge, however nice, delayed).

Every channel is logged on one clock, the run's (``slung_sim.liveview.run_clock``): a
state, force, verdict, tracked angle or image at its header stamp (the simulation
time, the frame time; 0 included), anything else (``/diagnostics``, whose publishers
stamp different clocks, and types without a stamp) at the latest such stamp (0 before
the first, while a viewer subscribes to such a channel; else the node's clock); so a
run replayed through the player looks as it did live. The server advertises the
``time`` capability and broadcasts that run time, so a viewer follows the run's time.

Viewers connect to a gateway (``slung_sim.liveview.gateway``) in front of the SDK's
server, which listens on a private loopback port: it accepts the subprotocol
``foxglove.sdk.v1`` and its older name ``foxglove.websocket.v1``, never lets a
connection that does not complete its handshake reach the SDK, and at the stop closes
every viewer with close code 1001 within about 2 s, whatever the viewers do.
SIGINT and SIGTERM stop it with exit status 0 (``slung_sim.ros_common.runner``).
"""
from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import foxglove
from foxglove.websocket import Capability, ServerListener, WebSocketServer
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from slung_sim.errors import SlungSimError
from slung_sim.liveview.gateway import ViewerGateway
from slung_sim.liveview.layout import LAYOUT_FILE_NAME
from slung_sim.liveview.run_clock import RunClock, is_clocked
from slung_sim.liveview.schemas import MessageSchema, ros2msg_schema
from slung_sim.liveview.selection import DEFAULT_TOPICS, TopicSelection
from slung_sim.nodes.recorder_node import message_class
from slung_sim.ros_common import qos
from slung_sim.ros_common.executors import CrossThreadCall
from slung_sim.ros_common.parameters import ParameterSpec, declare_parameters
from slung_sim.ros_common.runner import node_main
from slung_sim.topics import LIVE_SOURCES, is_live_copy

LIVE_VIEW_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('host', '127.0.0.1', read_only=True,
                  description='Address the WebSocket server binds to: 127.0.0.1 serves '
                              'this machine only; 0.0.0.0 opens it to the network.'),
    ParameterSpec('port', 8765, read_only=True, minimum=0, maximum=65535,
                  description='TCP port of the WebSocket server; 0 = any free port, '
                              'printed at start [-].'),
    ParameterSpec('topics', DEFAULT_TOPICS, read_only=True,
                  description='Topics served: absolute names or shell-style patterns '
                              '(* matches across /), separated by commas or spaces.'),
    ParameterSpec('discovery_period_s', 0.5, read_only=True, minimum=0.01, maximum=60.0,
                  description='How often the graph is polled for new topics, on the '
                              'steady clock [s].'),
    ParameterSpec('poll_period_s', 0.02, read_only=True, minimum=0.001, maximum=1.0,
                  description='How often what arrived for the viewers is taken and '
                              'forwarded, on the steady clock; a stream queues 100 '
                              'messages, so at 1 kHz up to 0.1 s loses none [s].'),
    ParameterSpec('message_backlog_size', 1024, read_only=True, minimum=1,
                  maximum=1_000_000,
                  description='Messages queued per viewer; a viewer that does not read '
                              'loses the oldest [-].'),
    ParameterSpec('max_rate_hz', 0.0, read_only=True, minimum=0.0, maximum=1e6,
                  description='Most messages forwarded per topic per second of message '
                              'time (a 1 kHz state at 100 Hz keeps every 10th); 0 = every '
                              'message [1/s].'),
    ParameterSpec('idle_priority', True, read_only=True,
                  description='Run every thread of the bridge under SCHED_IDLE: only on CPU '
                              'no other process wants, and never delaying a waking loop '
                              'process (the lockstep loop is bound by its wake-up latency).'),
    ParameterSpec('nice_increment', 10, read_only=True, minimum=0, maximum=19,
                  description='Added to the niceness the bridge starts with (as the loop '
                              'it watches does), for every thread of the bridge, so a busy '
                              'machine serves the loop first; 0 = same priority; the sum is '
                              'capped at 19 [-].'),)


def lower_priority(increment: int, idle: bool) -> str:
    """Add ``increment`` to the niceness of every thread of this process and, if
    ``idle``, put each under SCHED_IDLE (Linux keeps both per thread, and a thread
    started later inherits its creator's); return what the main thread runs at."""
    target = min(os.getpriority(os.PRIO_PROCESS, 0) + increment, 19)
    idle = idle and hasattr(os, 'SCHED_IDLE')
    try:
        thread_ids = [int(tid) for tid in os.listdir('/proc/self/task')]
    except OSError:
        thread_ids = [0]
    for thread_id in thread_ids:
        try:
            if os.getpriority(os.PRIO_PROCESS, thread_id) < target:
                os.setpriority(os.PRIO_PROCESS, thread_id, target)
            if idle:
                os.sched_setscheduler(thread_id, os.SCHED_IDLE, os.sched_param(0))
        except OSError:
            pass  # a thread that ended meanwhile
    policy = ('SCHED_IDLE' if idle and os.sched_getscheduler(0) == os.SCHED_IDLE
              else 'SCHED_OTHER')
    return f'{policy}, niceness {os.getpriority(os.PRIO_PROCESS, 0)}'



def viewer_qos(publishers: list[Any]) -> QoSProfile:
    """The bridge's QoS for a topic, given its publishers' offered profiles.

    A latched status (every publisher transient local) gets ``qos.VIEWER_STATUS_QOS``,
    so a late viewer gets the latest verdict; anything else ``qos.VIEWER_STREAM_QOS``.
    """
    if publishers and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          and p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                          for p in publishers):
        return qos.VIEWER_STATUS_QOS
    return qos.VIEWER_STREAM_QOS


#: Most messages taken from one subscription per poll (its queue holds 100).
MAX_BATCH: int = 1000


def _never_called(data: bytes) -> None:
    """The readers' callback: the readers' node is never spun, so no executor calls it."""


class _ViewerSubscriptions(ServerListener):
    """Counts viewers' subscriptions per channel, as the SDK's server reports them (on
    its own thread), and wakes the executor so the node follows them."""

    def __init__(self, wake: Callable[[], None]) -> None:
        self._wake = wake
        self._lock = threading.Lock()
        self._counts: dict[int, int] = {}
        self._closed = False

    # foxglove.websocket.ServerListener
    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._change(channel.id, +1)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self._change(channel.id, -1)

    def _change(self, channel_id: int, delta: int) -> None:
        with self._lock:
            if self._closed:
                return
            self._counts[channel_id] = max(self._counts.get(channel_id, 0) + delta, 0)
            self._wake()

    def count(self, channel_id: int) -> int:
        with self._lock:
            return self._counts.get(channel_id, 0)

    def close(self) -> None:
        """No more wake-ups (before the node goes)."""
        with self._lock:
            self._closed = True


@dataclass
class ForwardedTopic:
    """One served topic: its channel, and its subscription while a viewer wants it."""

    topic: str
    msgtype: str
    schema: MessageSchema
    channel: foxglove.Channel
    subscription: Subscription | None = None
    #: The topic subscribed to: ``topic``, or its thinned live copy while one is published.
    source: str = ''
    #: Hands one message to the channel (set when the subscription is made).
    forward: Callable[[bytes], None] = _never_called
    forwarded: int = 0
    last_log_ns: int = field(default=-(2 ** 62))


class LiveViewNode(Node):
    """The Foxglove bridge; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('live_view')
        values = declare_parameters(self, LIVE_VIEW_SPECS)
        self._selection = TopicSelection.parse(values['topics'])
        self._min_interval_ns = (int(1e9 / values['max_rate_hz'])
                                 if values['max_rate_hz'] > 0.0 else 0)
        self._topics: dict[str, ForwardedTopic] = {}
        self._refused: set[str] = set()
        # One clock for every channel's log time, and the viewers' time (broadcast).
        clock = self.get_clock()
        #: Whether a viewer subscribes to a channel stamped with the run's time: then
        #: the run's time is 0 until its first message, else the node's clock.
        self._serving_clocked = False
        self._run_clock = RunClock(
            lambda: 0 if self._serving_clocked else clock.now().nanoseconds)
        self._broadcast_ns: int | None = None
        self._poll_period_s: float = values['poll_period_s']
        # The poll thread takes from the subscriptions while the executor's thread makes
        # and destroys them: the lock keeps a subscription alive while it is taken from.
        self._subscriptions_lock = threading.Lock()
        self._polling = threading.Event()      # set while some subscription exists
        self._stopping = threading.Event()
        self._poll_thread: threading.Thread | None = None
        # Holds the subscriptions; never spun (see the module docstring).
        self._readers = Node(f'{self.get_name()}_readers', namespace=self.get_namespace(),
                             context=self.context, start_parameter_services=False)
        self._wake = CrossThreadCall(self, self._follow_viewers)
        self._viewers = _ViewerSubscriptions(self._wake.request)
        self._foxglove_context = foxglove.Context()
        address = f'ws://{values["host"]}:{values["port"]}'
        self._server: WebSocketServer | None = None
        self._gateway: ViewerGateway | None = None
        try:
            # The SDK's server on a private loopback port, the gateway in front of it
            # on the public one (slung_sim.liveview.gateway: both subprotocol names, a
            # stop that returns whatever viewers do, a close code).
            self._server = foxglove.start_server(
                name='slung-load tunnel lab', host='127.0.0.1', port=0,
                capabilities=[Capability.Time],
                server_listener=self._viewers, context=self._foxglove_context,
                message_backlog_size=values['message_backlog_size'])
            self._gateway = ViewerGateway(values['host'], values['port'], self._server.port)
        except (RuntimeError, ValueError, OSError) as exc:
            if self._server is not None:
                self._stop_server()
            raise SlungSimError(f'live_view: cannot serve on {address}: {exc}') from exc
        self._address = f'ws://{values["host"]}:{self._gateway.port}'
        self._discovery_timer = self.create_timer(
            values['discovery_period_s'], self._discover,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        priority = lower_priority(values['nice_increment'], values['idle_priority'])
        # Started after lower_priority: it inherits the main thread's scheduling.
        self._poll_thread = threading.Thread(target=self._poll_loop, name='live_view_poll',
                                             daemon=True)
        self._poll_thread.start()
        self._discover()
        self.get_logger().info(
            f'serving {", ".join(self._selection.patterns)} on {self._address} '
            f'(Foxglove: Open connection > Foxglove WebSocket; {priority}); '
            f'layout: {layout_path()}')

    @property
    def address(self) -> str:
        """The WebSocket URL viewers connect to (with the port actually bound)."""
        return self._address

    # -- graph -----------------------------------------------------------------------
    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._topics or name in self._refused or is_live_copy(name) \
                    or not self._selection.matches(name):
                continue
            if not self.get_publishers_info_by_topic(name):
                continue  # only subscribers so far: the type may still change
            if len(types) > 1:
                self.get_logger().warning(f'{name} carries several types {types}; '
                                          f'serving {types[0]}')
            self._advertise(name, types[0])
        # A thinned copy that appeared (a simulator started) or went (a bag plays now).
        if any(f.subscription is not None and f.source != self._source(f.topic)
               for f in self._topics.values()):
            self._follow_viewers()

    def _source(self, topic: str) -> str:
        """What to subscribe to for ``topic``: its thinned live copy while one is
        published (``slung_sim.topics.LIVE_SOURCES``), else the topic itself."""
        live = LIVE_SOURCES.get(topic)
        if live is not None and self.get_publishers_info_by_topic(live):
            return live
        return topic

    def _advertise(self, topic: str, msgtype: str) -> None:
        try:
            message_class(msgtype)   # the raw subscription needs the Python type
            schema = ros2msg_schema(msgtype)
        except SlungSimError as exc:
            self._refused.add(topic)
            self.get_logger().error(f'not serving {topic}: {exc}')
            return
        channel = foxglove.Channel(
            topic, message_encoding='cdr', context=self._foxglove_context,
            schema=foxglove.Schema(name=schema.name, encoding='ros2msg',
                                   data=schema.text.encode('utf-8')))
        self._topics[topic] = ForwardedTopic(topic, msgtype, schema, channel)
        self.get_logger().info(f'advertised {topic} ({msgtype})')
        self._follow_viewers()

    # -- viewers ---------------------------------------------------------------------
    def _follow_viewers(self) -> None:
        """Subscribe to the topics some viewer wants, and leave the others."""
        with self._subscriptions_lock:
            self._follow_viewers_locked()
            if any(f.subscription is not None for f in self._topics.values()):
                self._polling.set()
            else:
                self._polling.clear()

    def _follow_viewers_locked(self) -> None:
        self._serving_clocked = any(
            self._viewers.count(f.channel.id()) > 0
            and is_clocked(f.msgtype, f.schema.stamped) for f in self._topics.values())
        for forwarded in self._topics.values():
            wanted = self._viewers.count(forwarded.channel.id()) > 0
            source = self._source(forwarded.topic) if wanted else ''
            if forwarded.subscription is not None and wanted and source != forwarded.source:
                self._readers.destroy_subscription(forwarded.subscription)
                forwarded.subscription = None
            if wanted and forwarded.subscription is None:
                profile = viewer_qos(self.get_publishers_info_by_topic(source))
                forwarded.subscription = self._readers.create_subscription(
                    message_class(forwarded.msgtype), source, _never_called,
                    profile, raw=True)
                forwarded.source = source
                forwarded.forward = self._forwarder(forwarded)
                self.get_logger().info(
                    f'a viewer subscribed to {forwarded.topic}'
                    + (f' (served from its thinned copy {source})' if source != forwarded.topic
                       else ''))
            elif not wanted and forwarded.subscription is not None:
                self._readers.destroy_subscription(forwarded.subscription)
                forwarded.subscription = None
                self.get_logger().info(f'no viewer on {forwarded.topic} any more '
                                       f'({forwarded.forwarded} messages forwarded)')

    def _poll_loop(self) -> None:
        """The poll thread: every ``poll_period_s`` (steady clock), while some viewer
        subscribes, forward what has arrived; ends when the node is destroyed."""
        next_poll = time.monotonic()
        while not self._stopping.is_set():
            if not self._polling.wait(timeout=0.5):
                next_poll = time.monotonic()
                continue
            next_poll += self._poll_period_s
            delay = next_poll - time.monotonic()
            if delay < 0.0:     # starved (SCHED_IDLE on a busy machine): no catching up
                next_poll, delay = time.monotonic(), 0.0
            if self._stopping.wait(delay):
                return
            self._poll()

    def _poll(self) -> None:
        """Forward what has arrived on every subscription (a bounded batch each)."""
        with self._subscriptions_lock:
            for forwarded in list(self._topics.values()):
                subscription = forwarded.subscription
                if subscription is None:
                    continue
                with subscription.handle:
                    for _ in range(MAX_BATCH):
                        taken = subscription.handle.take_message(subscription.msg_type,
                                                                 True)
                        if taken is None:
                            break
                        forwarded.forward(taken[0])
            run_ns = self._run_clock.latest_ns
            server = self._server
            if run_ns is not None and run_ns != self._broadcast_ns and server is not None:
                self._broadcast_ns = run_ns
                server.broadcast_time(run_ns)   # the viewers follow the run's time

    def _forwarder(self, forwarded: ForwardedTopic) -> Callable[[bytes], None]:
        channel = forwarded.channel
        clocked = is_clocked(forwarded.msgtype, forwarded.schema.stamped)
        run_clock = self._run_clock
        min_interval_ns = self._min_interval_ns

        def forward(data: bytes) -> None:
            log_ns = run_clock.log_time_ns(data, clocked)
            if min_interval_ns and 0 <= log_ns - forwarded.last_log_ns < min_interval_ns:
                return
            forwarded.last_log_ns = log_ns
            forwarded.forwarded += 1
            channel.log(data, log_time=log_ns)

        return forward

    def _stop_server(self) -> None:
        server, self._server = self._server, None
        if server is not None and not _stop_sdk_server(server):
            print(f'[live_view] the SDK server did not stop within '
                  f'{SERVER_STOP_TIMEOUT_S} s; exiting anyway', flush=True)

    def destroy_node(self) -> None:
        """Stop the server first: ``runner.run_node`` calls this on every way out."""
        self._viewers.close()
        self._wake.close()
        self._stopping.set()
        if self._poll_thread is not None:
            self._poll_thread.join(timeout=5.0)
        if self._gateway is not None:
            closed = self._gateway.stop()
            self._gateway = None
            if closed:
                print(f'[live_view] closed {closed} viewer connection(s)', flush=True)
        if self._server is not None:
            self._stop_server()
            counts = {t.topic: t.forwarded for t in self._topics.values() if t.forwarded}
            print(f'[live_view] stopped serving {self._address}; messages forwarded: '
                  f'{counts}', flush=True)
        self._readers.destroy_node()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy's Node.destroy_node is unannotated


#: Longest wait for the SDK's server to stop [s]; past it the process goes on (the
#: gateway has closed every viewer already, so this is a safety net, not the rule).
SERVER_STOP_TIMEOUT_S: float = 0.5


def _stop_sdk_server(server: WebSocketServer, timeout_s: float = SERVER_STOP_TIMEOUT_S,
                     ) -> bool:
    """Stop the SDK's server from a thread of its own, waiting ``timeout_s`` at most;
    return whether it stopped in time."""
    thread = threading.Thread(target=server.stop, name='live_view_sdk_stop', daemon=True)
    thread.start()
    thread.join(timeout_s)
    return not thread.is_alive()


def layout_path() -> Path:
    """The installed layout file (the source tree's when the package is not installed)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('slung_sim')) / 'config' / LAYOUT_FILE_NAME
    except (ImportError, LookupError, ValueError):
        from slung_sim.liveview.layout import SOURCE_LAYOUT_FILE
        return SOURCE_LAYOUT_FILE


#: Console script ``live_view``: serve until SIGINT/SIGTERM (exit status 0); a rejected
#: parameter or a port in use exits with status 2 and one line (see ``runner``).
main = node_main(LiveViewNode)


if __name__ == '__main__':
    main()
