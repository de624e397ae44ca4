"""``player``: replay a bag into the graph, with its timing, a rate, loop and remapping.

What is played when is decided by ``slung_sim.bag.playback`` (pure); this node opens
the bag, makes one publisher per played topic (QoS from ``slung_sim.ros_common.qos`` by the
recorded topic name), sleeps until each message's time and publishes its recorded
bytes unchanged (with ``mark_playback``, a LoadState's ``source`` byte becomes
SOURCE_PLAYBACK). With ``clock_rate_hz > 0`` it publishes ``/clock`` in bag (log) time,
so nodes with ``use_sim_time`` run on the bag's clock; a ``/clock`` recorded in the bag
is then not replayed (two clocks would fight). Recorded verdicts (/slung/divergence,
and the yaw monitor's /slung/divergence/yaw) are played on ``<topic>/recorded``, never
into a live monitor's topic, unless ``remap`` names the verdict topic itself.

Run: ``ros2 run slung_sim player --ros-args -p bag:=/data/run1 -p rate:=2.0``.
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from slung_sim.bag.playback import (
    CLOCK_TOPIC,
    PlaybackOptions,
    ScheduledMessage,
    parse_remaps,
    pass_duration_s,
    playback_window_ns,
    played_topics,
    schedule_pass,
)
from slung_sim.bag.reader import BagReader
from slung_sim.bag.typestore import project_typestore
from slung_sim.bag.upgrade import MessageUpgrade
from slung_sim.errors import SlungSimError
from slung_sim.nodes.recorder_node import (
    declare_string_array,
    message_class,
    string_array_parameter,
)
from slung_sim.ros_common.parameters import ParameterSpec, declare_parameters, refuse_undeclared
from slung_sim.ros_common.qos import CLOCK_QOS, STATE_QOS, STATUS_QOS, TUNNEL_SPEED_QOS
from slung_sim.ros_common.runner import node_main, request_stop, stop_requested
from slung_sim.topics import (
    DIAGNOSTICS_TOPIC,
    DIVERGENCE_TOPIC,
    DRAG_TOPIC,
    FREESTREAM_SPEED_TOPIC,
    VERDICT_TOPICS,
)

#: Where a recorded verdict topic is played unless ``remap`` says otherwise: a live
#: monitor publishes its verdicts on that topic, and the two must not mix.
RECORDED_SUFFIX: str = '/recorded'
RECORDED_DIVERGENCE_TOPIC: str = DIVERGENCE_TOPIC + RECORDED_SUFFIX


def qos_for_topic(recorded_topic: str) -> QoSProfile:
    """The project's QoS for a recorded topic (status topics are transient-local, as their
    live publishers are: /diagnostics too, or its transient-local readers, the monitor
    and the main job, would not match the player and warn of incompatible QoS)."""
    if recorded_topic in (*VERDICT_TOPICS, DRAG_TOPIC, DIAGNOSTICS_TOPIC):
        return STATUS_QOS
    if recorded_topic == CLOCK_TOPIC:
        return CLOCK_QOS
    if recorded_topic == FREESTREAM_SPEED_TOPIC:   # latched, as the tunnel's publisher is
        return TUNNEL_SPEED_QOS
    return STATE_QOS


def _routing(topics: Any, remap: Mapping[str, str]) -> str:
    """The played topics, each remapped one as ``recorded -> published``."""
    return ', '.join(f'{name} -> {remap[name]}' if name in remap else name
                     for name in sorted(topics))


def _time_msg(nanoseconds: int) -> Time:
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


PLAYER_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('bag', '', read_only=True,
                  description='Bag directory (or one .mcap/.db3 file) to play.'),
    ParameterSpec('rate', 1.0, read_only=True, minimum=1e-3, maximum=1e3,
                  description='Speed factor on the recorded timing; 2 = twice as fast [-].'),
    ParameterSpec('as_fast_as_possible', False, read_only=True,
                  description='Publish back to back, ignoring the recorded timing.'),
    ParameterSpec('start_offset_s', 0.0, read_only=True, minimum=0.0, maximum=1e9,
                  description='Skip this much bag time from the first message [s].'),
    ParameterSpec('duration_s', 0.0, read_only=True, minimum=0.0, maximum=1e9,
                  description='Play this much bag time after the offset; 0 = to the end [s].'),
    ParameterSpec('loop', False, read_only=True,
                  description='Start again after the end, until stopped.'),
    ParameterSpec('mark_playback', False, read_only=True,
                  description='Set source to SOURCE_PLAYBACK in every LoadState played '
                              '(off: the recorded bytes unchanged).'),
    ParameterSpec('clock_rate_hz', 100.0, read_only=True, minimum=0.0, maximum=1e4,
                  description='Rate of /clock in bag time; 0 = no /clock [Hz].'),
    ParameterSpec('start_delay_s', 0.5, read_only=True, minimum=0.0, maximum=3600.0,
                  description='Wait this long before the first message, for discovery [s].'),
    ParameterSpec('wait_timeout_s', 30.0, read_only=True, minimum=0.0, maximum=3600.0,
                  description='Longest wait for wait_for_subscribers, then an error [s].'),
)


class PlayerNode(Node):
    """Publish a bag's messages on their recorded schedule."""

    def __init__(self) -> None:
        super().__init__('player')
        # Every parameter is structural (read-only): rclpy refuses a change with the
        # reason, and a new playback is a new player.
        values = declare_parameters(self, PLAYER_SPECS)
        declare_string_array(self, 'topics', 'Recorded topics to play; unset or empty = all.')
        declare_string_array(self, 'remap', "Topic remappings '/recorded:=/published' "
                             "(quote the list: -p \"remap:=['/a:=/b']\").")
        declare_string_array(self, 'wait_for_subscribers', 'Published topics that must each '
                             'have a subscriber before playing starts.')
        self._values = values
        # Before the bag is opened: a misspelt 'bag' is named as such, not as no bag.
        refuse_undeclared(self)
        remap = parse_remaps(string_array_parameter(self, 'remap'))
        topic_filter = tuple(string_array_parameter(self, 'topics'))
        path = values['bag']
        if not path:
            raise SlungSimError("bag: no bag given; set -p bag:=<bag directory>")
        self.bag = BagReader(path)
        for verdicts in VERDICT_TOPICS:
            if verdicts in self.bag.topics and verdicts not in remap \
                    and (not topic_filter or verdicts in topic_filter):
                # Recorded verdicts never mix with a live monitor's (see the docstring).
                remap[verdicts] = verdicts + RECORDED_SUFFIX
        self.options = PlaybackOptions(
            rate=values['rate'], as_fast_as_possible=values['as_fast_as_possible'],
            start_offset_s=values['start_offset_s'], duration_s=values['duration_s'],
            loop=values['loop'], topics=topic_filter,
            remap=remap, mark_playback=values['mark_playback'])
        self.clock_rate_hz = values['clock_rate_hz']
        topics = played_topics(self.bag.topics, self.options)
        if self.clock_rate_hz > 0.0 and CLOCK_TOPIC in topics:
            if CLOCK_TOPIC in self.options.topics:
                raise SlungSimError('topics: /clock is both recorded and published by the '
                                    'player; set clock_rate_hz:=0.0 to replay the recorded one')
            del topics[CLOCK_TOPIC]
        self.topics = topics
        # Types recorded with an older definition (an older contract) are converted to
        # the installed one, which is all a live subscriber can decode.
        played_types = {info.msgtype for info in topics.values()}
        self.upgrades = {msgtype: MessageUpgrade(msgtype, self.bag.typestore,
                                                 project_typestore())
                         for msgtype in self.bag.outdated_types if msgtype in played_types}
        for msgtype, upgrade in self.upgrades.items():
            self.get_logger().warning(
                f'{path} recorded {msgtype} with an older definition: each message is '
                f'converted to the installed one, with {upgrade.added} not given (NaN '
                f'for a float; docs/interfaces.md)'
                + (f' and {upgrade.dropped} dropped' if upgrade.dropped else ''))
        self.publishers_by_topic: dict[str, Any] = {}
        for name, info in topics.items():
            target = self.options.remap.get(name, name)
            self.publishers_by_topic[target] = self.create_publisher(
                message_class(info.msgtype), target, qos_for_topic(name))
        self.clock_publisher = (self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
                                if self.clock_rate_hz > 0.0 else None)
        self.window_ns = playback_window_ns(self.bag.start_time_ns, self.bag.end_time_ns,
                                            self.options)
        self.get_logger().info(
            f'playing {path}: {_routing(topics, self.options.remap)} at rate '
            f'{self.options.rate}'
            f'{" (as fast as possible)" if self.options.as_fast_as_possible else ""}, '
            f'window {(self.window_ns[1] - self.window_ns[0]) * 1e-9:.3f} s'
            f'{", looping" if self.options.loop else ""}')
        self.timing_errors_s: list[float] = []
        self.published_count = 0
        self._last_clock_wall_s = -np.inf
        self._last_clock_ns = -1
        self._origin_s: float | None = None
        self._wait_topics = string_array_parameter(self, 'wait_for_subscribers')
        # Playback runs in one callback; it looks at the runner's stop flag (SIGINT,
        # SIGTERM) between messages, and ends the spin when it is done.
        self._start_timer = self.create_timer(0.0, self._run_once)

    def _active(self) -> bool:
        """Neither stopped by a signal nor shut down."""
        return self.context.ok() and not stop_requested()

    def _run_once(self) -> None:
        self._start_timer.cancel()
        self.wait_for_subscribers(self._wait_topics, self._values['wait_timeout_s'])
        delay_s = self._values['start_delay_s']
        deadline = time.monotonic() + delay_s
        while self._active() and time.monotonic() < deadline:
            time.sleep(min(0.05, max(deadline - time.monotonic(), 0.0)))
        if self._active():
            self.play()
        self.get_logger().info(self.report())
        # Done or stopped: the runner ends the spin and waits for the acknowledgements.
        request_stop()

    def destroy_node(self) -> None:
        """Close the bag too: ``runner.run_node`` calls this on every way out."""
        self.bag.close()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy's Node.destroy_node is unannotated

    # -- playback ---------------------------------------------------------------------
    def wait_for_subscribers(self, topics: list[str], timeout_s: float) -> None:
        """Block until each topic has a subscriber, or raise after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        for topic in topics:
            while self.count_subscribers(topic) == 0:
                if time.monotonic() > deadline:
                    raise SlungSimError(f'wait_for_subscribers: no subscriber on {topic} '
                                        f'within {timeout_s} s')
                if not self._active():
                    return
                time.sleep(0.02)

    def play(self) -> None:
        """Play the window once, or forever with ``loop``; return when done or stopped."""
        start_ns, stop_ns = self.window_ns
        recorded = list(self.topics)
        pass_offset_s = 0.0
        origin_s = time.monotonic()
        self._origin_s = origin_s
        while self._active():
            messages = self.bag.messages(recorded, start_ns, stop_ns)
            for item in schedule_pass(messages, start_ns, self.options, pass_offset_s,
                                      self.upgrades):
                if not self._wait_until(origin_s, item, pass_offset_s):
                    return
                self._publish(item, origin_s)
            if not self.options.loop:
                break
            pass_offset_s = (time.monotonic() - origin_s if self.options.as_fast_as_possible
                             else pass_offset_s + pass_duration_s(self.window_ns,
                                                                  self.options))

    def _wait_until(self, origin_s: float, item: ScheduledMessage,
                    pass_offset_s: float) -> bool:
        """Sleep until ``item`` is due, ticking /clock meanwhile; False if stopped."""
        target_s = origin_s + item.wall_offset_s
        if self.options.as_fast_as_possible:
            self._tick_clock(item.log_time_ns, time.monotonic())
            return self._active()
        period_s = 1.0 / self.clock_rate_hz if self.clock_publisher is not None else np.inf
        while True:
            now = time.monotonic()
            if not self._active():
                return False
            next_tick_s = self._last_clock_wall_s + period_s
            if next_tick_s <= min(now, target_s):
                bag_ns = self.window_ns[0] + round(
                    (now - origin_s - pass_offset_s) * self.options.rate * 1e9)
                self._tick_clock(min(bag_ns, item.log_time_ns), now, force=True)
                continue
            wake_s = min(target_s, next_tick_s)
            if wake_s <= now:
                return True
            time.sleep(min(wake_s - now, 0.1))

    def _tick_clock(self, bag_ns: int, now_s: float, force: bool = False) -> None:
        if self.clock_publisher is None:
            return
        period_ns = 1e9 / self.clock_rate_hz
        if force or bag_ns - self._last_clock_ns >= period_ns:
            self.clock_publisher.publish(Clock(clock=_time_msg(max(bag_ns, 0))))
            self._last_clock_ns = bag_ns
            self._last_clock_wall_s = now_s

    def _publish(self, item: ScheduledMessage, origin_s: float) -> None:
        self.publishers_by_topic[item.topic].publish(item.data)
        if not self.options.as_fast_as_possible:
            self.timing_errors_s.append(time.monotonic() - (origin_s + item.wall_offset_s))
        self.published_count += 1

    def report(self) -> str:
        """One line: messages played and the timing error percentiles."""
        elapsed_s = time.monotonic() - self._origin_s if self._origin_s is not None else 0.0
        line = f'played {self.published_count} messages in {elapsed_s:.3f} s'
        if self.timing_errors_s:
            errors_ms = np.asarray(self.timing_errors_s) * 1e3
            p50, p99 = np.percentile(errors_ms, [50.0, 99.0])
            line += (f'; timing error p50 {p50:.3f} ms, p99 {p99:.3f} ms, '
                     f'max {errors_ms.max():.3f} ms')
        return line


#: Console script ``player``: exits 0 when the playback is done or stopped by
#: SIGINT/SIGTERM, 2 on a missing or corrupt bag or a bad parameter (see ``runner``).
main = node_main(PlayerNode)


if __name__ == '__main__':
    main()
