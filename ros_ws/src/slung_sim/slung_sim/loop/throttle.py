"""Log lines that may repeat at the loop's rate, throttled before they are built.

rclpy's ``throttle_duration_sec`` decides only after the caller has formatted its
message and rclpy has looked its caller up with ``inspect`` on every call: profiled in
the real-time simulator at 1 kHz, a throttled overrun line cost a fifth of the tick
thread, which made the loop later, which made more overruns. :class:`LogThrottle` is
asked first, for the price of one clock read.
"""
from __future__ import annotations

import math
import time


class LogThrottle:
    """At most one ``due()`` a ``period_s`` of the steady clock; the others are counted.

    ``suppressed`` is how many calls were not due since the last one that was (a line
    can say "and N more").
    """

    def __init__(self, period_s: float) -> None:
        self.period_s = float(period_s)
        self._next_s = -math.inf
        self.suppressed = 0

    def due(self) -> bool:
        now_s = time.monotonic()
        if now_s < self._next_s:
            self.suppressed += 1
            return False
        self._next_s = now_s + self.period_s
        self.suppressed = 0
        return True
