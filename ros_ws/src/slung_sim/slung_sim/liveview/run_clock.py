"""One clock for every channel the live view serves: the run's own time.

A state, a force, a verdict and a tracked angle are stamped with the run's time (the
simulation's, or the video's frame time), which starts at 0 (1970 to a viewer). The
graph's ``/diagnostics`` are not: the simulator and wall_aero stamp them with the wall
clock, the monitor with the run's. Logged by their own stamps, a viewer's timeline
mixed 1970 and 2026, and a state stamped 0 (the run's first) was logged at the wall
clock. :class:`RunClock` logs a *clocked* message (a stamped type other than those in
:data:`UNCLOCKED_TYPES`) at its stamp, zero included, and keeps the latest as the
run's time; every other message is logged at that run time (before the first clocked
message, at what ``fallback_ns`` says: the live view gives 0 while a viewer
subscribes to a clocked channel, else its node's clock). The latest run time is also
what the live view broadcasts as the viewer's time (the ``time`` capability). Pure: no
rclpy.
"""
from __future__ import annotations

from collections.abc import Callable

from slung_sim.liveview.schemas import leading_time_ns

#: Stamped types whose stamp is not the run's time (each publisher picks its clock).
UNCLOCKED_TYPES: frozenset[str] = frozenset({'diagnostic_msgs/msg/DiagnosticArray'})


def is_clocked(msgtype: str, stamped: bool) -> bool:
    """Whether messages of ``msgtype`` carry the run's time in their leading stamp."""
    return stamped and msgtype not in UNCLOCKED_TYPES


class RunClock:
    """The run's time, as its clocked messages tell it.

    Parameters
    ----------
    fallback_ns : callable
        The time [ns] before any clocked message (the node's clock).
    """

    def __init__(self, fallback_ns: Callable[[], int]) -> None:
        self._fallback_ns = fallback_ns
        #: The latest run time read [ns]; None before any clocked message.
        self.latest_ns: int | None = None

    def log_time_ns(self, data: bytes | memoryview, clocked: bool) -> int:
        """The log time of one message [ns] (and, if clocked, the run's time from it)."""
        if clocked:
            stamp_ns = leading_time_ns(data)
            if stamp_ns is not None:
                self.latest_ns = stamp_ns
                return stamp_ns
        return self.now_ns()

    def now_ns(self) -> int:
        """The run's time now [ns]: the latest clocked stamp, else the fallback."""
        return self.latest_ns if self.latest_ns is not None else self._fallback_ns()


__all__ = ['UNCLOCKED_TYPES', 'RunClock', 'is_clocked']
