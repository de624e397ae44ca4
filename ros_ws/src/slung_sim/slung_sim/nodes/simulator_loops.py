"""The simulator's two loops behind one interface: lockstep and real time.

:class:`SimulatorLoop` states what a loop provides; the node (``simulator_node``) holds
the parameters, the stepper, the publishers and the services, and hands each WallForce,
watchdog tick and pause request to the loop of its ``mode``. The loop-health figures
(force age, tick rate, overruns) are pure, in ``slung_sim.loop.health``.
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

import numpy as np
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock
from rclpy.timer import Timer

from slung_sim.loop.health import (
    DurationHistogram,
    ForceAgeHistogram,
    HeldForce,
    LoopHealth,
    LoopLimits,
    Overrun,
    OverrunKind,
    OverrunPolicy,
    RunState,
    WallLoads,
    arrival_statistics,
    tick_statistics,
)
from slung_sim.loop.latency import compensated_force_n
from slung_sim.loop.throttle import LogThrottle
from slung_sim.loop.ticker import ThreadTicker
from slung_sim.loop.wire import ForceOnWire
from slung_sim.physics.pendulum.stepper import FixedStepper
from slung_sim.ros_common.conversions import SpatialLoads

#: What one WallForce gives the stepper: the planar loads, or with pitch free also the
#: vertical force and the drag (held over the step with the rest).
Loads = WallLoads | SpatialLoads

#: States kept for latency compensation (their lateral offsets, by step) [-].
_OFFSET_RING: int = 4096


class LoopOptions(NamedTuple):
    """The simulator parameters a loop reads (refreshed on a runtime change)."""

    dt_s: float
    timeout_s: float
    timeout_policy: str
    real_time_factor: float
    max_catch_up_steps: int
    limits: LoopLimits
    overrun_policy: OverrunPolicy
    latency_compensation: bool
    status_period_s: float


class LoopHost(Protocol):
    """What the simulator node gives its loop."""

    @property
    def stepper(self) -> FixedStepper:
        """The stepper now (the host replaces it when the physics change)."""

    run_state: RunState
    steady: Clock
    #: Held by every entry into the loop (the real-time tick runs on its own thread).
    lock: threading.RLock

    def integrate(self, force_n: float, stiffness_n_per_m: float,
                  yaw_moment_n_m: float = 0.0, vertical_force_n: float = 0.0,
                  drag_force_n: float = 0.0) -> bool:
        """One step; False when the run stopped or finished (the host says why)."""

    def publish_state(self) -> tuple[int, int]:
        """Publish the current state; its (step_index, stamp ns)."""

    def poll_forces(self) -> None:
        """Hand the WallForce waiting, if any, to ``on_force`` (real time)."""

    def set_run_state(self, run_state: RunState, why: str = '') -> None: ...

    def publish_diagnostics(self) -> None: ...

    def get_logger(self) -> Any: ...

    def create_timer(self, timer_period_sec: float, callback: Callable[..., Any],
                     callback_group: CallbackGroup | None = None, clock: Clock | None = None,
                     autostart: bool = True) -> Timer: ...


class SimulatorLoop:
    """How the simulator steps. A loop must provide

    1. ``start()``: begin (or resume after ``~/reset``) a run at the stepper's current
       step: publish that state and wait for its force;
    2. ``on_force(message, loads)``: take a finite WallForce (``loads``: force N,
       stiffness N/m, yaw moment N m); the node has already rejected non-finite ones;
    3. ``on_watchdog(now_s)``: a steady-clock tick every 20 ms, off the hot path;
    4. ``pause()`` and ``resume()``: the ``~/pause`` service (the host sets run_state);
    5. ``reset()``: forget the run's counters (``~/reset``);
    6. ``statistics()``: the loop's values for /diagnostics;
    7. ``summary()``: what the end-of-run line adds after the steps per second;
    8. ``close()``: release what the loop started (its thread), at the node's end;
    9. ``healthy``: False once the run integrated, or would have integrated, a force
       that broke the loop's limits (the verdicts of such a run are marked).

    Shared here: the start of the run (``run_started_s``, set by the first force) and
    the NaN/ stale counters the node reports.
    """

    mode: str = ''

    def __init__(self, host: LoopHost, options: LoopOptions) -> None:
        self.host = host
        self.options = options
        self.run_started_s = time.monotonic()
        self.first_force_seen = False

    def apply(self, options: LoopOptions) -> None:
        """New parameter values (from the next step)."""
        self.options = options

    def start(self) -> None:
        raise NotImplementedError

    def on_force(self, message: ForceOnWire, loads: Loads) -> None:
        raise NotImplementedError

    def on_watchdog(self, now_s: float) -> None:
        raise NotImplementedError

    def pause(self) -> None:
        raise NotImplementedError

    def resume(self) -> None:
        raise NotImplementedError

    def reset(self) -> None:
        self.run_started_s = time.monotonic()
        self.first_force_seen = False

    def close(self) -> None:
        pass

    def statistics(self) -> dict[str, Any]:
        raise NotImplementedError

    def summary(self) -> str:
        raise NotImplementedError

    @property
    def healthy(self) -> bool:
        raise NotImplementedError

    @property
    def waiting_for_force(self) -> bool:
        """In a timeout (lockstep) or an overrun pause (real time)."""
        return False


class LockstepLoop(SimulatorLoop):
    """Each step waits for the force of its own state (same step_index and stamp).

    Driven from the WallForce callback, no timer on the hot path; a watchdog applies
    ``timeout_policy`` when a force is late (see the node's docstring).
    """

    mode = 'lockstep'

    def __init__(self, host: LoopHost, options: LoopOptions) -> None:
        super().__init__(host, options)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.awaited: tuple[int, int] | None = None   # (step_index, stamp ns)
        self.sent_at_s = 0.0
        self.resend_count = 0
        self.timeout_count = 0
        self.held_step_count = 0
        self.stale_force_count = 0
        self.outage_started_s: float | None = None
        self.stashed: tuple[int, Loads] | None = None
        self.last_force: Loads | None = None
        self.anchor_pace()

    def anchor_pace(self) -> None:
        """Pace from now on as if the current step had been due now."""
        rtf = self.options.real_time_factor
        self.pace_origin_s = time.monotonic() - (
            self.host.stepper.time_s / rtf if rtf > 0.0 else 0.0)

    def apply(self, options: LoopOptions) -> None:
        changed = options.real_time_factor != self.options.real_time_factor
        super().apply(options)
        if changed:
            self.anchor_pace()

    def begin_wait(self) -> None:
        self.awaited = self.host.publish_state()
        self.sent_at_s = time.monotonic()

    def start(self) -> None:
        self.anchor_pace()
        self.begin_wait()

    def on_force(self, message: ForceOnWire, loads: Loads) -> None:
        awaited = self.awaited
        if awaited is None or message.step_index != awaited[0] \
                or message.stamp_ns != awaited[1]:
            self.stale_force_count += 1
            return
        if self.host.run_state is RunState.PAUSED:
            self.stashed = (message.step_index, loads)
            return
        if self.host.run_state is not RunState.RUNNING:
            return
        if not self.first_force_seen:
            # The loop is closed from here; the run's rate is counted from here.
            self.first_force_seen = True
            self.run_started_s = time.monotonic()
        if self.outage_started_s is not None:
            self._report_recovery()
        self._advance(loads)

    def _advance(self, loads: Loads) -> None:
        self.awaited = None
        self.last_force = loads
        if not self.host.integrate(*loads):
            return
        if self.options.real_time_factor > 0.0:
            due_s = self.pace_origin_s + self.host.stepper.time_s / self.options.real_time_factor
            delay_s = due_s - time.monotonic()
            if delay_s > 0.0:
                # Short by construction (one step at the chosen factor).
                time.sleep(delay_s)
        self.begin_wait()

    def _report_recovery(self) -> None:
        outage_s = time.monotonic() - (self.outage_started_s or 0.0)
        self.host.get_logger().info(
            f'wall force back at step {self.host.stepper.step_index} after {outage_s:.3f} '
            f's; resuming ({self.resend_count} re-sends, {self.held_step_count} held steps '
            f'so far)')
        self.outage_started_s = None
        self.anchor_pace()

    def on_watchdog(self, now_s: float) -> None:
        if self.host.run_state is not RunState.RUNNING or self.awaited is None:
            return
        timeout_s = self.options.timeout_s
        if not self.first_force_seen:
            # The first state can be lost while discovery settles: re-send it quietly
            # (wall_aero answers a repeated state the same way).
            if now_s - self.sent_at_s >= timeout_s:
                self.resend_count += 1
                self.begin_wait()
            return
        if now_s - self.sent_at_s < timeout_s:
            return
        stepper = self.host.stepper
        hold = self.options.timeout_policy == 'hold' and self.last_force is not None
        if self.outage_started_s is None:
            self.outage_started_s = self.sent_at_s
            self.timeout_count += 1
            self.host.get_logger().warning(
                f'timeout: no wall force for step {stepper.step_index} '
                f'(t={stepper.time_s:.6g} s) within {timeout_s} s; '
                + ('holding the last force until forces come back' if hold
                   else 'pausing and re-sending the state until it comes'))
        if hold and self.last_force is not None:   # hold implies a last force
            self.held_step_count += 1
            self._advance(self.last_force)
            return
        self.resend_count += 1
        self.begin_wait()

    def pause(self) -> None:
        pass

    def resume(self) -> None:
        self.anchor_pace()
        stashed, self.stashed = self.stashed, None
        if stashed is not None and self.awaited is not None and stashed[0] == self.awaited[0]:
            self.first_force_seen = True
            self._advance(stashed[1])
        else:
            self.begin_wait()

    @property
    def healthy(self) -> bool:
        # A held step integrates a force from an older state: no longer the exact run.
        return self.held_step_count == 0

    @property
    def waiting_for_force(self) -> bool:
        return self.outage_started_s is not None

    def statistics(self) -> dict[str, Any]:
        return {'timeouts': self.timeout_count, 'resends': self.resend_count,
                'held_steps': self.held_step_count,
                'stale_forces_ignored': self.stale_force_count,
                # Every step integrates the force of its own state, except held ones.
                'force_age_steps_max': 0 if self.held_step_count == 0 else math.nan}

    def summary(self) -> str:
        return ('; lockstep: force age 0 steps at every step'
                if self.held_step_count == 0 else
                f'; lockstep with {self.held_step_count} held steps (not exact)')


class RealtimeLoop(SimulatorLoop):
    """A steady-clock timer at 1/dt_s; each tick integrates one step with the newest
    wall force (held, as a hardware loop would), then publishes the new state.

    Before each step it checks the force's age in steps (``step_index`` of the state it
    answers against the step it is applied at), and at each status period the real
    tick rate; a broken limit is an :class:`Overrun`, handled by ``overrun_policy``.
    """

    mode = 'realtime'

    def __init__(self, host: LoopHost, options: LoopOptions) -> None:
        super().__init__(host, options)
        self.timer = ThreadTicker(options.dt_s, self._on_tick, host.lock)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.timer.cancel()
        self.held: HeldForce | None = None
        #: The held force's vertical force and drag (pitch free; 0 otherwise) [N].
        self.held_pitch_loads: tuple[float, float] = (0.0, 0.0)
        self.awaiting_first: int | None = None
        self.sent_at_s = 0.0
        self.ages = ForceAgeHistogram()
        self.period_ages = ForceAgeHistogram()
        self.arrival_ages = DurationHistogram()
        self.tick_intervals = DurationHistogram()
        self.tick_jitter = DurationHistogram()
        self.tick_count = 0
        self.first_tick_s: float | None = None
        self.last_tick_s: float | None = None
        self.tick_origin: tuple[float, int] = (0.0, 0)
        self.catch_up_step_count = 0
        self.superseded_force_count = 0
        self.last_force_step: int | None = None
        self.health = LoopHealth(self.options.limits, self.options.status_period_s)
        self.overrun_steps = 0            # steps integrated past a limit (policy warn)
        self.overrun_pauses = 0
        self.paused_for: Overrun | None = None
        self.paused_since_s = 0.0
        self.compensated_step_count = 0
        self.offsets_m = np.full(_OFFSET_RING, math.nan)
        self.overrun_log = LogThrottle(1.0)

    def apply(self, options: LoopOptions) -> None:
        super().apply(options)
        self.health.limits = options.limits

    def close(self) -> None:
        self.timer.close()

    # -- publishing and forces ---------------------------------------------------------
    def _publish(self) -> None:
        step_index, _ = self.host.publish_state()
        self.offsets_m[step_index % _OFFSET_RING] = self.host.stepper.lateral_offset_m
        self.sent_at_s = time.monotonic()

    def start(self) -> None:
        self.awaiting_first = self.host.stepper.step_index
        self._publish()

    def on_force(self, message: ForceOnWire, loads: Loads) -> None:
        step_index = int(message.step_index)
        now_s = time.monotonic()
        last = self.last_force_step
        if last is not None and step_index <= last:
            return   # a repeat (a re-sent state) or out of order: the newest is held
        if last is not None:
            # States whose force never reached the loop: dropped by wall_aero or by this
            # subscription's newest-only history (never worked through).
            self.superseded_force_count += step_index - last - 1
        self.last_force_step = step_index
        current = self.host.stepper.step_index
        offset = (self.offsets_m[step_index % _OFFSET_RING]
                  if 0 <= current - step_index < _OFFSET_RING else math.nan)
        self.held = HeldForce(loads.force_n, loads.stiffness_n_per_m, step_index,
                              float(offset), now_s, loads.yaw_moment_n_m)
        self.held_pitch_loads = ((loads.vertical_force_n, loads.drag_force_n)
                                 if isinstance(loads, SpatialLoads) else (0.0, 0.0))
        if self.host.run_state is not RunState.RUNNING:
            return
        if self.awaiting_first is not None and step_index == self.awaiting_first:
            self.awaiting_first = None
            if not self.first_force_seen:
                # The first state's force: from here the wall clock drives the loop.
                self.first_force_seen = True
                self.run_started_s = now_s
            self._start_ticking(now_s)
        elif self.paused_for is not None:
            self._maybe_resume(now_s)

    def _start_ticking(self, now_s: float) -> None:
        self.tick_origin = (now_s, self.host.stepper.step_index)
        self.last_tick_s = None
        self.health.restart_window(now_s)
        self.timer.reset()

    # -- the tick ----------------------------------------------------------------------
    def _on_tick(self) -> None:
        host = self.host
        host.poll_forces()
        if host.run_state is not RunState.RUNNING or self.held is None \
                or self.paused_for is not None:
            return
        now_s = time.monotonic()
        stepper = host.stepper
        self.tick_count += 1
        if self.first_tick_s is None:
            self.first_tick_s = now_s
        if self.last_tick_s is not None:
            interval_s = now_s - self.last_tick_s
            self.tick_intervals.add(interval_s)
            self.tick_jitter.add(abs(interval_s - self.options.dt_s))
        self.last_tick_s = now_s
        overrun = self.health.tick(now_s, stepper.step_index)
        if overrun is not None and self._on_overrun(overrun):
            return
        # Steps due by now since the loop (re)started; a late tick takes the missed
        # steps at once with the force it holds (their ages tell on it).
        origin_s, origin_step = self.tick_origin
        due = int((now_s - origin_s) / self.options.dt_s) + 1 \
            - (stepper.step_index - origin_step)
        steps = max(1, min(due, 1 + self.options.max_catch_up_steps))
        self.catch_up_step_count += steps - 1
        for _ in range(steps):
            held = self.held
            age = stepper.step_index - held.step_index
            overrun = self.health.check_force_age(age, stepper.step_index)
            if overrun is not None:
                if self._on_overrun(overrun):
                    return
                self.overrun_steps += 1
            self.ages.add(age)
            self.period_ages.add(age)
            self.arrival_ages.add(now_s - held.received_s)
            force_n = held.force_n
            if self.options.latency_compensation and age > 0:
                force_n = compensated_force_n(held, stepper.lateral_offset_m)
                self.compensated_step_count += 1
            if not host.integrate(force_n, held.stiffness_n_per_m, held.yaw_moment_n_m,
                                  *self.held_pitch_loads):
                self.timer.cancel()
                return
            self._publish()

    def _on_overrun(self, overrun: Overrun) -> bool:
        """Log it, say it in /diagnostics, apply the policy; True if stepping stops."""
        policy = self.options.overrun_policy
        logger = self.host.get_logger()
        first = self.health.overrun_count == 1
        if policy is OverrunPolicy.WARN:
            if self.overrun_log.due():
                logger.error(f'OVERRUN: {overrun.describe()}; overrun_policy warn: going '
                             f'on, the run is marked unhealthy ({self.health.overrun_count} '
                             f'overruns so far)')
            if first:
                self.host.publish_diagnostics()
            return False
        self.timer.cancel()
        if policy is OverrunPolicy.STOP:
            logger.error(f'OVERRUN: {overrun.describe()}; overrun_policy stop: ending the run')
            self.host.set_run_state(RunState.OVERRUN, overrun.describe())
            return True
        self.overrun_pauses += 1
        self.paused_for = overrun
        self.paused_since_s = time.monotonic()
        logger.error(f'OVERRUN: {overrun.describe()}; overrun_policy pause: not stepping '
                     f'until the force answers the current state'
                     + (' and a status period has passed' if overrun.kind is
                        OverrunKind.TICK_RATE else ''))
        self.host.publish_diagnostics()
        return True

    def _maybe_resume(self, now_s: float) -> None:
        held, overrun = self.held, self.paused_for
        if overrun is None or held is None or held.step_index != self.host.stepper.step_index:
            return
        if overrun.kind is OverrunKind.TICK_RATE \
                and now_s - self.paused_since_s < self.options.status_period_s:
            return
        self.paused_for = None
        self.host.get_logger().info(
            f'loop healthy again: resuming at step {self.host.stepper.step_index} after '
            f'{now_s - self.paused_since_s:.3f} s paused for an overrun')
        self._start_ticking(now_s)
        self.host.publish_diagnostics()

    def on_watchdog(self, now_s: float) -> None:
        if self.host.run_state is not RunState.RUNNING:
            return
        self.host.poll_forces()
        waiting = self.awaiting_first is not None or self.paused_for is not None
        if waiting and now_s - self.sent_at_s >= self.options.timeout_s:
            # The state may be lost while discovery settles: send it again (wall_aero
            # answers a repeated state the same way).
            self._publish()
        if self.paused_for is not None:
            self._maybe_resume(now_s)
        elif self.awaiting_first is None:
            # A timer that stopped ticking altogether is caught here.
            overrun = self.health.check_rate(now_s, self.host.stepper.step_index)
            if overrun is not None:
                self._on_overrun(overrun)

    def pause(self) -> None:
        self.timer.cancel()

    def resume(self) -> None:
        if self.first_force_seen and self.paused_for is None:
            self._start_ticking(time.monotonic())
        elif not self.first_force_seen:
            self.start()

    # -- reports -----------------------------------------------------------------------
    @property
    def healthy(self) -> bool:
        return self.health.healthy

    @property
    def waiting_for_force(self) -> bool:
        return self.paused_for is not None

    def statistics(self) -> dict[str, Any]:
        values: dict[str, Any] = {
            'ticks': self.tick_count, 'catch_up_steps': self.catch_up_step_count,
            'forces_superseded': self.superseded_force_count,
            'overruns': self.health.overrun_count, 'overrun_steps': self.overrun_steps,
            'overrun_pauses': self.overrun_pauses,
            'overrun_policy': self.options.overrun_policy.value,
            'max_force_age_steps': self.options.limits.max_force_age_steps,
            'min_tick_rate_hz': self.options.limits.min_tick_rate_hz,
            'period_tick_rate_hz': self.health.last_window_rate_hz,
            'latency_compensation': self.options.latency_compensation,
            'compensated_steps': self.compensated_step_count,
            'last_overrun': (self.health.last_overrun.describe()
                             if self.health.last_overrun else ''),
        }
        values.update(self.ages.summary('force_age_steps'))
        values.update(self.period_ages.summary('period_force_age_steps'))
        self.period_ages = ForceAgeHistogram()
        values.update(tick_statistics(self.tick_intervals, self.tick_jitter))
        values.update(arrival_statistics(self.arrival_ages))
        return values

    def summary(self) -> str:
        values = self.statistics()
        return (f'; ticks {self.tick_count}, tick rate {values["tick_rate_hz"]:.2f} Hz, '
                f'catch-up steps {self.catch_up_step_count}, jitter p50 '
                f'{values["jitter_p50_s"] * 1e3:.3f} ms, p99 '
                f'{values["jitter_p99_s"] * 1e3:.3f} ms, max '
                f'{values["jitter_max_s"] * 1e3:.3f} ms; force age p50 '
                f'{values["force_age_steps_p50"]:.0f}, p99 '
                f'{values["force_age_steps_p99"]:.0f}, max '
                f'{values["force_age_steps_max"]:.0f} steps, mean '
                f'{values["force_age_steps_mean"]:.3f} steps; overruns '
                f'{self.health.overrun_count} (policy {self.options.overrun_policy.value}); '
                f'forces superseded {self.superseded_force_count}; time since arrival '
                f'(secondary) max {values["time_since_arrival_s_max"] * 1e3:.3f} ms')
