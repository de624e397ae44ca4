"""How every slung_sim node process starts, spins and stops.

``run_node(MyNode, args)`` is the whole ``main`` of a node: it initialises rclpy with
the command line (so ``--ros-args --params-file``, ``-p`` and ``-r`` remappings work as
under ``ros2 run``), spins the node on a SingleThreadedExecutor (the MultiThreadedExecutor
does 7 round trips/s here against ~3000), and shuts down cleanly on SIGINT or SIGTERM:
no traceback, exit code 0.

Why a SIGTERM handler of our own: rclpy's handler (installed by ``rclpy.init``) only
exists from ``init`` on; a SIGTERM during the imports or the node's construction would
otherwise kill the process with status -15 and a SIGINT there would print a
KeyboardInterrupt traceback. Our handler turns SIGTERM into KeyboardInterrupt until
rclpy takes over (rclpy chains to it), and the same ``except`` catches both.

A node that cannot start (a rejected parameter file, say) raises SlungSimError from
its constructor; that is logged as one line naming the reason and the process exits
with status 2, never with a traceback.
"""
from __future__ import annotations

import signal
import sys
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy._rclpy_pybind11 import RCLError

from slung_sim.errors import SlungSimError

#: Exit status of a node whose configuration was rejected.
EXIT_BAD_CONFIGURATION: int = 2


def _terminate_as_interrupt(signum: int, frame: object) -> None:
    """SIGTERM before rclpy's handler is in place: unwind like Ctrl-C."""
    raise KeyboardInterrupt


def run_node(node_factory: Callable[[], Node], args: Optional[Sequence[str]] = None,
             ) -> int:
    """Create the node, spin it until shutdown, clean up; return the exit status.

    Parameters
    ----------
    node_factory : callable
        Builds the node (called after ``rclpy.init``); may raise SlungSimError.
    args : sequence of str, optional
        The command line; ``sys.argv`` when omitted.

    Returns
    -------
    int
        0 after SIGINT/SIGTERM or a node that asked to stop, 2 on a rejected
        configuration.
    """
    signal.signal(signal.SIGTERM, _terminate_as_interrupt)
    status = 0
    node: Optional[Node] = None
    executor: Optional[SingleThreadedExecutor] = None
    try:
        rclpy.init(args=list(sys.argv if args is None else args))
        node = node_factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SlungSimError as exc:
        # One readable line; the node never got to log it itself.
        print(f'[ERROR] {exc}', file=sys.stderr, flush=True)
        status = EXIT_BAD_CONFIGURATION
    except RCLError as exc:
        # rcl refused the command line (a malformed -p or --params-file, say).
        print(f'[ERROR] bad ROS arguments: {exc}', file=sys.stderr, flush=True)
        status = EXIT_BAD_CONFIGURATION
    finally:
        # A second signal during teardown must not print a traceback either.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


def side_publisher(node: Node, message_type: type, topic: str,
                   qos_profile: QoSProfile) -> Publisher:
    """A publisher for a side channel (/clock, /diagnostics) of a node with a hot loop.

    It has none of rclpy's default QoS-event handlers (incompatible QoS or type
    warnings): each handler is one more waitable that every executor wait builds and
    checks, measurably slowing a loop of a few hundred microseconds per step. The
    topics that carry the loop itself keep theirs.
    """
    return node.create_publisher(
        message_type, topic, qos_profile,
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def node_main(node_factory: Callable[[], Node]) -> Callable[[Optional[Sequence[str]]], None]:
    """Make a console-script ``main(args=None)`` for ``node_factory``; it exits with
    ``run_node``'s status."""

    def main(args: Optional[Sequence[str]] = None) -> None:
        sys.exit(run_node(node_factory, args))

    return main
