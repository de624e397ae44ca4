"""The simulator node: the physics stepper in a ROS 2 loop with wall_aero.

Graph::

    simulator --LoadState /slung/load_state--> wall_aero --WallForce /slung/wall_force--+
        ^                                                                              |
        +------------------------------------------------------------------------------+

Modes (parameter ``mode``, structural):

``lockstep``
    The simulator publishes LoadState(step k) and only integrates step k when the
    WallForce computed from that very state arrives (same ``step_index`` and the same
    stamp). The loop is driven from the WallForce callback, with no timer on the hot
    path, so it runs as fast as the two processes can pass messages; or, with
    ``real_time_factor`` > 0, no faster than that many times real time. It publishes
    /clock with each step's simulation time, so other nodes can run on sim time.
    Because the floats that reach ``stepper.step`` are exactly those that
    ``WallModel.evaluate`` returned, the run equals the offline ``simulate`` bit for bit.

    A watchdog (a steady-clock timer, not on the hot path) notices when no force came
    within ``timeout_s``: it logs a warning, then by ``timeout_policy``

    - ``pause``: keeps re-sending state k (same stamp; wall_aero is stateless, so the
      answer is the same) every ``timeout_s`` until its force comes, then resumes;
      the run stays exact.
    - ``hold``: integrates step k with the last good force (one step per ``timeout_s``)
      until forces come back; the run is no longer exact, and says so.

    Either way one line is logged when the force comes back, with the outage length.
    Consumers must tolerate a repeated (step_index, stamp) after a timeout.

``realtime``
    A steady-clock timer fires at 1/dt_s; each tick integrates one step with the latest
    wall force received (held over the step, as a hardware loop would), then publishes
    the new state. It reports how old the force it used was (in steps and in seconds
    since it arrived), the tick rate and the tick jitter.

Both modes stop on wall contact or blow-up and say which (a log line and the
``run_state`` in /diagnostics: ``finished``, ``wall_contact`` or ``blew_up``); the node
stays up so ``~/reset`` can start again. A NaN wall force (wall_aero's answer to a
state it cannot evaluate) is rejected with a warning, never integrated.

Services: ``~/reset`` (std_srvs/Trigger) back to step 0; ``~/pause`` (std_srvs/SetBool):
``data=true`` pauses, ``data=false`` resumes (also starts a run when ``autostart`` is
false).

Status: diagnostic_msgs/DiagnosticArray on /diagnostics (transient local) once a
second and at each change of ``run_state``.
"""
from __future__ import annotations

import math
import time
from collections import deque
from typing import Any, Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from std_srvs.srv import SetBool, Trigger

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (TUNNEL_FRAME_ID, diagnostic_status,
                                         load_state_message, stamp_nanoseconds,
                                         wall_force_floats)
from slung_sim.ros_common.parameters import (ParameterSpec, declare_parameters,
                                        declare_physics_parameters, install_validation,
                                        parameter_values, physics_parameter_specs,
                                        rejection_reason)
from slung_sim.ros_common.runner import node_main, side_publisher
from slung_sim.physics import presets
from slung_sim.physics.integrate import PendulumStepper, StepStatus

#: The simulator's own parameters (the physics ones come from the presets' table).
SIMULATOR_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('mode', 'lockstep', read_only=True, choices=('lockstep', 'realtime'),
                  description='lockstep: each step waits for the wall force of its own '
                              'state; realtime: a 1/dt_s wall-clock timer holds the '
                              'latest force.'),
    ParameterSpec('timeout_s', 0.5, minimum=1e-3, maximum=3600.0,
                  description='lockstep: how long a step waits for its wall force before '
                              'the timeout policy applies [s].'),
    ParameterSpec('timeout_policy', 'pause', choices=('pause', 'hold'),
                  description='lockstep, on a timeout: pause (re-send the state until its '
                              'force comes; stays exact) or hold (step with the last '
                              'good force) [-].'),
    ParameterSpec('real_time_factor', 0.0, minimum=0.0, maximum=1e6,
                  description='lockstep: at most this many times real time; 0 = as fast '
                              'as the loop allows [-].'),
    ParameterSpec('max_catch_up_steps', 50, minimum=0, maximum=10_000,
                  description='realtime: after a late tick, up to this many extra steps '
                              '(with the same held force) so simulation time keeps up '
                              'with the wall clock; 0 = never catch up [-].'),
    ParameterSpec('autostart', True, read_only=True,
                  description='Start stepping as soon as wall_aero is connected; if '
                              'false, wait for ~/pause with data=false.'),
    ParameterSpec('publish_clock', True, read_only=True,
                  description='Publish /clock with the simulation time of each step '
                              '(while it has a subscriber).'),
    ParameterSpec('frame_id', TUNNEL_FRAME_ID, read_only=True,
                  description='frame_id of the published LoadState (the tunnel frame).'),
    ParameterSpec('status_period_s', 1.0, minimum=0.01, maximum=3600.0, read_only=True,
                  description='Period of the /diagnostics status, on the steady clock [s].'),
)

