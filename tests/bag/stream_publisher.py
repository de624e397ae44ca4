"""A test-owned publisher process for the recorder and player tests and the benchmark.

Usage::

    python stream_publisher.py stream --rate-hz 1000 --count 5000
    python stream_publisher.py samples --count 3 --seed s1

``stream`` publishes ``count`` LoadState messages on /slung/load_state and as many
WallForce on /slung/wall_force at ``rate_hz``, step_index = 0, 1, ..., with stamps
``STREAM_T0_S + step / rate_hz`` and field values from ``stream_values`` (so a test can
rebuild what was sent). ``samples`` publishes ``count`` samples of every project
message (``message_samples.sample_message`` with seed ``<seed>/<k>``) on
/slung/sample/<Name>. Both wait until every topic has ``--subscribers`` subscribers,
log ``publishing ...`` when they have, ``published <n>`` when done, wait for every
acknowledgement and spin until SIGINT.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim'))
from message_samples import PROJECT_MESSAGES, message_class, sample_message

from slung_sim.ros_common.qos import LOAD_STATE_TOPIC, STATE_QOS, WALL_FORCE_TOPIC

#: Stamp of step 0 [s].
STREAM_T0_S: float = 1000.0
SAMPLE_TOPIC_PREFIX: str = '/slung/sample/'


def stream_values(step: int, rate_hz: float) -> dict[str, float]:
    """The field values of stream step ``step`` (the test computes the same)."""
    t = step / rate_hz
    return {
        'swing_angle_rad': 0.2 * math.sin(2.0 * math.pi * 0.7 * t),
        'centre_position_m.y': 1.5 * math.sin(0.2 * math.sin(2.0 * math.pi * 0.7 * t)),
        'lateral_force_n': 3.0 * math.cos(2.0 * math.pi * 0.7 * t),
    }


def _wait_for_subscribers(node, publishers, count: int) -> None:
    while rclpy.ok() and any(p.get_subscription_count() < count for p in publishers):
        time.sleep(0.01)


def run_stream(node, rate_hz: float, count: int, subscribers: int) -> None:
    from slung_interfaces.msg import LoadState, WallForce

    state_publisher = node.create_publisher(LoadState, LOAD_STATE_TOPIC, STATE_QOS)
    force_publisher = node.create_publisher(WallForce, WALL_FORCE_TOPIC, STATE_QOS)
    _wait_for_subscribers(node, [state_publisher, force_publisher], subscribers)
    state, force = LoadState(), WallForce()
    state.header.frame_id = force.header.frame_id = 'tunnel'
    force.model_name = 'images'
    node.get_logger().info(f'publishing {count} at {rate_hz} Hz')
    origin = time.monotonic()
    for step in range(count):
        due = origin + step / rate_hz
        delay = due - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        stamp_ns = round((STREAM_T0_S + step / rate_hz) * 1e9)
        values = stream_values(step, rate_hz)
        for message in (state, force):
            message.header.stamp.sec = stamp_ns // 1_000_000_000
            message.header.stamp.nanosec = stamp_ns % 1_000_000_000
            message.step_index = step
        state.swing_angle_rad = values['swing_angle_rad']
        state.centre_position_m.y = values['centre_position_m.y']
        force.lateral_force_n = values['lateral_force_n']
        state_publisher.publish(state)
        force_publisher.publish(force)
    node.get_logger().info(f'published {count} in {time.monotonic() - origin:.3f} s')
    for publisher in (state_publisher, force_publisher):
        publisher.wait_for_all_acked(Duration(seconds=10.0))
    node.get_logger().info('all acknowledged')


def run_samples(node, count: int, seed: str, subscribers: int) -> None:
    publishers = {name: node.create_publisher(message_class(name),
                                              SAMPLE_TOPIC_PREFIX + name, STATE_QOS)
                  for name in PROJECT_MESSAGES}
    _wait_for_subscribers(node, list(publishers.values()), subscribers)
    for k in range(count):
        for name, publisher in publishers.items():
            publisher.publish(sample_message(message_class(name), f'{seed}/{k}'))
    node.get_logger().info(f'published {count * len(publishers)}')
    for publisher in publishers.values():
        publisher.wait_for_all_acked(Duration(seconds=10.0))
    node.get_logger().info('all acknowledged')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('mode', choices=['stream', 'samples'])
    parser.add_argument('--rate-hz', type=float, default=1000.0)
    parser.add_argument('--count', type=int, default=1000)
    parser.add_argument('--seed', default='seed')
    parser.add_argument('--subscribers', type=int, default=1)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('stream_publisher')
    try:
        if args.mode == 'stream':
            run_stream(node, args.rate_hz, args.count, args.subscribers)
        else:
            run_samples(node, args.count, args.seed, args.subscribers)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
