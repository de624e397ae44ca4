"""A test-owned node whose stop hangs (``finish_on_stop`` sleeps for ten minutes), run
by ``runner.run_node`` with its stop deadline shortened to the first argument [s]: the
stop's watchdog must end it, with every thread's stack in its stderr.

Usage: python hung_stop_node.py DEADLINE_S
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim'))
from rclpy.node import Node

from slung_sim.ros_common import runner


class HungStopNode(Node):
    def __init__(self) -> None:
        super().__init__('hung_stop_node')
        self._ticks = 0
        self.create_timer(0.05, self._tick)

    def _tick(self) -> None:
        # Logged from a callback: the runner spins, its stop handling installed.
        self._ticks += 1
        if self._ticks == 1:
            self.get_logger().info('spinning')

    def finish_on_stop(self) -> None:
        self.get_logger().info('finishing, for ten minutes')
        time.sleep(600.0)


if __name__ == '__main__':
    runner.STOP_DEADLINE_S = float(sys.argv[1])
    sys.exit(runner.run_node(HungStopNode, sys.argv[:1]))