#: Services, relative to the node's name.
RESET_SERVICE: str = '~/reset'
PAUSE_SERVICE: str = '~/pause'

#: Values of ``run_state`` in the diagnostics.
RUN_WAITING = 'waiting_for_wall_aero'
RUN_READY = 'ready'
RUN_RUNNING = 'running'
RUN_PAUSED = 'paused'
RUN_FINISHED = 'finished'
RUN_WALL_CONTACT = 'wall_contact'
RUN_BLEW_UP = 'blew_up'
_STOPPED = (RUN_FINISHED, RUN_WALL_CONTACT, RUN_BLEW_UP)

#: Period of the lockstep watchdog and of the start-up graph check [s].
_WATCHDOG_PERIOD_S: float = 0.02


class SimulatorNode(Node):
    """The simulator; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('simulator')
        physics_values = declare_physics_parameters(self)
        self._physics_names = tuple(physics_values)
        self._physics_specs = physics_parameter_specs(physics_values)
        options = declare_parameters(self, SIMULATOR_SPECS)
        self._config = presets.ExperimentConfig.from_parameters(physics_values)
        self._mode: str = options['mode']
        self._timeout_s: float = options['timeout_s']
        self._timeout_policy: str = options['timeout_policy']
        self._real_time_factor: float = options['real_time_factor']
        self._max_catch_up_steps: int = options['max_catch_up_steps']
        self._frame_id: str = options['frame_id']
        self._publish_clock: bool = options['publish_clock']
        self._stepper = PendulumStepper(self._config)
        self._step_count = self._config.step_count
        self._centre_distance_m = self._config.centre_distance_m

        install_validation(self, self._physics_specs + list(SIMULATOR_SPECS),
                           current=self._current_values, check_consistency=self._check,
                           apply=self._apply)

        self._state_publisher = self.create_publisher(
            LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
        self._clock_publisher = side_publisher(
            self, ClockMessage, '/clock', qos.CLOCK_QOS) if self._publish_clock else None
        self._diagnostics_publisher = side_publisher(
            self, DiagnosticArray, '/diagnostics', qos.STATUS_QOS)
        self._force_subscription = self.create_subscription(
            WallForce, qos.WALL_FORCE_TOPIC, self._on_wall_force, qos.STATE_QOS)
        self.create_service(Trigger, RESET_SERVICE, self._on_reset)
        self.create_service(SetBool, PAUSE_SERVICE, self._on_pause)

        # Timers run on the steady clock: the simulator is the source of sim time and
        # must never wait on it.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._run_state = RUN_WAITING
        self._stop_reason = ''
        self._autostart: bool = options['autostart']
        self._start_requested = self._autostart
        self._reset_counters()
        self._watchdog = self.create_timer(_WATCHDOG_PERIOD_S, self._on_watchdog,
                                           clock=self._steady)
        self._tick_timer = None
        if self._mode == 'realtime':
            self._tick_timer = self.create_timer(self._config.dt_s, self._on_tick,
                                                 clock=self._steady, autostart=False)
        # The status is sent from the watchdog (one timer fewer in every wait).
        self._status_period_s: float = options['status_period_s']
        self._last_status_s = -math.inf
        self.get_logger().info(
            f'{self._mode} simulator ready: wall_model={self._config.wall_model}, '
            f'forcing={self._config.forcing}, dt={self._config.dt_s} s, '
            f'{self._step_count} steps; waiting for wall_aero on {qos.WALL_FORCE_TOPIC}')

    # -- parameters ------------------------------------------------------------------
    def _current_values(self) -> dict[str, Any]:
        return parameter_values(self, [*self._physics_names,
                                       *(spec.name for spec in SIMULATOR_SPECS)])

    def _check(self, values: dict[str, Any]) -> Optional[str]:
        return rejection_reason(presets.ExperimentConfig.from_parameters,
                                {name: values[name] for name in self._physics_names})

    def _apply(self, values: dict[str, Any]) -> None:
        self._timeout_s = values['timeout_s']
        self._timeout_policy = values['timeout_policy']
        self._max_catch_up_steps = values['max_catch_up_steps']
        if values['real_time_factor'] != self._real_time_factor:
            self._real_time_factor = values['real_time_factor']
            self._anchor_pace()
        config = presets.ExperimentConfig.from_parameters(
            {name: values[name] for name in self._physics_names})
        if config != self._config:
            self._config = config
            self._stepper = self._stepper.continued(config)
            self._step_count = config.step_count
            self.get_logger().info(
                f'physics changed at step {self._stepper.step_index}: forcing '
                f'{config.forcing} (amplitude {config.forcing_amplitude_n} N, frequency '
                f'{config.forcing_frequency_rad_s} rad/s, phase {config.forcing_phase_rad} '
                f'rad, gain {config.forcing_gain_s} s), damping '
                f'{config.damping_n_m_s_per_rad} N m s/rad, duration {config.duration_s} s')
            if self._run_state == RUN_FINISHED \
                    and self._stepper.step_index < self._step_count:
                self._set_run_state(RUN_RUNNING, 'run extended')
                self._begin_wait()

    # -- state machine ---------------------------------------------------------------
    def _reset_counters(self) -> None:
        self._awaited: Optional[tuple[int, int]] = None   # (step_index, stamp ns)
        self._sent_at_s = 0.0
        self._resend_count = 0
        self._timeout_count = 0
        self._held_step_count = 0
        self._outage_started_s: Optional[float] = None
        self._first_force_seen = False
        self._nan_force_count = 0
        self._stale_force_count = 0
        self._stashed_force: Optional[WallForce] = None
        self._last_force: Optional[tuple[float, float, int, float]] = None  # f, k, ks, t
        self._force_ages_steps: deque[int] = deque(maxlen=10_000)
        self._force_ages_s: deque[float] = deque(maxlen=10_000)
        self._tick_intervals_s: deque[float] = deque(maxlen=10_000)
        self._last_tick_s: Optional[float] = None
        self._tick_origin: Optional[tuple[float, int]] = None   # (wall s, step index)
        self._catch_up_step_count = 0
        self._rate_window: deque[float] = deque(maxlen=2)
        self._run_started_s = 0.0
        self._anchor_pace()

    def _anchor_pace(self) -> None:
        """Pace from now on as if step ``k`` had been due now (after a pause or change)."""
        time_s = self._stepper.time_s if hasattr(self, '_stepper') else 0.0
        rtf = getattr(self, '_real_time_factor', 0.0)
        self._pace_origin_s = time.monotonic() - (time_s / rtf if rtf > 0.0 else 0.0)

    def _set_run_state(self, run_state: str, why: str = '') -> None:
        if run_state == self._run_state:
            return
        self._run_state = run_state
        stepper = self._stepper
        text = (f'run_state {run_state} at step {stepper.step_index} '
                f'(t={stepper.time_s:.6g} s)' + (f': {why}' if why else ''))
        if run_state in (RUN_WALL_CONTACT, RUN_BLEW_UP):
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)
        self._publish_diagnostics()

    def _graph_ready(self) -> bool:
        return (self._state_publisher.get_subscription_count() > 0
                and self._force_subscription.get_publisher_count() > 0)

    def _start_run(self) -> None:
        self._run_started_s = time.monotonic()
        self._anchor_pace()
        self._set_run_state(RUN_RUNNING, 'wall_aero connected' if self._autostart
                            else 'started')
        self._begin_wait()

    # -- publishing --------------------------------------------------------------------
    def _publish_state(self) -> tuple[int, int]:
        stepper = self._stepper
        message = load_state_message(
            stepper.step_index, stepper.time_s, stepper.swing_angle_rad,
            stepper.swing_rate_rad_s, self._centre_distance_m,
            source=LoadState.SOURCE_SIM, frame_id=self._frame_id)
        self._state_publisher.publish(message)
        # Only when someone listens: a /clock nobody reads costs the loop 7-20% of its
        # rate (measured with the simulator and wall_aero alone).
        clock = self._clock_publisher
        if clock is not None and clock.get_subscription_count() > 0:
            clock.publish(ClockMessage(clock=message.header.stamp))
        return message.step_index, stamp_nanoseconds(message.header.stamp)

    def _begin_wait(self) -> None:
        """Publish the current state and wait for its force (lockstep and the first
        realtime step)."""
        self._awaited = self._publish_state()
        self._sent_at_s = time.monotonic()

    # -- the loop ----------------------------------------------------------------------
    def _on_wall_force(self, message: WallForce) -> None:
        if self._mode == 'realtime':
            self._on_realtime_force(message)
            return
        awaited = self._awaited
        if awaited is None or message.step_index != awaited[0] \
                or stamp_nanoseconds(message.header.stamp) != awaited[1]:
            self._stale_force_count += 1
            return
        floats = wall_force_floats(message)
        if floats is None:
            self._reject_nan_force(message)
            return
        if self._run_state == RUN_PAUSED:
            self._stashed_force = message
            return
        if self._run_state != RUN_RUNNING:
            return
        if not self._first_force_seen:
            # The loop is closed from here; the run's rate is counted from here.
            self._first_force_seen = True
            self._run_started_s = time.monotonic()
        if self._outage_started_s is not None:
            self._report_recovery()
        self._advance(floats)

    def _advance(self, floats: tuple[float, float]) -> None:
        """Integrate one step with ``floats`` = (force N, stiffness N/m), then publish
        the next state (lockstep) unless the run stopped."""
        self._awaited = None
        self._last_force = (floats[0], floats[1], self._stepper.step_index,
                            time.monotonic())
        if not self._integrate(floats):
            return
        if self._real_time_factor > 0.0:
            due_s = self._pace_origin_s + self._stepper.time_s / self._real_time_factor
            delay_s = due_s - time.monotonic()
            if delay_s > 0.0:
                # Short by construction (one step at the chosen factor); services are
                # served between steps.
                time.sleep(delay_s)
        self._begin_wait()

    def _integrate(self, floats: tuple[float, float]) -> bool:
        """One stepper step; True if the run goes on (not stopped or finished)."""
        outcome = self._stepper.step(floats[0], floats[1])
        if outcome.status is not StepStatus.OK:
            self._stop_reason = outcome.message or outcome.status.label
            self._publish_state()
            self._set_run_state(RUN_WALL_CONTACT if outcome.status is StepStatus.WALL_CONTACT
                                else RUN_BLEW_UP, self._stop_reason)
            return False
        if self._stepper.step_index >= self._step_count:
            self._publish_state()
            elapsed = time.monotonic() - self._run_started_s
            self._stop_reason = 'duration reached'
            summary = (f'{self._stepper.step_index} steps in {elapsed:.3f} s '
                       f'({self._stepper.step_index / max(elapsed, 1e-9):.0f} steps/s)')
            if self._mode == 'realtime':
                stats = realtime_statistics(
                    np.asarray(self._tick_intervals_s), np.asarray(self._force_ages_steps),
                    np.asarray(self._force_ages_s), self._config.dt_s)
                summary += (f'; tick rate {stats["tick_rate_hz"]:.2f} Hz, jitter p50 '
                            f'{stats["jitter_p50_s"] * 1e3:.3f} ms, p99 '
                            f'{stats["jitter_p99_s"] * 1e3:.3f} ms, max '
                            f'{stats["jitter_max_s"] * 1e3:.3f} ms; force age mean '
                            f'{stats["force_age_steps_mean"]:.3f} steps, max '
                            f'{stats["force_age_s_max"] * 1e3:.3f} ms')
            self._set_run_state(RUN_FINISHED, summary)
            return False
        return True

    def _reject_nan_force(self, message: WallForce) -> None:
        self._nan_force_count += 1
        self.get_logger().warning(
            f'rejected a non-finite wall force for step {message.step_index} '
            f'(lateral_force_n={message.lateral_force_n}, stiffness_n_per_m='
            f'{message.stiffness_n_per_m}); not integrated '
            f'({self._nan_force_count} so far)', throttle_duration_sec=1.0)

    def _report_recovery(self) -> None:
        outage_s = time.monotonic() - self._outage_started_s
        self.get_logger().info(
            f'wall force back at step {self._stepper.step_index} after {outage_s:.3f} s; '
            f'resuming ({self._resend_count} re-sends, {self._held_step_count} held '
            f'steps so far)')
        self._outage_started_s = None
        self._anchor_pace()

    def _on_watchdog(self) -> None:
        if time.monotonic() - self._last_status_s >= self._status_period_s:
            self._publish_diagnostics()
        if self._run_state == RUN_WAITING:
            if self._graph_ready():
                self._set_run_state(RUN_READY, 'wall_aero connected')
            else:
                return
        if self._run_state == RUN_READY:
            if self._start_requested:
                self._start_run()
            return
        if self._run_state != RUN_RUNNING or self._awaited is None:
            return
        now_s = time.monotonic()
        if not self._first_force_seen:
            # The first state can be lost while discovery settles: re-send it quietly
            # (wall_aero answers a repeated state the same way).
            if now_s - self._sent_at_s >= self._timeout_s:
                self._resend_count += 1
                self._begin_wait()
            return
        if now_s - self._sent_at_s < self._timeout_s:
            return
        stepper = self._stepper
        if self._outage_started_s is None:
            self._outage_started_s = self._sent_at_s
            self._timeout_count += 1
            self.get_logger().warning(
                f'timeout: no wall force for step {stepper.step_index} '
                f'(t={stepper.time_s:.6g} s) within {self._timeout_s} s; '
                + ('pausing and re-sending the state until it comes'
                   if self._timeout_policy == 'pause' or self._last_force is None
                   else 'holding the last force until forces come back'))
        if self._timeout_policy == 'hold' and self._last_force is not None \
                and self._mode == 'lockstep':
            self._held_step_count += 1
            self._advance(self._last_force[:2])
            return
        self._resend_count += 1
        self._begin_wait()

    # -- realtime ----------------------------------------------------------------------
    def _on_realtime_force(self, message: WallForce) -> None:
        floats = wall_force_floats(message)
        if floats is None:
            self._reject_nan_force(message)
            return
        received_s = time.monotonic()
        self._last_force = (floats[0], floats[1], message.step_index, received_s)
        if not self._first_force_seen and self._awaited is not None \
                and message.step_index == self._awaited[0]:
            # The first state's force: from here the wall clock drives the loop.
            self._first_force_seen = True
            self._run_started_s = received_s
            self._awaited = None
            if self._run_state == RUN_RUNNING:
                self._last_tick_s = None
                self._tick_timer.reset()

    def _on_tick(self) -> None:
        if self._run_state != RUN_RUNNING or self._last_force is None:
            return
        now_s = time.monotonic()
        if self._last_tick_s is not None:
            self._tick_intervals_s.append(now_s - self._last_tick_s)
        else:
            self._tick_origin = (now_s, self._stepper.step_index)
        self._last_tick_s = now_s
        # Steps due by now since the loop (re)started; a late tick (the machine was
        # busy, the timer skipped a period) takes the missed steps at once, with the
        # force it holds, so simulation time keeps up with the wall clock.
        origin_s, origin_step = self._tick_origin
        due = int((now_s - origin_s) / self._config.dt_s) + 1 \
            - (self._stepper.step_index - origin_step)
        steps = max(1, min(due, 1 + self._max_catch_up_steps))
        self._catch_up_step_count += steps - 1
        for _ in range(steps):
            force_n, stiffness_n_per_m, force_step, received_s = self._last_force
            self._force_ages_steps.append(self._stepper.step_index - force_step)
            self._force_ages_s.append(now_s - received_s)
            if not self._integrate((force_n, stiffness_n_per_m)):
                self._tick_timer.cancel()
                return
            self._publish_state()

    # -- services ----------------------------------------------------------------------
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response,
                  ) -> Trigger.Response:
        if self._tick_timer is not None:
            self._tick_timer.cancel()
        self._stepper.reset()
        previous = self._run_state
        self._reset_counters()
        self._stop_reason = ''
        if previous in (RUN_WAITING, RUN_READY):
            response.success, response.message = True, f'reset; still {previous}'
            return response
        self._run_state = RUN_READY
        self._start_requested = True
        self.get_logger().info('reset to step 0')
        self._start_run()
        response.success, response.message = True, 'reset to step 0; running'
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response,
                  ) -> SetBool.Response:
        if request.data:
            if self._run_state != RUN_RUNNING:
                response.success = False
                response.message = f'not running (run_state {self._run_state})'
                return response
            self._set_run_state(RUN_PAUSED, 'pause requested')
            if self._tick_timer is not None:
                self._tick_timer.cancel()
            response.success, response.message = True, 'paused'
            return response
        if self._run_state in (RUN_WAITING, RUN_READY):
            self._start_requested = True
            response.success = True
            response.message = ('starting' if self._run_state == RUN_READY
                                else 'will start once wall_aero is connected')
            self._on_watchdog()
            return response
        if self._run_state != RUN_PAUSED:
            response.success = False
            response.message = f'not paused (run_state {self._run_state})'
            return response
        self._set_run_state(RUN_RUNNING, 'resume requested')
        self._anchor_pace()
        if self._mode == 'realtime':
            if self._first_force_seen:
                self._last_tick_s = None
                self._tick_timer.reset()
            else:
                self._begin_wait()
        else:
            stashed, self._stashed_force = self._stashed_force, None
            if stashed is not None and self._awaited is not None \
                    and stashed.step_index == self._awaited[0]:
                self._first_force_seen = True
                self._advance(wall_force_floats(stashed))
            else:
                self._begin_wait()
        response.success, response.message = True, 'resumed'
        return response

    # -- status ------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        stepper = self._stepper
        now_s = time.monotonic()
        self._last_status_s = now_s
        self._rate_window.append((now_s, stepper.step_index))
        steps_per_s = math.nan
        if len(self._rate_window) == 2:
            (t0, k0), (t1, k1) = self._rate_window
            if t1 > t0:
                steps_per_s = (k1 - k0) / (t1 - t0)
        values: dict[str, Any] = {
            'mode': self._mode, 'run_state': self._run_state,
            'stop_reason': self._stop_reason,
            'step_index': stepper.step_index, 'time_s': stepper.time_s,
            'step_count': self._step_count, 'steps_per_s': steps_per_s,
            'swing_angle_rad': stepper.swing_angle_rad,
            'timeouts': self._timeout_count, 'resends': self._resend_count,
            'held_steps': self._held_step_count,
            'catch_up_steps': self._catch_up_step_count,
            'nan_forces_rejected': self._nan_force_count,
            'stale_forces_ignored': self._stale_force_count,
            'waiting_for_force': self._outage_started_s is not None,
            # Matched subscriptions of the LoadState publisher: a launcher waits for
            # every listener before it starts a run with autostart false.
            'load_state_subscribers': self._state_publisher.get_subscription_count(),
        }
        if self._mode == 'realtime':
            values.update(realtime_statistics(
                np.asarray(self._tick_intervals_s), np.asarray(self._force_ages_steps),
                np.asarray(self._force_ages_s), self._config.dt_s))
        level = DiagnosticStatus.OK
        message = self._run_state
        if self._run_state in (RUN_WALL_CONTACT, RUN_BLEW_UP):
            level, message = DiagnosticStatus.ERROR, f'{self._run_state}: {self._stop_reason}'
        elif self._outage_started_s is not None:
            level, message = DiagnosticStatus.WARN, 'waiting for the wall force (timeout)'
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(f'{self.get_name()}: run', level, message, values)]
        self._diagnostics_publisher.publish(array)


def realtime_statistics(tick_intervals_s: np.ndarray, force_ages_steps: np.ndarray,
                        force_ages_s: np.ndarray, dt_s: float) -> dict[str, float]:
    """Rate, jitter and force-age figures of a realtime run.

    Parameters
    ----------
    tick_intervals_s : ndarray, shape (n,)
        Wall-clock intervals between successive ticks [s].
    force_ages_steps : ndarray, shape (m,)
        For each step, how many steps old the force it held was [-].
    force_ages_s : ndarray, shape (m,)
        For each step, the time since that force arrived [s].
    dt_s : float
        The nominal tick period [s].

    Returns
    -------
    dict
        ``tick_rate_hz``, ``jitter_p50_s``, ``jitter_p99_s``, ``jitter_max_s`` (jitter
        is ``|interval - dt|``), ``force_age_steps_mean``, ``force_age_steps_max``,
        ``force_age_s_mean``, ``force_age_s_max``; NaN when there is no sample yet.
    """
    stats = {name: math.nan for name in (
        'tick_rate_hz', 'jitter_p50_s', 'jitter_p99_s', 'jitter_max_s',
        'force_age_steps_mean', 'force_age_steps_max', 'force_age_s_mean',
        'force_age_s_max')}
    if tick_intervals_s.size:
        jitter = np.abs(tick_intervals_s - dt_s)
        stats['tick_rate_hz'] = float(1.0 / np.mean(tick_intervals_s))
        stats['jitter_p50_s'] = float(np.percentile(jitter, 50))
        stats['jitter_p99_s'] = float(np.percentile(jitter, 99))
        stats['jitter_max_s'] = float(np.max(jitter))
    if force_ages_steps.size:
        stats['force_age_steps_mean'] = float(np.mean(force_ages_steps))
        stats['force_age_steps_max'] = float(np.max(force_ages_steps))
        stats['force_age_s_mean'] = float(np.mean(force_ages_s))
        stats['force_age_s_max'] = float(np.max(force_ages_s))
    return stats


main = node_main(SimulatorNode)
