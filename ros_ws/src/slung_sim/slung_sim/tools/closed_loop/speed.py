"""``slung-closed-loop --speed-schedule A:B:N --dwell-s D``: the tunnel speed stepped live.

The main job publishes the whole schedule (``modal.live.SpeedSchedule``) on
``/tunnel/freestream_speed`` before the run starts, once every reader is matched: speed k
stamped k D, when it takes effect on graph time (the nodes also start at the first, from
the case file). The simulator and wall_aero get ``follow_tunnel_speed:=true`` and switch
at the first step at or after each stamp, the same step in every run, so a stepped
lockstep run is reproducible. The main job says when graph time reaches each speed,
from the simulator's thinned live copy of the state (``/slung/live/load_state``, every
20th step, best effort: a reader of the full-rate state would slow the loop); the
monitors keep the margin trend and the summary gives their last prediction. No rclpy at
import (the main job is pure until it runs).
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

from slung_sim.errors import SlungSimError
from slung_sim.modal.live import SpeedSchedule
from slung_sim.tools.closed_loop.summary import DivergenceMessage, RunReport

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
    """The schedule, published whole from the main job's node before the run starts,
    and announced as graph time reaches each speed."""

    def __init__(self, node: Any, schedule: SpeedSchedule, say: Callable[[str], None]) -> None:
        from slung_interfaces.msg import FreestreamSpeed, LoadState
        from slung_sim.ros_common import qos
        from slung_sim.topics import FREESTREAM_SPEED_TOPIC, LIVE_LOAD_STATE_TOPIC
        self.schedule = schedule
        self._say = say
        self.index = -1
        self.publisher = node.create_publisher(FreestreamSpeed, FREESTREAM_SPEED_TOPIC,
                                               qos.TUNNEL_SPEED_QOS)
        node.create_subscription(LoadState, LIVE_LOAD_STATE_TOPIC, self._on_state,
                                 qos.VIEWER_STREAM_QOS)

    def publish_schedule(self) -> None:
        """Every speed of the schedule, each stamped with when it takes effect."""
        from slung_sim.ros_common.tunnel_speed import freestream_speed_message
        for index, speed in enumerate(self.schedule.speeds_m_s):
            self.publisher.publish(freestream_speed_message(index * self.schedule.dwell_s,
                                                            speed))
        self._announce(0)

    def _on_state(self, message: Any) -> None:
        time_s = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        index = min(int(time_s // self.schedule.dwell_s), len(self.schedule.speeds_m_s) - 1)
        if index > self.index:
            self._announce(index)

    def _announce(self, index: int) -> None:
        self.index = index
        self._say(f'tunnel speed {self.schedule.speeds_m_s[index]:.4g} m/s from '
                  f't={index * self.schedule.dwell_s:g} s (graph time; speed {index + 1} '
                  f'of {len(self.schedule.speeds_m_s)})')


def publish_to_speed_readers(graph: Any, stepper: SpeedStepper, readers: int,
                             timeout_s: float) -> None:
    """Wait until ``readers`` nodes (the simulator, wall_aero, the monitors, the
    recorder) are matched on the speed topic, publish the schedule, and wait until each
    has acknowledged it: every follower then knows every speed before the first state
    (a speed heard after its stamp would be applied late, at a step that differs from
    run to run)."""
    from rclpy.duration import Duration
    graph.spin_until(lambda: stepper.publisher.get_subscription_count() >= readers,
                     timeout_s, f'{readers} readers of the tunnel speed')
    stepper.publish_schedule()
    if not stepper.publisher.wait_for_all_acked(Duration(seconds=timeout_s)):
        raise SlungSimError(f'the tunnel speed schedule was not acknowledged by its '
                            f'{readers} readers within {timeout_s:g} s')


def margin_line(message: DivergenceMessage) -> str:
    """The margin trend of a DivergenceStatus, in words."""
    identified = message.speeds_identified
    if not math.isfinite(message.predicted_divergence_speed_m_s):
        return f'{identified} speed(s) identified, no prediction (a trend needs three)'
    return (f'predicted divergence speed {message.predicted_divergence_speed_m_s:.4f} m/s '
            f'[{message.predicted_divergence_speed_low_m_s:.4f}, '
            f'{message.predicted_divergence_speed_high_m_s:.4f}] from {identified} speeds; '
            f'margin {message.margin_at_tunnel_speed:.3f} at '
            f'{message.tunnel_speed_m_s:.4g} m/s')


def wait_for_last_dwell(graph: Any, report: RunReport, schedule: SpeedSchedule,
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
