"""A separate process that races a signal against a node's teardown, ROUNDS times.

Usage: python signal_race.py ROUNDS. Each round builds a node, an executor of the kind
``SLUNG_EXECUTOR`` names and the runner's signal watcher, sends itself SIGINT and at
once closes the watcher, shuts the executor down and destroys the node, as ``run_node``
does when the Python-level handler has already stopped the spin. It prints how many
exceptions the watcher thread raised (a wake-up of an executor already shut down, or
before this runner a trigger on a destroyed guard condition: ``InvalidHandle``) and
whether the stop flag was set.
"""
import os
import signal
import sys
import threading

import rclpy
from rclpy.signals import SignalHandlerOptions

from slung_sim.ros_common import runner
from slung_sim.ros_common.executor_choice import environment_executor_kind
from slung_sim.ros_common.executors import Spinner


def main() -> None:
    rounds = int(sys.argv[1])
    thread_errors: list[str] = []
    threading.excepthook = lambda hook: thread_errors.append(repr(hook.exc_value))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    kind = environment_executor_kind()
    try:
        for index in range(rounds):
            node = rclpy.create_node(f'signal_race_{index}')
            spinner = Spinner(kind)
            node.executor = spinner.executor
            watcher = runner._SignalWatcher(spinner)
            os.kill(os.getpid(), signal.SIGINT)
            watcher.close()
            spinner.executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
        threading.Event().wait(0.2)   # time for a straggling thread to fail
    finally:
        rclpy.try_shutdown()
    print(f'rounds {rounds} stop_requested {runner.stop_requested()} '
          f'thread_errors {len(thread_errors)} {thread_errors[:1]}', flush=True)


if __name__ == '__main__':
    main()
