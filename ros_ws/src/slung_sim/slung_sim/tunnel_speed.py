"""The tunnel's freestream speed as the graph follows it: checks and a history. No rclpy.

``/tunnel/freestream_speed`` (``FreestreamSpeed``) says what the speed is and since when,
on the graph clock. The simulator and wall_aero follow it with ``follow_tunnel_speed``
(:func:`speed_refusal` says why a speed cannot be followed); the monitor tags each sample
with the speed in force at the sample's own time (:class:`SpeedHistory`).
"""
from __future__ import annotations

import bisect
import math


def speed_refusal(speed_m_s: float) -> str | None:
    """Why ``speed_m_s`` [m/s] cannot be followed (None: it can): NaN (unknown), an
    infinity or a speed that is not positive."""
    if math.isnan(speed_m_s):
        return f'speed_m_s={speed_m_s!r}: the tunnel speed is unknown (NaN)'
    if not math.isfinite(speed_m_s):
        return f'speed_m_s={speed_m_s!r} is not finite'
    if speed_m_s <= 0.0:
        return f'speed_m_s={speed_m_s!r} must be > 0 m/s'
    return None


def refusal_line(node: str, stamp_s: float, speed_m_s: float, reason: str,
                 kept_m_s: float) -> str:
    """The one line a follower logs for a speed it refuses."""
    return (f'{node}: refused the tunnel speed of t={stamp_s:.6g} s ({reason}); it keeps '
            f'{kept_m_s:.6g} m/s')


class SpeedHistory:
    """The tunnel speeds heard, by the time each took effect [s] on the graph clock.

    A speed in force at a time is the last one whose stamp is not after it; NaN before
    the first, and where the tunnel said NaN (unknown).
    """

    def __init__(self) -> None:
        self._stamps: list[float] = []
        self._speeds: list[float] = []

    def __len__(self) -> int:
        return len(self._stamps)

    @property
    def latest_stamp_s(self) -> float:
        """The stamp of the newest speed [s] (-inf before any)."""
        return self._stamps[-1] if self._stamps else -math.inf

    @property
    def latest_m_s(self) -> float:
        """The newest speed [m/s] (NaN before any)."""
        return self._speeds[-1] if self._speeds else math.nan

    def add(self, stamp_s: float, speed_m_s: float) -> None:
        """A speed from ``stamp_s`` [s] on; one of the same stamp replaces it."""
        index = bisect.bisect_left(self._stamps, stamp_s)
        if index < len(self._stamps) and self._stamps[index] == stamp_s:
            self._speeds[index] = float(speed_m_s)
            return
        self._stamps.insert(index, float(stamp_s))
        self._speeds.insert(index, float(speed_m_s))

    def at(self, time_s: float) -> float:
        """The speed in force at ``time_s`` [s] (NaN: none known)."""
        index = bisect.bisect_right(self._stamps, time_s) - 1
        return self._speeds[index] if index >= 0 else math.nan

    def keep_latest(self) -> None:
        """Forget all but the newest speed, now in force from the start of time (after a
        reset of the source: its time starts again, the tunnel keeps its speed)."""
        if self._stamps:
            self._stamps, self._speeds = [-math.inf], [self._speeds[-1]]
