"""How every slung_sim node process starts, spins and stops.

``run_node(MyNode, args)`` is the whole ``main`` of a node: it initialises rclpy with
the command line (so ``--ros-args --params-file``, ``-p`` and ``-r`` remappings work as
under ``ros2 run``), spins the node on the executor that ``ros_common.executors``
chooses (``--executor events|single`` before ``--ros-args``, or ``SLUNG_EXECUTOR``;
events by default, for the measured reason given there), and shuts down cleanly on
SIGINT or SIGTERM: no traceback, exit code 0.

Why our own signal handling: rclpy's handler shuts the context down at once and, by
chaining to Python's, raises KeyboardInterrupt wherever the main thread happens to be,
in the middle of a callback too (a recorder rotating its split files, say). Here a
signal only sets a flag (:func:`stop_requested`) and wakes the executor: Python's
wakeup fd carries it at once to a watcher thread, which hands the executor an empty
task (``executors.Spinner.wake``: thread-safe on both executors; the events executor
has no guard conditions), so the spin loop sees the flag between callbacks. Then the
node's stop hooks run, each only if the node has it:

1. ``drain()``: take and handle what DDS had delivered to it before the stop (the
   recorder writes every delivered message; it reads its subscriptions itself, so no
   executor is involved);
2. ``finish_on_stop()``: publish its last messages;

then one wait (``ACK_WAIT_S`` for all publishers together, a reader whose process is
gone not waited for, one warning naming what was not acknowledged) lets reliable
readers acknowledge what was sent, so that a recorder still behind gets it, and the
node is destroyed and rclpy shut down.

A stop always ends the process: from the first stop request (paused while a
recorder drains), a watchdog of Python's ``faulthandler`` (a C thread, which needs
neither the GIL nor the main thread) waits ``STOP_DEADLINE_S``; if the process still
lives then (a teardown or an exit that hung in DDS or in C++), it writes every
thread's stack to stderr, the node's log, and exits with status 1. A node whose main
job was killed gets one SIGTERM (``PR_SET_PDEATHSIG``), and nothing sends another:
without the watchdog a hang there left the node running, on its domain, into the
next run (seen once in CI).

A callback that runs long (the player's playback) checks :func:`stop_requested`
itself. Before the node exists (imports, construction) SIGTERM and SIGINT set the stop
flag and unwind as KeyboardInterrupt, which the same ``except`` catches; a
KeyboardInterrupt that Python had to drop (``launch``) leaves the flag set, and the
node is then not built, or does not spin.

A node that cannot start (a missing parameter file, a rejected or unknown parameter:
``parameters.refuse_undeclared`` runs once the constructor has declared everything, or
earlier where the node calls it before acting on a parameter; an unknown executor)
raises SlungSimError; that is logged as one line naming the reason and the process
exits with status 2, never with a traceback.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Protocol

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.executor_choice import take_executor_option
from slung_sim.ros_common.executors import Spinner
from slung_sim.ros_common.launch import STOP, handle_stop_signals
from slung_sim.ros_common.parameters import refuse_undeclared, use_command_line
from slung_sim.ros_common.ros_arguments import check_params_files

#: Exit status of a node whose configuration was rejected.
EXIT_BAD_CONFIGURATION: int = 2

#: Longest wait at a stop for reliable readers to acknowledge what was published, all
#: publishers together [s]. Fast DDS sends its heartbeat, which acknowledgements answer,
#: every 3 s when idle (a live reader acknowledged 2.7 s after the last message,
#: measured), so one heartbeat and a margin. (As flow control during a fast playback,
#: one wait per heartbeat gave 64 messages/s, so it is used only at the stop.)
ACK_WAIT_S: float = 5.0
#: Longest a process may take from its first stop request to its exit, a recorder's
#: drain not counted [s]: the end of the spin, the executor's shutdown (1 s), the
#: acknowledgements (``ACK_WAIT_S``), the node's destruction and the interpreter's
#: exit, each normally well under a second, with room for a loaded machine.
STOP_DEADLINE_S: float = 30.0

_deadline_lock = threading.Lock()
_deadline_armed = False


def _arm_stop_deadline(restart: bool = False) -> None:
    """Start the stop's watchdog (any thread): see the module's docstring. Once only,
    unless ``restart``: then it starts again from now."""
    global _deadline_armed
    with _deadline_lock:
        if _deadline_armed and not restart:
            return
        _deadline_armed = True
        faulthandler.dump_traceback_later(STOP_DEADLINE_S, exit=True)


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM (or :func:`request_stop`) has asked this process to stop."""
    return STOP.is_set()


