"""A separate process that publishes one sample of every project message.

Usage: python message_sender.py SEED. Each sample goes out on /roundtrip/<MessageName>
with a reliable, transient-local QoS, so the test's probe receives it whenever it joins;
the process then spins until SIGINT.
"""
import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from message_samples import PROJECT_MESSAGES, message_class, sample_message

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def main() -> None:
    seed = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node('message_sender')
    publishers = []
    try:
        for name in PROJECT_MESSAGES:
            publisher = node.create_publisher(message_class(name), f'/roundtrip/{name}', LATCHED)
            publisher.publish(sample_message(message_class(name), seed))
            publishers.append(publisher)
        node.get_logger().info('published all samples')
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
