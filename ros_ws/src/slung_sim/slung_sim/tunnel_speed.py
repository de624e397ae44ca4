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
    """The tunnel speeds heard, by the time each takes effect [s] on the graph clock.

    A speed in force at a time is the last one whose stamp is not after it; NaN before
    the first, and where the tunnel said NaN (unknown). A stamp may lie ahead of the
    source's time: a schedule published in advance (``slung-closed-loop
    --speed-schedule``) is known before it is reached. The stamps and speeds are kept
    as one pair of tuples, replaced whole by :meth:`add`, so a reader in another
    thread never sees one list changed without the other.
    """

    def __init__(self) -> None:
        self._entries: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())

    def __len__(self) -> int:
        return len(self._entries[0])

    @property
    def latest_stamp_s(self) -> float:
        """The stamp of the newest speed [s] (-inf before any)."""
        stamps = self._entries[0]
        return stamps[-1] if stamps else -math.inf

    @property
    def latest_m_s(self) -> float:
        """The newest speed [m/s] (NaN before any)."""
        speeds = self._entries[1]
        return speeds[-1] if speeds else math.nan

    def add(self, stamp_s: float, speed_m_s: float) -> None:
        """A speed from ``stamp_s`` [s] on; one of the same stamp replaces it."""
        stamps, speeds = list(self._entries[0]), list(self._entries[1])
        index = bisect.bisect_left(stamps, stamp_s)
        if index < len(stamps) and stamps[index] == stamp_s:
            speeds[index] = float(speed_m_s)
        else:
            stamps.insert(index, float(stamp_s))
            speeds.insert(index, float(speed_m_s))
        self._entries = (tuple(stamps), tuple(speeds))

    def at(self, time_s: float) -> float:
        """The speed in force at ``time_s`` [s] (NaN: none known)."""
        return self.span_at(time_s)[1]

    def span_at(self, time_s: float) -> tuple[float, float, float]:
        """(from [s], speed [m/s], until [s]): the speed in force at ``time_s`` and the
        stretch of time it holds, ``from <= time_s < until`` (before the first stamp:
        from -inf, speed NaN; after the last: until +inf)."""
        stamps, speeds = self._entries
        index = bisect.bisect_right(stamps, time_s) - 1
        until = stamps[index + 1] if index + 1 < len(stamps) else math.inf
        if index < 0:
            return -math.inf, math.nan, until
        return stamps[index], speeds[index], until

    def keep_latest(self) -> None:
        """Forget all but the newest speed, now in force from the start of time (after a
        reset of the source: its time starts again, the tunnel keeps its speed)."""
        stamps, speeds = self._entries
        if stamps:
            self._entries = ((-math.inf,), (speeds[-1],))


class SpeedFollowing:
    """Which tunnel speed a follower (the simulator, wall_aero) applies at each step.

    :meth:`hear` takes every acceptable speed, by stamp; :meth:`advance` is called with
    the time of each step and says when the speed in force there differs from the one
    applied. So a schedule known in advance switches at the first step at or after each
    stamp, the same step in every run; a speed heard after its stamp (a measurement,
    late) is in force from the latest step advanced to, that is on arrival.

    Parameters
    ----------
    speed_m_s : float
        The speed applied at the start (the node's parameter) [m/s].
    """

    def __init__(self, speed_m_s: float) -> None:
        self.speed_m_s = float(speed_m_s)
        self.history = SpeedHistory()
        #: The latest step time advanced to [s] (a run starts at 0).
        self.time_s = 0.0
        self._valid_from_s, self._valid_until_s = math.inf, -math.inf

    def hear(self, stamp_s: float, speed_m_s: float) -> tuple[float, float] | None:
        """An acceptable speed from ``stamp_s`` [s] on; what :meth:`advance` then says at
        the latest step time (a speed of the past is applied at once)."""
        self.history.add(stamp_s, speed_m_s)
        self._valid_from_s, self._valid_until_s = math.inf, -math.inf
        return self.advance(self.time_s)

    def advance(self, time_s: float) -> tuple[float, float] | None:
        """The next step is at ``time_s`` [s]: (stamp [s], speed [m/s]) of the speed to
        apply from it when that differs from the one applied, else None."""
        self.time_s = time_s
        if self._valid_from_s <= time_s < self._valid_until_s:
            return None
        stamp_s, speed_m_s, until_s = self.history.span_at(time_s)
        self._valid_from_s, self._valid_until_s = stamp_s, until_s
        if math.isnan(speed_m_s) or speed_m_s == self.speed_m_s:
            return None
        self.speed_m_s = speed_m_s
        return stamp_s, speed_m_s