def request_stop() -> None:
    """Called by a node that is done: the spin ends after the current callback, and the
    stop goes on as after a signal (drain, acknowledgements, exit status 0)."""
    STOP.set()
    _arm_stop_deadline()




def _request_stop(signum: int, frame: object) -> None:
    """A signal while spinning: ask the spin loop to stop between callbacks."""
    STOP.set()


class _SignalWatcher:
    """Routes SIGINT and SIGTERM to the stop flag, waking the executor at once.

    CPython's C-level handler writes one byte per signal to the wakeup fd; a thread
    blocked on its read end sets the flag and wakes the spinner. :meth:`close` (main
    thread, before the executor and the node go) detaches the fd and ends the thread,
    under a lock, so that a wake-up never lands on an executor that is shutting down.
    """

    def __init__(self, spinner: Spinner) -> None:
        self._spinner = spinner
        self._lock = threading.Lock()
        self._closed = False
        self._read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)
        self._thread = threading.Thread(target=self._watch, name='stop-on-signal',
                                        daemon=True)
        self._thread.start()
        signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        signal.signal(signal.SIGINT, _request_stop)
        signal.signal(signal.SIGTERM, _request_stop)

    def _watch(self) -> None:
        while os.read(self._read_fd, 1):   # b'' once close() has shut the write end
            with self._lock:
                if self._closed:
                    return
                STOP.set()
                _arm_stop_deadline()
                self._spinner.wake()

    def close(self) -> None:
        """Detach from the signals and end the thread; the executor may then go."""
        signal.set_wakeup_fd(-1)
        with self._lock:
            self._closed = True
        os.close(self._write_fd)
        self._thread.join(timeout=1.0)
        if not self._thread.is_alive():   # else its read would fail on a closed fd
            os.close(self._read_fd)


def _local_process_ids() -> set[int]:
    """The low 16 bits of every process id on this host (what a DDS GUID carries)."""
    ids = set()
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            ids.add(int(entry) & 0xFFFF)
    return ids


def gone_readers(node: Node, topic: str) -> list[str]:
    """The readers of ``topic`` whose process no longer exists, as ``node (pid N)``.

    A killed reader stays matched until its DDS lease runs out (about 20 s measured
    here), and never acknowledges. Fast DDS writes the host id (bytes 2-3) and the
    process id (bytes 4-5, little-endian, its low 16 bits) into every GUID prefix; a
    reader on this host whose process is gone from /proc is dead. A reader of another
    vendor or on another host is never called dead.
    """
    own = [bytes(info.endpoint_gid) for info in node.get_publishers_info_by_topic(topic)
           if info.node_name == node.get_name()]
    if not own or own[0][:2] != _FASTDDS_VENDOR:
        return []
    host = own[0][2:4]
    alive = None
    gone = []
    for info in node.get_subscriptions_info_by_topic(topic):
        gid = bytes(info.endpoint_gid)
        if gid[:2] != _FASTDDS_VENDOR or gid[2:4] != host:
            continue
        alive = _local_process_ids() if alive is None else alive
        pid = int.from_bytes(gid[4:6], 'little')
        if pid not in alive:
            gone.append(f'{info.node_name} (pid {pid})')
    return gone


#: The vendor id of eProsima Fast DDS, the first two bytes of its GUIDs.
_FASTDDS_VENDOR: bytes = bytes((0x01, 0x0F))
#: Each publisher is waited for in slices this long, between checks for dead readers [s].
_ACK_SLICE_S: float = 0.25


