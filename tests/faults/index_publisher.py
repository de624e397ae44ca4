"""A test-owned publisher of LoadStates with chosen step indices (a late start, gaps,
a second source), for the recorder's fault tests.

Usage: python index_publisher.py STEPS [--rate-hz R] [--subscribers N]

STEPS is comma-separated indices or ranges ``a-b`` (inclusive), e.g. ``33-40,45-50,3``.
Waits for N subscribers, logs ``publishing``, publishes at R Hz, logs ``published
<n>``, waits for acknowledgements and spins until SIGINT.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim'))
from slung_sim.ros_common.qos import LOAD_STATE_TOPIC, STATE_QOS


def parse_steps(text: str) -> list[int]:
    steps: list[int] = []
    for part in text.split(','):
        first, _, last = part.partition('-')
        steps.extend(range(int(first), int(last or first) + 1))
    return steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('steps')
    parser.add_argument('--rate-hz', type=float, default=500.0)
    parser.add_argument('--subscribers', type=int, default=1)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('index_publisher')
    try:
        from slung_interfaces.msg import LoadState

        publisher = node.create_publisher(LoadState, LOAD_STATE_TOPIC, STATE_QOS)
        while rclpy.ok() and publisher.get_subscription_count() < args.subscribers:
            time.sleep(0.01)
        steps = parse_steps(args.steps)
        node.get_logger().info('publishing')
        state = LoadState()
        state.header.frame_id = 'tunnel'
        for step in steps:
            state.step_index = step
            state.header.stamp.sec = 1000 + step // 1000
            state.header.stamp.nanosec = (step % 1000) * 1_000_000
            publisher.publish(state)
            time.sleep(1.0 / args.rate_hz)
        node.get_logger().info(f'published {len(steps)}')
        publisher.wait_for_all_acked(Duration(seconds=10.0))
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
