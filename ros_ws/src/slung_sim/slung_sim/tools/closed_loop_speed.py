"""``slung-closed-loop --speed-schedule A:B:N --dwell-s D``: the tunnel speed stepped live.

The main job publishes the schedule (``modal.live.SpeedSchedule``) on
``/tunnel/freestream_speed`` on graph time: the first speed before the run starts (the
nodes also start at it, from the case file), then speed k once the graph's time reaches
k D, stamped k D. It reads graph time from the simulator's thinned live copy of the
state (``/slung/live/load_state``, every 20th step, best effort: a reader of the
full-rate state would slow the loop). The simulator and wall_aero get
``follow_tunnel_speed:=true``; the monitors keep the margin trend and the summary
gives their last prediction. No rclpy at import (the main job is pure until it runs).
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

from slung_sim.errors import SlungSimError
from slung_sim.modal.live import SpeedSchedule

#: The followers' flag, given on the command line of the simulator and wall_aero.
FOLLOW_ARGUMENTS: tuple[str, ...] = ('-p', 'follow_tunnel_speed:=true')
#: Longest wait for the monitor's identification of the last speed, after the run [s].
LAST_DWELL_TIMEOUT_S: float = 60.0


def add_speed_arguments(parser: argparse.ArgumentParser) -> None:
    """``--speed-schedule`` and ``--dwell-s``."""
    parser.add_argument('--speed-schedule', default=None, metavar='A:B:N',
                        help='step the tunnel speed: N speeds from A to B m/s, --dwell-s '
                             'each, on /tunnel/freestream_speed (the simulator and '
                             'wall_aero follow it, the monitor predicts the divergence '
                             'speed); the run lasts the schedule unless --duration-s')
    parser.add_argument('--dwell-s', type=float, default=None, metavar='D',
                        help='--speed-schedule: each speed held D s of graph time '
                             '(default 20)')
    parser.add_argument('--initial-angle-deg', type=float, default=None, metavar='DEG',
                        help='the swing at t = 0 [deg] (default: the preset\'s); a '
                             'stepped run starts from a small one, as a sweep does')


def checked_schedule(args: argparse.Namespace) -> SpeedSchedule | None:
    """The schedule the flags ask for (None: no stepping); SlungSimError with the reason
    (one ``error:`` line, exit status 2)."""
    if args.speed_schedule is None:
        if args.dwell_s is not None:
            raise SlungSimError('--dwell-s needs --speed-schedule')
        return None
    return SpeedSchedule.parse(args.speed_schedule, 20.0 if args.dwell_s is None
                               else args.dwell_s)


class SpeedStepper:
    """The schedule, published from the main job's node as graph time passes."""

    def __init__(self, node: Any, schedule: SpeedSchedule, say: Callable[[str], None]) -> None:
        from slung_interfaces.msg import FreestreamSpeed, LoadState
        from slung_sim.ros_common import qos
        self.schedule = schedule
        self._say = say
        self.index = -1
        self.publisher = node.create_publisher(FreestreamSpeed, qos.FREESTREAM_SPEED_TOPIC,
                                               qos.TUNNEL_SPEED_QOS)
        node.create_subscription(LoadState, qos.LIVE_LOAD_STATE_TOPIC, self._on_state,
                                 qos.VIEWER_STREAM_QOS)
        self._publish(0)

    def _on_state(self, message: Any) -> None:
        time_s = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        index = min(int(time_s // self.schedule.dwell_s), len(self.schedule.speeds_m_s) - 1)
        if index > self.index:
            self._publish(index)

    def _publish(self, index: int) -> None:
        from slung_sim.ros_common.tunnel_speed import freestream_speed_message
        self.index = index
        stamp_s = index * self.schedule.dwell_s
        speed = self.schedule.speeds_m_s[index]
        self.publisher.publish(freestream_speed_message(stamp_s, speed))
        self._say(f'tunnel speed {speed:.4g} m/s from t={stamp_s:g} s (graph time; speed '
                  f'{index + 1} of {len(self.schedule.speeds_m_s)})')


def wait_for_speed_readers(graph: Any, stepper: SpeedStepper, readers: int,
                           timeout_s: float) -> None:
    """Wait until ``readers`` nodes (the simulator, wall_aero, the monitors, the
    recorder) are matched on the speed topic: each then has the first speed, latched,
    before the first state (a monitor that heard it late would start its trend late)."""
    graph.spin_until(lambda: stepper.publisher.get_subscription_count() >= readers,
                     timeout_s, f'{readers} readers of the tunnel speed')


def margin_line(message: Any) -> str:
    """The margin trend of a DivergenceStatus, in words."""
    identified = message.speeds_identified
    if not math.isfinite(message.predicted_divergence_speed_m_s):
        return f'{identified} speed(s) identified, no prediction (a trend needs three)'
    return (f'predicted divergence speed {message.predicted_divergence_speed_m_s:.4f} m/s '
            f'[{message.predicted_divergence_speed_low_m_s:.4f}, '
            f'{message.predicted_divergence_speed_high_m_s:.4f}] from {identified} speeds; '
            f'margin {message.margin_at_tunnel_speed:.3f} at '
            f'{message.tunnel_speed_m_s:.4g} m/s')


def wait_for_last_dwell(graph: Any, report: Any, schedule: SpeedSchedule,
                        say: Callable[[str], None]) -> None:
    """Wait until the monitor has identified (or given up on) every speed of the
    schedule: its last one is identified once the run's end reaches it."""
    wanted = len(schedule.speeds_m_s)

    def settled() -> bool:
        monitor = report.monitor
        return int(monitor.get('speeds_identified', 0)) \
            + int(monitor.get('margin_failures', 0)) >= wanted

    try:
        graph.spin_until(settled, LAST_DWELL_TIMEOUT_S,
                         f'the monitor to identify all {wanted} speeds')
    except SlungSimError as exc:
        say(f'warning: {exc}; the summary has the speeds identified so far')
