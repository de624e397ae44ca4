"""Test helper process: publish one of the paper's cases as an angle source.

    python trace_publisher.py <params.yaml> <LoadState|TrackedAngle> <topic>
                              <sample_interval_s> <noise_rad> <seed> [<yaw trace>
                              [<subscribers>]]

Simulates the configuration offline (physics.integrate.simulate), decimates it to one
sample per ``sample_interval_s`` (a camera), adds Gaussian noise, waits for a
subscriber and publishes every sample with its simulation-time stamp, paced so that a
reliable KEEP_LAST(1000) reader never overflows, then prints 'published N samples'
and stays up until SIGINT (so late joiners still match). A LoadState's yaw is NaN (not
measured, as from a camera) unless a yaw trace of ``yaw_traces`` is named
(``oscillation``, ``turn``, ``locked``), whose exact values (no noise) it then carries. It waits
for ``subscribers`` (default 1) before the first sample, so that each reader gets all.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from yaw_traces import yaw_trace

from slung_interfaces.msg import LoadState, TrackedAngle
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.physics.presets import ExperimentConfig, load_parameter_file
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import load_state_message, stamp_from_seconds

#: Samples per second published (well within what the monitor takes).
PUBLISH_RATE_HZ = 2000.0


def main() -> int:
    params_file, kind, topic, interval, noise, seed = sys.argv[1:7]
    config = ExperimentConfig.from_parameters(load_parameter_file(params_file))
    trajectory = simulate(config)
    stride = max(1, round(float(interval) / config.dt_s))
    t = trajectory.time_s[::stride]
    angle = trajectory.swing_angle_rad[::stride] + np.random.default_rng(int(seed)).normal(
        0.0, float(noise), t.size)
    yaw = yaw_trace(sys.argv[7] if len(sys.argv) > 7 else 'none', t)
    subscribers = int(sys.argv[8]) if len(sys.argv) > 8 else 1
    rclpy.init()
    node = Node('trace_publisher')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    message_type = LoadState if kind == 'LoadState' else TrackedAngle
    publisher = node.create_publisher(message_type, topic, qos.STATE_QOS)
    try:
        while publisher.get_subscription_count() < subscribers:
            executor.spin_once(timeout_sec=0.05)
        start = time.monotonic()
        for k in range(t.size):
            if message_type is LoadState:
                message = load_state_message(k, float(t[k]), float(angle[k]), float('nan'),
                                             config.centre_distance_m,
                                             source=LoadState.SOURCE_VISION,
                                             yaw_angle_rad=float(yaw[k]))
            else:
                message = TrackedAngle(frame_index=k, swing_angle_rad=float(angle[k]),
                                       confidence=1.0)
                message.header.stamp = stamp_from_seconds(float(t[k]))
                message.header.frame_id = 'camera'
            publisher.publish(message)
            delay = start + (k + 1) / PUBLISH_RATE_HZ - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        print(f'published {t.size} samples', flush=True)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
