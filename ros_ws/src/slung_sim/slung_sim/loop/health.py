"""Loop health of the simulator: run states, the held force, force ages, tick rate.

A real-time loop is healthy when every step integrates a force computed from a recent
state (the *force age*, in steps, exact from ``step_index``) and the timer ticks at the
rate the preset asks. :class:`LoopHealth` checks both against :class:`LoopLimits` and
returns an :class:`Overrun` when either is broken; the node decides what to do by
:class:`OverrunPolicy`. Everything here is plain Python and numpy.
"""
from __future__ import annotations

import math
from enum import StrEnum
from typing import NamedTuple

import numpy as np


class RunState(StrEnum):
    """The simulator's ``run_state`` (its value is what /diagnostics carries)."""

    WAITING = 'waiting_for_wall_aero'
    READY = 'ready'
    RUNNING = 'running'
    PAUSED = 'paused'
    FINISHED = 'finished'
    WALL_CONTACT = 'wall_contact'
    BLEW_UP = 'blew_up'
    OVERRUN = 'overrun'

    @property
    def stopped(self) -> bool:
        """The run has ended (only ``~/reset`` or a longer ``duration_s`` restarts it)."""
        return self in _STOPPED


_STOPPED = frozenset({RunState.FINISHED, RunState.WALL_CONTACT, RunState.BLEW_UP,
                      RunState.OVERRUN})


class OverrunPolicy(StrEnum):
    """What a real-time loop does when it overruns (parameter ``overrun_policy``)."""

    #: Go on stepping; the run is marked unhealthy and says so.
    WARN = 'warn'
    #: Stop stepping until the loop is healthy again (a fresh force, the rate back).
    PAUSE = 'pause'
    #: End the run (run_state ``overrun``) with the reason.
    STOP = 'stop'


class WallLoads(NamedTuple):
    """What the simulator integrates from one WallForce (all finite)."""

    #: Lateral force on the load [N].
    force_n: float
    #: dF/dy at the state it answers [N/m].
    stiffness_n_per_m: float
    #: Yaw moment about the sling axis [N m]; 0 with yaw locked.
    yaw_moment_n_m: float = 0.0


class HeldForce(NamedTuple):
    """The wall force a loop holds, with the state it was computed from."""

    #: Lateral wall force [N].
    force_n: float
    #: dF/dy at that state [N/m].
    stiffness_n_per_m: float
    #: step_index of the state it answers [-].
    step_index: int
    #: Lateral offset y = l sin(theta) of that state [m] (NaN when unknown).
    lateral_offset_m: float
    #: When it arrived, on the steady clock [s] (secondary: the age in steps is exact).
    received_s: float
    #: Yaw moment about the sling axis [N m]; 0 with yaw locked.
    yaw_moment_n_m: float = 0.0


class OverrunKind(StrEnum):
    """Which limit an overrun broke."""

    FORCE_AGE = 'force_age'
    TICK_RATE = 'tick_rate'


class Overrun(NamedTuple):
    """One broken limit."""

    kind: OverrunKind
    #: The step at which it was seen [-].
    step_index: int
    #: The measured value (steps for FORCE_AGE, Hz for TICK_RATE).
    value: float
    #: The limit it broke (same unit).
    limit: float

    def describe(self) -> str:
        """One line for the log and the stop reason."""
        if self.kind is OverrunKind.FORCE_AGE:
            return (f'force age {self.value:.0f} steps at step {self.step_index} exceeds '
                    f'max_force_age_steps={self.limit:.0f}: the wall force is from a state '
                    f'{self.value:.0f} steps old')
        return (f'tick rate {self.value:.1f} Hz at step {self.step_index} is below '
                f'{self.limit:.1f} Hz (min_tick_rate_fraction of 1/dt_s)')


class LoopLimits(NamedTuple):
    """What a healthy real-time loop keeps to."""

    #: Largest force age integrated without an overrun [steps].
    max_force_age_steps: int
    #: Least tick rate over a status period, as a fraction of 1/dt_s [-].
    min_tick_rate_fraction: float
    #: The step [s].
    dt_s: float

    @property
    def min_tick_rate_hz(self) -> float:
        return self.min_tick_rate_fraction / self.dt_s


