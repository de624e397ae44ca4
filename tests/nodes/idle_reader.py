"""A reader of one DivergenceStatus topic that prints 'received' at its first message,
then only spins (a test kills it to stand for a reader that died)."""
import sys

import rclpy
from rclpy.node import Node

from slung_interfaces.msg import DivergenceStatus
from slung_sim.ros_common import qos


def main() -> None:
    rclpy.init()
    node = Node('idle_reader')
    seen = []

    def on_message(message: DivergenceStatus) -> None:
        if not seen:
            print('received', flush=True)
        seen.append(message)

    node.create_subscription(DivergenceStatus, sys.argv[1], on_message, qos.STATUS_QOS)
    rclpy.spin(node)


if __name__ == '__main__':
    main()
