"""The tunnel speed topic in the nodes: the message, and following it.

``/tunnel/freestream_speed`` carries ``FreestreamSpeed`` (docs/interfaces.md): the speed
[m/s] and, in its stamp, when it took effect on the graph clock. The simulator and
wall_aero follow it when their ``follow_tunnel_speed`` parameter is true
(:data:`FOLLOW_SPEC`), through :class:`TunnelSpeedFollower`; ``slung-closed-loop
--speed-schedule`` publishes it; the monitor reads it. The checks are pure
(``slung_sim.tunnel_speed``).
"""
from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import TYPE_CHECKING

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from slung_interfaces.msg import DivergenceStatus, FreestreamSpeed
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (
    TUNNEL_FRAME_ID,
    seconds_from_stamp,
    stamp_from_seconds,
)
from slung_sim.ros_common.parameters import ParameterSpec
from slung_sim.topics import FREESTREAM_SPEED_TOPIC
from slung_sim.tunnel_speed import SpeedFollowing, refusal_line, speed_refusal

if TYPE_CHECKING:   # not imported by the followers: the trend's modules load scipy's fits
    from slung_sim.modal.live import MarginStatus

#: The followers' switch (the simulator's and wall_aero's).
FOLLOW_SPEC = ParameterSpec(
    'follow_tunnel_speed', False, read_only=True,
    description='Follow /tunnel/freestream_speed: each speed it gets replaces '
                'freestream_speed_m_s from the first step at or after its stamp (or '
                'on arrival, if that is later; a NaN, infinite or '
                'non-positive one is refused with one line and the old speed kept); '
                'false: the parameter\'s speed throughout, the topic unread [-].')


def freestream_speed_message(stamp_s: float, speed_m_s: float) -> FreestreamSpeed:
    """A FreestreamSpeed of ``speed_m_s`` [m/s] in force from ``stamp_s`` [s]."""
    message = FreestreamSpeed(speed_m_s=float(speed_m_s))
    message.header.stamp = stamp_from_seconds(stamp_s)
    message.header.frame_id = TUNNEL_FRAME_ID
    return message


def freestream_speed_fields(message: FreestreamSpeed) -> tuple[float, float]:
    """(when it took effect [s], speed [m/s]) of a FreestreamSpeed."""
    return seconds_from_stamp(message.header.stamp), float(message.speed_m_s)


class TunnelSpeedFollower:
    """A node's subscription to the tunnel speed, applied at the stamps of its steps.

    The node calls :meth:`advance` with the time of each step (the simulator with its
    state's, wall_aero with the state it answers); ``apply(stamp_s, speed_m_s)`` is
    called before the step at which the speed in force changes (which step:
    :class:`slung_sim.tunnel_speed.SpeedFollowing`). A refused speed is one warning line;
    the speed in force stays.

    Parameters
    ----------
    node : Node
    speed_m_s : float
        The speed in force at the start (the node's parameter) [m/s].
    apply : callable
    lock : context manager, optional
        Held while a speed is taken in from the executor (the simulator's loop lock: its
        real-time loop advances from another thread).
    """

    def __init__(self, node: Node, speed_m_s: float,
                 apply: Callable[[float, float], None],
                 lock: AbstractContextManager[object] | None = None) -> None:
        self.following = SpeedFollowing(speed_m_s)
        self.refused = 0
        self.followed = 0
        self._node = node
        self._apply = apply
        self._lock = lock if lock is not None else nullcontext()
        # No QoS-event handlers: each is one more waitable in every wait of a hot loop
        # (runner.side_publisher).
        node.create_subscription(
            FreestreamSpeed, FREESTREAM_SPEED_TOPIC, self._on_speed,
            qos.TUNNEL_SPEED_QOS,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        node.get_logger().info(f'following the tunnel speed on {FREESTREAM_SPEED_TOPIC} '
                               f'(now {speed_m_s:.6g} m/s)')

    @property
    def speed_m_s(self) -> float:
        """The speed applied [m/s]."""
        return self.following.speed_m_s

    def advance(self, time_s: float) -> None:
        """The node's next step is at ``time_s`` [s]: apply the speed in force there."""
        change = self.following.advance(time_s)
        if change is not None:
            self.followed += 1
            self._apply(*change)

    def _on_speed(self, message: FreestreamSpeed) -> None:
        stamp_s, speed_m_s = freestream_speed_fields(message)
        reason = speed_refusal(speed_m_s)
        if reason is not None:
            self.refused += 1
            self._node.get_logger().warning(refusal_line(
                self._node.get_name(), stamp_s, speed_m_s, reason, self.speed_m_s))
            return
        with self._lock:
            if stamp_s > self.following.time_s:
                self._node.get_logger().info(
                    f'tunnel speed {speed_m_s:.6g} m/s scheduled from t={stamp_s:.6g} s')
            change = self.following.hear(stamp_s, speed_m_s)
            if change is not None:
                self.followed += 1
                self._apply(*change)


def fill_margin_fields(message: DivergenceStatus, status: MarginStatus,
                       margin_warning: float) -> None:
    """DivergenceStatus' margin-trend fields (the last ones) from the monitor's trend."""
    message.tunnel_speed_m_s = status.tunnel_speed_m_s
    message.predicted_divergence_speed_m_s = status.predicted_m_s
    message.predicted_divergence_speed_low_m_s = status.low_m_s
    message.predicted_divergence_speed_high_m_s = status.high_m_s
    message.margin_at_tunnel_speed = status.margin
    message.margin_warning = float(margin_warning)
    message.speeds_identified = status.speeds_identified
    message.trend_speeds_m_s = list(status.trend_speeds_m_s)
    message.trend_values = list(status.trend_values)


def margin_text(status: MarginStatus) -> str:
    """``predicted divergence 3.51 m/s [3.48, 3.55] from 4 speeds; margin 0.151 at 2.98
    m/s``, or what there is so far."""
    if status.speeds_identified == 0 or status.predicted_m_s != status.predicted_m_s:
        return (f'{status.speeds_identified} speed(s) identified, no prediction yet (a '
                f'trend needs three)')
    return (f'predicted divergence {status.predicted_m_s:.4g} m/s [{status.low_m_s:.4g}, '
            f'{status.high_m_s:.4g}] from {status.speeds_identified} speeds; margin '
            f'{status.margin:.3f} at {status.tunnel_speed_m_s:.4g} m/s')
