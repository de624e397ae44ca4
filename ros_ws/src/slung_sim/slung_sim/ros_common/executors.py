"""Which rclpy executor a node process spins: chosen here, once, with the measured reason.

``events`` (the default) is ``rclpy.experimental.EventsExecutor``: its wait and dispatch
are C++, with no wait set rebuilt per callback. Measured on the 2-core development
machine with the pinned wheels (rclpy 7.1.6): a 1 kHz steady timer publishing one
LoadState costs 13-14 % of a core on it against 53-57 % on the SingleThreadedExecutor,
and a two-process ping-pong makes 3725-3958 round trips/s against 1487-1580. That is
the difference between a graph that keeps 1 kHz on two cores and one that does not
(``docs/benchmarks.md``). ``single`` (``SingleThreadedExecutor``) is the fallback: the
reference implementation, for a bug of the experimental executor or a comparison.
The MultiThreadedExecutor is not offered: about 7 round trips/s here.

A process chooses with ``--executor events|single`` before ``--ros-args`` (the runner
reads and removes it before rclpy starts), else with the environment variable
``SLUNG_EXECUTOR``, which the main job and the test harness pass down to every node.

What the events executor lacks, and what stands in (``docs/nodes.md``, "Executors"):

- **guard conditions**: its ``spin_once`` raises "Guard conditions not supported" when
  a node has one. Work handed over from another thread goes through
  :class:`CrossThreadCall` (``Executor.create_task``, thread-safe on both kinds, and
  it wakes a waiting ``spin_once``), never a guard condition;
- **a wait without a timeout that another thread can end**: ``spin_once()`` with no
  timeout ignores ``wake()`` and ``create_task`` from other threads (measured), so
  :class:`Spinner` waits at most ``EVENTS_WAIT_S`` at a time (the events executor
  builds no timer for a timeout; the single-threaded one does, so it waits without);
- **wait_for_ready_callbacks**: a node that drains at the stop reads its own
  subscriptions (the recorder's take-all loop), with no executor involved;
- **a callback now and then not called** for a message that has arrived (measured:
  :class:`LostWakeupRescue`): the loop's two subscriptions are also read from a 20 ms
  timer, which finds nothing unless that happened.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from slung_sim.ros_common.executor_choice import ExecutorKind

#: Longest single wait of an events executor's ``spin_once`` [s]: another thread's
#: ``create_task`` ends it at once; this bounds only a wait nothing else ends.
EVENTS_WAIT_S: float = 0.5


def make_executor(kind: ExecutorKind, context: Context | None = None) -> Executor:
    """A new executor of ``kind`` on ``context`` (the default context when None)."""
    if kind is ExecutorKind.EVENTS:
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def _nothing() -> None:
    """The task that only wakes an executor."""


class Spinner:
    """One executor of a process, and how to wait on it.

    ``spin_once()`` runs at most one callback; ``wake()``, from any thread, ends a wait
    under way so that the caller can look at a flag (a stop request).
    """

    def __init__(self, kind: ExecutorKind, context: Context | None = None) -> None:
        self.kind = kind
        self.executor = make_executor(kind, context)

    def spin_once(self) -> None:
        if self.kind is ExecutorKind.EVENTS:
            self.executor.spin_once(timeout_sec=EVENTS_WAIT_S)
        else:
            # No timeout: a timed wait builds a timer each time, on the hot path.
            self.executor.spin_once()

    def spin_once_for(self, timeout_s: float) -> None:
        """Run at most one callback, waiting ``timeout_s`` at the most."""
        self.executor.spin_once(timeout_sec=max(timeout_s, 0.0))

    def wake(self) -> None:
        """End a wait under way (thread-safe)."""
        self.executor.create_task(_nothing)


#: A message taken by a LostWakeupRescue this long after DDS received it counts as
#: left by the executor [s] (a callback normally runs within a fraction of a ms).
RESCUE_AGE_S: float = 0.01
#: Period of a CrossThreadCall's fallback timer, for requests made before the node had
#: an executor [s].
_FALLBACK_PERIOD_S: float = 0.1


class CrossThreadCall:
    """``callback`` run on a node's executor thread whenever another thread asks: what a
    guard condition did, on either executor.

    Requests coalesce: while one run is pending, more requests add nothing, so a
    device thread at 1 kHz hands over batches, not one task a line. A request made
    before the runner has given the node its executor (the constructor's threads start
    first) is not lost: a steady timer of ``_FALLBACK_PERIOD_S`` runs it, then goes.
    After :meth:`close` (or once the executor has shut down) requests do nothing.
    """

    def __init__(self, node: Node, callback: Callable[[], object]) -> None:
        self._node = node
        self._callback = callback
        self._lock = threading.Lock()
        self._pending = False
        self._missed = False
        self._closed = False
        self._fallback: Timer | None = node.create_timer(
            _FALLBACK_PERIOD_S, self._run_missed,
            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def request(self) -> None:
        """Run the callback soon on the executor's thread (any thread may call this)."""
        with self._lock:
            if self._closed or self._pending:
                return
            executor = self._node.executor
            if executor is None:
                self._missed = True
                return
            self._pending = True
            try:
                executor.create_task(self._run)
            except AttributeError:
                # SingleThreadedExecutor after shutdown (its guard condition is gone).
                self._pending = False
                self._closed = True

    def close(self) -> None:
        """No more runs (call before the node goes)."""
        with self._lock:
            self._closed = True

    def _run(self) -> None:
        with self._lock:
            self._pending = False
            if self._closed:
                return
        self._callback()

    def _run_missed(self) -> None:
        with self._lock:
            missed, self._missed = self._missed, False
        if self._node.executor is not None and self._fallback is not None:
            # From here every request reaches the executor directly.
            self._node.destroy_timer(self._fallback)
            self._fallback = None
        if missed:
            self._run()


def take_waiting(subscription: Subscription, raw: bool = True
                 ) -> Iterator[tuple[Any, dict[str, Any]]]:
    """Every message ``subscription`` holds now, each with its message info (the DDS
    stamps and sequence numbers), taken under its handle as the executor takes one: the
    take-all loop of the nodes that read their own subscriptions (raw CDR bytes unless
    ``raw`` is false)."""
    while True:
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, raw)
        if taken is None:
            return
        yield taken


class LostWakeupRescue:
    """Takes what a subscription holds when its callback was never called: the events
    executor, measured, now and then does not call a subscription's callback for a
    message that has arrived (two-process ping-pongs stalled after 120 to 400 round
    trips, on either side, with the message waiting in the reader's history; the
    single-threaded executor never did). A loop that waits for that message (lockstep)
    would then stall until its timeout.

    :meth:`rescue`, called from a timer of the node (on the executor's thread, so never
    beside the callback), takes every message the subscription holds and hands each to
    ``callback`` as the executor would have (both executors then skip the event they
    still had for it: checked). ``rescued`` counts those that had waited at least
    ``RESCUE_AGE_S`` since DDS received them, the ones the executor had left, for
    /diagnostics; a message taken just before its callback would have run is not
    counted. On a healthy subscription it mostly finds nothing: one take, about a
    microsecond.
    """

    def __init__(self, subscription: Subscription, callback: Callable[[bytes], object]) -> None:
        self._subscription = subscription
        self._callback = callback
        self.rescued = 0

    def rescue(self) -> None:
        for data, info in take_waiting(self._subscription):
            if time.time_ns() - info['received_timestamp'] >= RESCUE_AGE_S * 1e9:
                self.rescued += 1
            self._callback(data)
