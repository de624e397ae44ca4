"""A periodic tick on a thread of its own: the real-time loop's clock (no rclpy)."""
from __future__ import annotations

import threading
import time
from collections.abc import Callable


class ThreadTicker:
    """A periodic tick on a thread of its own, with a timer's ``reset``/``cancel``.

    The real-time loop ticks here rather than from an rclpy timer: each executor
    iteration rebuilds and waits on the node's whole wait set (its services, parameter
    services and timers), a cost paid once per step at 1 kHz. Ticks are due at
    ``origin + k * period``, k = 0, 1, ... (a late one is not made up: the loop's
    catch-up does that); each runs ``callback`` holding ``lock``, which the node's
    executor callbacks hold too, so the loop never runs in two threads at once.
    """

    def __init__(self, period_s: float, callback: Callable[[], None],
                 lock: threading.RLock) -> None:
        self._period_s = float(period_s)
        self._callback = callback
        self._lock = lock
        self._wake = threading.Condition()
        self._origin_s: float | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name='realtime-tick', daemon=True)
        self._thread.start()

    def reset(self) -> None:
        """Tick now, then every period from now on (the loop's step is due at its
        origin: a first tick one period later would start every run a step behind,
        made up at once as a catch-up step)."""
        with self._wake:
            self._origin_s = time.monotonic()
            self._wake.notify()

    def cancel(self) -> None:
        with self._wake:
            self._origin_s = None

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._origin_s = None
            self._wake.notify()
        self._thread.join(timeout=1.0)

    def _run(self) -> None:
        count = 0
        origin: float | None = None
        while True:
            with self._wake:
                while self._origin_s is None and not self._closed:
                    self._wake.wait()
                    count = -1
                if self._closed or self._origin_s is None:
                    return
                if self._origin_s != origin:
                    origin, count = self._origin_s, -1
            assert origin is not None     # set above whenever the wait ends open
            count += 1
            due_s = origin + count * self._period_s
            now_s = time.monotonic()
            if due_s > now_s:
                time.sleep(due_s - now_s)
            else:
                count = int((now_s - origin) / self._period_s)   # late: the next due one
            with self._wake:
                if self._origin_s != origin or self._closed:
                    continue                  # cancelled or reset while asleep
            with self._lock:
                try:
                    self._callback()
                except Exception:             # the context went away at a stop
                    if self.closed:
                        return
                    raise

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called (read afresh, from any thread)."""
        return self._closed