def _wait_for_acknowledgements(node: Node) -> None:
    """Let reliable readers have what the node published before it stops: a process
    that exits drops what its writers still hold unacknowledged (a recorder behind by a
    few hundred states lost them when the simulator exited first).

    One wait for all publishers together, ``ACK_WAIT_S`` at most; a publisher with a
    reader whose process is gone (:func:`gone_readers`) is not waited for, since that
    reader never acknowledges. One warning names what was not acknowledged.
    """
    if not node.context.ok():
        return
    deadline = time.monotonic() + ACK_WAIT_S
    pending = [publisher for publisher in node.publishers
               if publisher.get_subscription_count() > 0]
    gone: dict[str, list[str]] = {}
    while pending:
        for publisher in list(pending):
            dead = gone_readers(node, publisher.topic_name)
            if dead:
                gone[publisher.topic_name] = dead
                pending.remove(publisher)
                continue
            slice_s = min(_ACK_SLICE_S, max(deadline - time.monotonic(), 0.0))
            if publisher.wait_for_all_acked(Duration(nanoseconds=int(slice_s * 1e9))):
                pending.remove(publisher)
        if time.monotonic() >= deadline:
            break
    problems = [f'{topic}: reader {", ".join(names)} is gone'
                for topic, names in gone.items()]
    if pending:
        problems.append(f'{", ".join(sorted(p.topic_name for p in pending))}: not every '
                        f'reader acknowledged within {ACK_WAIT_S:g} s of the stop')
    if problems:
        node.get_logger().warning('stopped without every acknowledgement: '
                                  + '; '.join(problems))


def run_node(node_factory: Callable[[], Node], args: Sequence[str] | None = None,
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
    # Until the node spins, a signal unwinds as KeyboardInterrupt; one that Python had to
    # drop (launch's docstring) is still a stop: STOP is checked before the node is
    # built and before the spin.
    handle_stop_signals()
    status = 0
    node: Node | None = None
    spinner: Spinner | None = None
    watcher: _SignalWatcher | None = None
    argv = list(sys.argv if args is None else args)
    try:
        # Before rclpy starts: the option is ours, not rcl's.
        kind, argv = take_executor_option(argv)
        # Before rcl's parser, whose message names neither the file nor the problem.
        check_params_files(argv)
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        use_command_line(argv)
        if STOP.is_set():
            raise KeyboardInterrupt
        node = node_factory()
        refuse_undeclared(node)
        spinner = Spinner(kind)
        # Through the node's own property, so that the node can hand work over from
        # its threads (executors.CrossThreadCall).
        node.executor = spinner.executor
        watcher = _SignalWatcher(spinner)
        while not STOP.is_set() and node.context.ok():
            spinner.spin_once()
        drain = getattr(node, 'drain', None)
        if drain is not None and node.context.ok():
            # The recorder's drain bounds itself, and takes what was published before
            # the stop for as long as it keeps coming: no watchdog (a signal's, armed
            # already) cuts a bag short; the stop's deadline starts again after it.
            faulthandler.cancel_dump_traceback_later()
            drain()
            _arm_stop_deadline(restart=True)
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
        _arm_stop_deadline()
        # A second signal during teardown must not print a traceback either.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if watcher is not None:
            watcher.close()
        if spinner is not None:
            spinner.executor.shutdown(timeout_sec=1.0)
        if node is not None and spinner is not None:
            finish = getattr(node, 'finish_on_stop', None)
            if finish is not None and node.context.ok():
                finish()
            _wait_for_acknowledgements(node)
        if node is not None:
            node.destroy_node()
        try_shutdown()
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


class ConsoleMain(Protocol):
    """A console script's ``main(args=None)`` (what :func:`node_main` makes)."""

    def __call__(self, args: Sequence[str] | None = None) -> None: ...


def node_main(node_factory: Callable[[], Node]) -> ConsoleMain:
    """Make a console-script ``main(args=None)`` for ``node_factory``; it exits with
    ``run_node``'s status."""

    def main(args: Sequence[str] | None = None) -> None:
        sys.exit(run_node(node_factory, args))

    return main