class ForceAgeHistogram:
    """Counts of force ages in steps, exact percentiles without keeping every sample.

    Ages from 0 to ``max_exact - 1`` have a bin each; larger ones are counted in the
    last bin and the true maximum is kept apart, so p50/p99 are exact unless more than
    1 % of the ages are that large (then the run overran long before).
    """

    def __init__(self, max_exact: int = 4096) -> None:
        self._counts = np.zeros(max_exact + 1, dtype=np.int64)
        self._max = -1
        self._sum = 0

    def add(self, age_steps: int) -> None:
        age = max(int(age_steps), 0)
        self._counts[min(age, self._counts.size - 1)] += 1
        self._sum += age
        if age > self._max:
            self._max = age

    @property
    def count(self) -> int:
        return int(self._counts.sum())

    @property
    def max(self) -> float:
        """Largest age [steps]; NaN when empty."""
        return float(self._max) if self._max >= 0 else math.nan

    @property
    def mean(self) -> float:
        n = self.count
        return self._sum / n if n else math.nan

    def percentile(self, q: float) -> float:
        """The smallest age with at least ``q`` % of the ages at or below it [steps];
        NaN when empty (nearest-rank, so always an age that occurred)."""
        n = self.count
        if not n:
            return math.nan
        rank = max(1, math.ceil(q / 100.0 * n))
        index = int(np.searchsorted(np.cumsum(self._counts), rank))
        return float(index) if index < self._counts.size - 1 else self.max

    def summary(self, prefix: str) -> dict[str, float]:
        """``{prefix}_p50``, ``_p99``, ``_max``, ``_mean``."""
        return {f'{prefix}_p50': self.percentile(50.0), f'{prefix}_p99': self.percentile(99.0),
                f'{prefix}_max': self.max, f'{prefix}_mean': self.mean}


class DurationHistogram:
    """Counts of durations in bins of ``resolution_s``: percentiles of a whole run at a
    cost that does not grow with it.

    The loop adds one duration per tick; a status asks for percentiles once a period.
    Sorting a growing list of every sample for that (what it did) took 2-3 ms at 30000
    samples, holding the GIL, and made the real-time ticker late by as much once a
    second. Durations from 0 to ``max_exact_s`` have a bin each; longer ones are counted
    in the last bin, and the true maximum is kept apart. The default range, 10 ms in
    1 us bins, holds every tick interval and force arrival of a loop within its limits;
    10 times the bins cost 1.2 ms at the first status, touching their memory.
    """

    def __init__(self, resolution_s: float = 1e-6, max_exact_s: float = 0.01) -> None:
        self.resolution_s = float(resolution_s)
        self._counts = np.zeros(round(max_exact_s / resolution_s) + 1, dtype=np.int64)
        self._last_bin = self._counts.size - 1
        self._max_s = -math.inf
        self._sum_s = 0.0
        self._count = 0

    def add(self, duration_s: float) -> None:
        index = int(duration_s / self.resolution_s) if duration_s > 0.0 else 0
        self._counts[index if index < self._last_bin else self._last_bin] += 1
        self._sum_s += duration_s
        self._count += 1
        if duration_s > self._max_s:
            self._max_s = duration_s

    @property
    def count(self) -> int:
        return self._count

    @property
    def max_s(self) -> float:
        """Longest duration [s]; NaN when empty."""
        return self._max_s if self._count else math.nan

    @property
    def mean_s(self) -> float:
        """Mean duration [s] (exact); NaN when empty."""
        return self._sum_s / self._count if self._count else math.nan

    def percentile_s(self, q: float) -> float:
        """The upper edge of the bin holding the ``q`` % nearest-rank duration [s] (at
        most ``resolution_s`` above it; the maximum when that lies in the last bin);
        NaN when empty."""
        if not self._count:
            return math.nan
        rank = max(1, math.ceil(q / 100.0 * self._count))
        index = int(np.searchsorted(np.cumsum(self._counts), rank))
        if index >= self._last_bin:
            return self._max_s
        return min((index + 1) * self.resolution_s, self._max_s)


