"""A separate process that races a signal against a node's teardown, ROUNDS times.

Usage: python signal_race.py ROUNDS. Each round builds a node and the runner's signal
watcher, sends itself SIGINT and at once closes the watcher and destroys the node, as
``run_node`` does when the Python-level handler has already stopped the spin. It prints
how many exceptions the watcher thread raised (a trigger on the destroyed guard
condition was one: ``InvalidHandle``) and whether the stop flag was set.
"""
import os
import signal
import sys
import threading

import rclpy
from rclpy.signals import SignalHandlerOptions

from slung_sim.ros_common import runner


def main() -> None:
    rounds = int(sys.argv[1])
    thread_errors: list[str] = []
    threading.excepthook = lambda hook: thread_errors.append(repr(hook.exc_value))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        for index in range(rounds):
            node = rclpy.create_node(f'signal_race_{index}')
            watcher = runner._SignalWatcher(node)
            os.kill(os.getpid(), signal.SIGINT)
            watcher.close()
            node.destroy_node()
        threading.Event().wait(0.2)   # time for a straggling thread to fail
    finally:
        rclpy.try_shutdown()
    print(f'rounds {rounds} stop_requested {runner.stop_requested()} '
          f'thread_errors {len(thread_errors)} {thread_errors[:1]}', flush=True)


if __name__ == '__main__':
    main()