class TickWindow(NamedTuple):
    """Ticks counted over one status period of a real-time loop."""

    started_s: float
    ticks: int


class LoopHealth:
    """Checks a real-time loop against its limits, step by step and period by period.

    ``check_force_age`` runs before each step is integrated, so no force older than the
    limit is integrated without an overrun being returned first. ``tick`` counts the
    timer's ticks (catch-up steps are steps, not ticks) and, once a window of
    ``window_s`` has passed, compares its tick rate with the limit.
    """

    def __init__(self, limits: LoopLimits, window_s: float) -> None:
        self.limits = limits
        self.window_s = float(window_s)
        self.overrun_count = 0
        self.last_overrun: Overrun | None = None
        self._window: TickWindow | None = None
        self.last_window_rate_hz = math.nan

    def restart_window(self, now_s: float) -> None:
        """Start counting ticks afresh (at a (re)start of the timer)."""
        self._window = TickWindow(now_s, 0)

    def check_force_age(self, age_steps: int, step_index: int) -> Overrun | None:
        if age_steps > self.limits.max_force_age_steps:
            return self._record(Overrun(OverrunKind.FORCE_AGE, step_index, float(age_steps),
                                        float(self.limits.max_force_age_steps)))
        return None

    def tick(self, now_s: float, step_index: int) -> Overrun | None:
        """Count one tick; an Overrun when a full window ran below the least rate."""
        if self._window is None:
            self.restart_window(now_s)
        assert self._window is not None
        started_s, ticks = self._window
        self._window = TickWindow(started_s, ticks + 1)
        return self.check_rate(now_s, step_index)

    def check_rate(self, now_s: float, step_index: int) -> Overrun | None:
        """Close the window if ``window_s`` has passed (also from a watchdog, so a loop
        that stopped ticking altogether is caught)."""
        if self._window is None:
            return None
        started_s, ticks = self._window
        elapsed_s = now_s - started_s
        if elapsed_s < self.window_s:
            return None
        rate_hz = ticks / elapsed_s
        self.last_window_rate_hz = rate_hz
        self._window = TickWindow(now_s, 0)
        if rate_hz < self.limits.min_tick_rate_hz:
            return self._record(Overrun(OverrunKind.TICK_RATE, step_index, rate_hz,
                                        self.limits.min_tick_rate_hz))
        return None

    def _record(self, overrun: Overrun) -> Overrun:
        self.overrun_count += 1
        self.last_overrun = overrun
        return overrun

    @property
    def healthy(self) -> bool:
        """No overrun so far in this run."""
        return self.overrun_count == 0


def tick_statistics(intervals: DurationHistogram, jitter: DurationHistogram
                    ) -> dict[str, float]:
    """Real tick rate and jitter of a timer.

    Parameters
    ----------
    intervals : DurationHistogram
        Wall-clock intervals between successive ticks [s] (catch-up steps are not ticks).
    jitter : DurationHistogram
        Their ``|interval - dt|`` [s].

    Returns
    -------
    dict
        ``tick_rate_hz`` (ticks per second of wall time), ``jitter_p50_s``,
        ``jitter_p99_s``, ``jitter_max_s``; NaN when empty.
    """
    return {'tick_rate_hz': 1.0 / intervals.mean_s if intervals.count else math.nan,
            'jitter_p50_s': jitter.percentile_s(50.0),
            'jitter_p99_s': jitter.percentile_s(99.0),
            'jitter_max_s': jitter.max_s}


def arrival_statistics(times_since_arrival: DurationHistogram) -> dict[str, float]:
    """Time since the held force arrived, at each step [s]: secondary to the age in
    steps (a force can arrive promptly and still answer an old state)."""
    return {'time_since_arrival_s_p99': times_since_arrival.percentile_s(99.0),
            'time_since_arrival_s_max': times_since_arrival.max_s}
