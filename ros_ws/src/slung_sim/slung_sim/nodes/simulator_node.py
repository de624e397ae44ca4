"""The simulator node: the physics stepper in a ROS 2 loop with wall_aero.

Graph::

    simulator --LoadState /slung/load_state--> wall_aero --WallForce /slung/wall_force--+
        ^                                                                              |
        +------------------------------------------------------------------------------+

Modes (parameter ``mode``, structural), each a loop of ``simulator_loops``:

``lockstep``
    The simulator publishes LoadState(step k) and only integrates step k when the
    WallForce computed from that very state arrives (same ``step_index`` and stamp).
    The loop is driven from the WallForce callback, with no timer on the hot path, so
    it runs as fast as the two processes can pass messages; or, with
    ``real_time_factor`` > 0, no faster than that many times real time. Because the
    floats that reach ``stepper.step`` are exactly those ``WallModel.evaluate``
    returned, the run equals the offline ``simulate`` bit for bit. A watchdog notices
    when no force came within ``timeout_s``: ``timeout_policy`` ``pause`` re-sends
    state k until its force comes (the run stays exact), ``hold`` steps on with the
    last good force (no longer exact, and the run says so). Consumers must tolerate a
    repeated (step_index, stamp) after a timeout.

``realtime``
    A steady-clock timer fires at 1/dt_s; each tick integrates one step with the
    newest wall force received (held over the step, as a hardware loop would), then
    publishes the new state. Before each step the force's age in steps (exact, from
    ``step_index``) is checked against ``max_force_age_steps``, and over each status
    period the real tick rate (catch-up steps are not ticks) against
    ``min_tick_rate_fraction / dt_s``. A broken limit is an *overrun*: an error line at
    once, an ERROR in /diagnostics, and ``overrun_policy``: ``warn`` goes on, marked;
    ``pause`` stops stepping until the force answers the current state again; ``stop``
    ends the run (run_state ``overrun``). ``latency_compensation`` corrects the held
    force for the state it came from (``slung_sim.loop.latency``).

Yaw (``yaw_mode``, structural, from ``slung_sim.physics.yaw.parameters``): ``locked``
(the default) steps the pendulum (``PendulumStepper``) and publishes yaw 0; ``free``
steps roll and yaw (``physics.coupled_stepper.CoupledStepper``) with the lateral force
and the yaw moment of each WallForce held over the step, publishes the yaw angle and
rate, and needs ``forcing: none`` and a wall_aero with ``yaw_mode: free`` (a WallForce
without a yaw moment is rejected, with the fix named). Lockstep with yaw free equals
``simulate_coupled(config, yaw, Scheme.HELD)`` bit for bit.

Pitch (``pitch_mode``, structural, from ``slung_sim.physics.spatial.parameters``):
``locked`` (the default) is the above exactly; ``free`` steps roll, pitch and yaw
(``physics.spatial.SpatialStepper``) with the lateral, vertical and drag forces and the
yaw moment of each WallForce (contract version 3) held over the step, publishes the pitch
angle and rate and the centre ``l (sin p, cos p sin r, -cos p cos r)``, and needs
``forcing: none`` and a wall_aero with ``pitch_mode: free`` (a WallForce without the
pitch loads is rejected, with the fix named). Lockstep with pitch free equals
``simulate_spatial(config, yaw, pitch, Scheme.HELD)`` bit for bit.

Both modes stop on wall contact or blow-up and say which; the node stays up so
``~/reset`` can start again. A NaN wall force is rejected with a warning, never
integrated. Services: ``~/reset`` (std_srvs/Trigger) back to step 0; ``~/pause``
(std_srvs/SetBool): ``data=true`` pauses, ``data=false`` resumes (also starts a run
when ``autostart`` is false). Status: diagnostic_msgs/DiagnosticArray on /diagnostics
(transient local) every ``status_period_s`` and at each change of ``run_state``, with
``loop_health`` (``ok`` or ``overrun``) that the monitor copies onto its verdicts.
"""
from __future__ import annotations

import functools
import gc
import math
import threading
import time
from collections import deque
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from std_srvs.srv import SetBool, Trigger

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.errors import SlungSimError
from slung_sim.loop.health import LoopLimits, OverrunPolicy, RunState
from slung_sim.loop.scheduling import (
    MAX_LOOP_PRIORITY,
    shorten_gil_switch_interval,
    use_realtime_priority,
)
from slung_sim.loop.wire import pack_load_state, stamp_parts
from slung_sim.nodes.simulator_forces import ForceIntake, free_pitch_problem, free_yaw_problem
from slung_sim.nodes.simulator_loops import LockstepLoop, LoopOptions, RealtimeLoop, SimulatorLoop
from slung_sim.nodes.simulator_status import RunStatus, run_status
from slung_sim.physics import presets
from slung_sim.physics.pendulum.integrate import PendulumStepper
from slung_sim.physics.pendulum.load import centre_kinematics
from slung_sim.physics.pendulum.stepper import StepStatus
from slung_sim.physics.spatial.parameters import PitchConfig
from slung_sim.physics.spatial.stepper import SpatialStepper
from slung_sim.physics.yaw.stepper import CoupledStepper
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (
    TUNNEL_FRAME_ID,
    centre_with_pitch,
    diagnostic_status,
)
from slung_sim.ros_common.executors import LostWakeupRescue, take_waiting
from slung_sim.ros_common.parameters import (
    ParameterSpec,
    declare_parameters,
    declare_physics_parameters,
    install_validation,
    parameter_values,
    physics_parameter_specs,
    rejection_reason,
)
from slung_sim.ros_common.pitch_parameters import PITCH_SPECS, declare_pitch_parameters
from slung_sim.ros_common.runner import node_main, side_publisher
from slung_sim.ros_common.tunnel_speed import FOLLOW_SPEC, TunnelSpeedFollower
from slung_sim.ros_common.yaw_parameters import YAW_SPECS, declare_yaw_parameters
from slung_sim.topics import LIVE_LOAD_STATE_TOPIC, LOAD_STATE_TOPIC, WALL_FORCE_TOPIC

#: The simulator's own parameters (the physics ones come from the presets' table).
SIMULATOR_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('mode', 'lockstep', read_only=True, choices=('lockstep', 'realtime'),
                  description='lockstep: each step waits for the wall force of its own '
                              'state; realtime: a 1/dt_s wall-clock timer holds the '
                              'newest force.'),
    ParameterSpec('timeout_s', 0.5, minimum=1e-3, maximum=3600.0,
                  description='lockstep: how long a step waits for its wall force before '
                              'the timeout policy applies; realtime: how often the state '
                              'is re-sent while waiting for a force to start or resume [s].'),
    ParameterSpec('timeout_policy', 'pause', choices=('pause', 'hold'),
                  description='lockstep, on a timeout: pause (re-send the state until its '
                              'force comes; stays exact) or hold (step with the last '
                              'good force) [-].'),
    ParameterSpec('real_time_factor', 0.0, minimum=0.0, maximum=1e6,
                  description='lockstep: at most this many times real time; 0 = as fast '
                              'as the loop allows [-].'),
    ParameterSpec('max_catch_up_steps', 2, minimum=0, maximum=10_000,
                  description='realtime: after a late tick, up to this many extra steps '
                              '(with the same held force; their ages count) so simulation '
                              'time keeps up with the wall clock; 0 = never catch up. '
                              'More lengthens a late tick and so the next one [-].'),
    ParameterSpec('max_force_age_steps', 2, minimum=0, maximum=1_000_000,
                  description='realtime: the oldest force (steps between the state it '
                              'answers and the step it is applied at) integrated without '
                              'an overrun [steps].'),
    ParameterSpec('min_tick_rate_fraction', 0.95, minimum=0.0, maximum=1.0,
                  description='realtime: the least tick rate over a status period, as a '
                              'fraction of 1/dt_s, below which the loop overruns [-].'),
    ParameterSpec('overrun_policy', 'warn', choices=tuple(p.value for p in OverrunPolicy),
                  description='realtime, on an overrun: warn (go on, the run is marked), '
                              'pause (stop stepping until the loop is healthy) or stop '
                              '(end the run with the reason) [-].'),
    ParameterSpec('latency_compensation', False,
                  description='realtime: integrate F + dF/dy (y_now - y_k) instead of the '
                              'held F computed at state k [-].'),
    ParameterSpec('realtime_priority', 0, minimum=0, maximum=MAX_LOOP_PRIORITY, read_only=True,
                  description='realtime: the tick thread\'s SCHED_FIFO priority, ahead of '
                              'ordinary work on the machine (needs CAP_SYS_NICE; without '
                              'it, one warning and the ordinary scheduler); 0 = the '
                              'ordinary scheduler [-].'),
    ParameterSpec('autostart', True, read_only=True,
                  description='Start stepping as soon as wall_aero is connected; if '
                              'false, wait for ~/pause with data=false.'),
    ParameterSpec('publish_clock', True, read_only=True,
                  description='Publish /clock with the simulation time of each step '
                              '(while it has a subscriber).'),
    ParameterSpec('frame_id', TUNNEL_FRAME_ID, read_only=True,
                  description='frame_id of the published LoadState (the tunnel frame).'),
    ParameterSpec('status_period_s', 1.0, minimum=0.01, maximum=3600.0, read_only=True,
                  description='Period of the /diagnostics status and of the tick-rate '
                              'check, on the steady clock [s].'),
    ParameterSpec('live_view_period_steps', 20, minimum=0, maximum=1_000_000, read_only=True,
                  description='Every this many steps, a copy of the state on '
                              '/slung/live/load_state for the live view, while it listens '
                              '(20: 50 Hz at dt = 1 ms); 0 = none [steps].'),
    FOLLOW_SPEC,
)

#: The steppers the node holds: pendulum (yaw locked), coupled (yaw free) or spatial
#: (pitch free).
Stepper = PendulumStepper | CoupledStepper | SpatialStepper

#: Services, relative to the node's name.
RESET_SERVICE: str = '~/reset'
PAUSE_SERVICE: str = '~/pause'

#: Period of the watchdog and of the start-up graph check [s].
_WATCHDOG_PERIOD_S: float = 0.02


def loop_options(values: dict[str, Any], dt_s: float) -> LoopOptions:
    """The loop's view of the simulator's parameters."""
    return LoopOptions(
        dt_s=dt_s, timeout_s=values['timeout_s'], timeout_policy=values['timeout_policy'],
        real_time_factor=values['real_time_factor'],
        max_catch_up_steps=values['max_catch_up_steps'],
        limits=LoopLimits(values['max_force_age_steps'], values['min_tick_rate_fraction'],
                          dt_s),
        overrun_policy=OverrunPolicy(values['overrun_policy']),
        latency_compensation=values['latency_compensation'],
        status_period_s=values['status_period_s'])


class SimulatorNode(Node):
    """The simulator; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('simulator')
        # The real-time loop ticks on a thread of its own; every other entry into the loop
        # (executor callbacks) holds this lock too.
        self.lock = threading.RLock()
        physics_values = declare_physics_parameters(self)
        self._physics_names = tuple(physics_values)
        self._physics_specs = physics_parameter_specs(physics_values)
        options = declare_parameters(self, SIMULATOR_SPECS)
        self.yaw, _ = declare_yaw_parameters(self)
        self.pitch: PitchConfig = declare_pitch_parameters(self)[0]
        self._pitch_free = not self.pitch.locked
        self.config = presets.ExperimentConfig.from_parameters(physics_values)
        problem = free_yaw_problem(self.config, self.yaw) \
            or free_pitch_problem(self.config, self.pitch)
        if problem:
            raise SlungSimError(problem)
        self._mode: str = options['mode']
        self._frame_id: str = options['frame_id']
        self._frame_id_bytes = self._frame_id.encode('utf-8')
        self.stepper: Stepper = (
            SpatialStepper(self.config, self.yaw, self.pitch) if self._pitch_free
            else PendulumStepper(self.config) if self.yaw.locked
            else CoupledStepper(self.config, self.yaw))
        self.forces = ForceIntake(self.get_logger(), not self.yaw.locked, self._pitch_free)
        install_validation(self, self._physics_specs + list(SIMULATOR_SPECS) + list(YAW_SPECS)
                           + list(PITCH_SPECS),
                           current=self._current_values, check_consistency=self._check,
                           apply=self._locked(self._apply))

        self._state_publisher = self.create_publisher(
            LoadState, LOAD_STATE_TOPIC, qos.STREAM_QOS)
        self._live_period_steps: int = options['live_view_period_steps']
        self._live_publisher = side_publisher(
            self, LoadState, LIVE_LOAD_STATE_TOPIC, qos.STREAM_QOS) \
            if self._live_period_steps else None
        self._live_listened = False   # refreshed by the watchdog, off the hot path
        self._live_subscribers = 0    # the count it was refreshed from
        self._clock_publisher = side_publisher(
            self, ClockMessage, '/clock', qos.CLOCK_QOS) if options['publish_clock'] else None
        self._diagnostics_publisher = side_publisher(
            self, DiagnosticArray, '/diagnostics', qos.STATUS_QOS)
        # Lockstep is driven from the WallForce callback. The real-time loop takes the
        # newest force itself at each tick (``poll_forces``), through a reader node that
        # no executor spins: one wake-up per step (the timer's) instead of two.
        self._force_reader: Node | None = None
        if self._mode == 'realtime':
            self._force_reader = Node(f'{self.get_name()}_force_reader',
                                      context=self.context, start_parameter_services=False)
        self._force_subscription = (self._force_reader or self).create_subscription(
            WallForce, WALL_FORCE_TOPIC, self._on_wall_force, qos.CONTROL_QOS, raw=True)
        # Lockstep waits on this subscription's callback: the watchdog takes what it
        # holds if the executor did not call it (executors.LostWakeupRescue).
        self._force_rescue = (LostWakeupRescue(self._force_subscription, self._on_wall_force)
                              if self._force_reader is None else None)
        self.create_service(Trigger, RESET_SERVICE, self._locked(self._on_reset))
        self.create_service(SetBool, PAUSE_SERVICE, self._locked(self._on_pause))
        self._speed_follower = TunnelSpeedFollower(
            self, self.config.freestream_speed_m_s, self._follow_speed, self.lock) \
            if options['follow_tunnel_speed'] else None

        # Timers run on the steady clock: the simulator is the source of sim time and
        # must never wait on it.
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.run_state = RunState.WAITING
        self._stop_reason = ''
        self._autostart: bool = options['autostart']
        self._start_requested = self._autostart
        self._rate_window: deque[tuple[float, int]] = deque(maxlen=2)
        if self._mode == 'realtime':
            # The tick thread shares the GIL with the executor's: a short switch
            # interval bounds how long a due tick waits for it.
            shorten_gil_switch_interval()
            self._use_priority(options['realtime_priority'])
        loop_type = RealtimeLoop if self._mode == 'realtime' else LockstepLoop
        self.loop: SimulatorLoop = loop_type(self, loop_options(options, self.config.dt_s))
        self.create_timer(_WATCHDOG_PERIOD_S, self._on_watchdog_timer, clock=self.steady)
        # The status is sent from the watchdog (one timer fewer in every wait).
        self._status_period_s: float = options['status_period_s']
        self._last_status_s = -math.inf
        # What start-up built lives as long as the node: out of the collector's reach,
        # so that a full collection in the run scans only what the run made (one of
        # the start-up's objects took tens of ms, steps of a 1 kHz real-time loop).
        gc.collect()
        gc.freeze()
        self.get_logger().info(
            f'{self._mode} simulator ready: wall_model={self.config.wall_model}, '
            f'forcing={self.config.forcing}, yaw {"locked" if self.yaw.locked else "free"}, '
            f'pitch {"free" if self._pitch_free else "locked"}, '
            f'dt={self.config.dt_s} s, '
            f'{self.config.step_count} steps; waiting for wall_aero on {WALL_FORCE_TOPIC}')

    def _use_priority(self, priority: int) -> None:
        """Every thread of the process (the tick thread, started later, inherits it) on
        SCHED_FIFO at ``priority``, or one warning why not."""
        if priority <= 0:
            return
        problem = use_realtime_priority(priority)
        if problem is None:
            self.get_logger().info(f'the loop runs on SCHED_FIFO at priority {priority}')
        else:
            self.get_logger().warning(
                f'realtime_priority {priority}: {problem}; the loop stays on the ordinary '
                f'scheduler, so other work on this machine can make ticks late (the loop '
                f'says so if they are)')

    def _locked(self, callback: Any) -> Any:
        """``callback`` holding the loop's lock (executor callbacks; see ``lock``)."""
        @functools.wraps(callback)
        def run(*args: Any) -> Any:
            with self.lock:
                return callback(*args)
        return run

    # -- parameters ------------------------------------------------------------------
    def _current_values(self) -> dict[str, Any]:
        return parameter_values(self, [*self._physics_names,
                                       *(spec.name for spec in SIMULATOR_SPECS)])

    def _check(self, values: dict[str, Any]) -> str | None:
        physics = {name: values[name] for name in self._physics_names}
        reason = rejection_reason(presets.ExperimentConfig.from_parameters, physics)
        if reason is not None:
            return reason
        config = presets.ExperimentConfig.from_parameters(physics)
        return free_yaw_problem(config, self.yaw) or free_pitch_problem(config, self.pitch)

    def _apply(self, values: dict[str, Any]) -> None:
        self.loop.apply(loop_options(values, self.config.dt_s))
        config = presets.ExperimentConfig.from_parameters(
            {name: values[name] for name in self._physics_names})
        if self._speed_follower is not None:   # the tunnel's speed, not the parameter's
            config = config.replace(freestream_speed_m_s=self.config.freestream_speed_m_s)
        if config == self.config:
            return
        self.config = config
        self.stepper = self.stepper.continued(config)
        self.get_logger().info(
            f'physics changed at step {self.stepper.step_index}: forcing '
            f'{config.forcing} (amplitude {config.forcing_amplitude_n} N, frequency '
            f'{config.forcing_frequency_rad_s} rad/s, phase {config.forcing_phase_rad} '
            f'rad, gain {config.forcing_gain_s} s), damping '
            f'{config.damping_n_m_s_per_rad} N m s/rad, duration {config.duration_s} s')
        if self.run_state is RunState.FINISHED \
                and self.stepper.step_index < config.step_count:
            self.set_run_state(RunState.RUNNING, 'run extended')
            self.loop.start()

    def _follow_speed(self, stamp_s: float, speed_m_s: float) -> None:
        """A new tunnel speed, at the state about to be published (under the loop's
        lock). The stepper
        integrates wall_aero's loads and uses no speed of its own; its config follows so
        that the run's record (and a continued stepper) has the speed in force."""
        self.config = self.config.replace(freestream_speed_m_s=speed_m_s)
        self.stepper = self.stepper.continued(self.config)
        self.get_logger().info(f'tunnel speed {speed_m_s:.6g} m/s (of t={stamp_s:.6g} s) '
                               f'from step {self.stepper.step_index} '
                               f'(t={self.stepper.time_s:.6g} s)')

    # -- the host of the loop ----------------------------------------------------------
    def set_run_state(self, run_state: RunState, why: str = '') -> None:
        if run_state is self.run_state:
            return
        self.run_state = run_state
        if run_state.stopped and run_state is not RunState.FINISHED:
            self._stop_reason = why
        stepper = self.stepper
        text = (f'run_state {run_state.value} at step {stepper.step_index} '
                f'(t={stepper.time_s:.6g} s)' + (f': {why}' if why else ''))
        if run_state in (RunState.WALL_CONTACT, RunState.BLEW_UP, RunState.OVERRUN):
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)
        self.publish_diagnostics()

    def publish_state(self) -> tuple[int, int]:
        stepper = self.stepper
        step_index = stepper.step_index
        sec, nanosec = stamp_parts(stepper.time_s)
        if self._speed_follower is not None:   # the speed in force at this state's stamp,
            # read as wall_aero reads it
            self._speed_follower.advance(sec + nanosec * 1e-9)
        angle, rate = stepper.swing_angle_rad, stepper.swing_rate_rad_s
        # Packed here, not built as a LoadState: the same bytes (slung_sim.loop.wire).
        if isinstance(stepper, SpatialStepper):
            pitch, pitch_rate = stepper.pitch_angle_rad, stepper.pitch_rate_rad_s
            (x, y, z), (vx, vy, vz) = centre_with_pitch(
                self.config.centre_distance_m, angle, rate, pitch, pitch_rate)
            message = pack_load_state(
                sec, nanosec, self._frame_id_bytes, LoadState.SOURCE_SIM, step_index, angle,
                rate, stepper.yaw_angle_rad, stepper.yaw_rate_rad_s, (y, z, vy, vz),
                pitch, pitch_rate, (x, vx))
        else:
            message = pack_load_state(
                sec, nanosec, self._frame_id_bytes, LoadState.SOURCE_SIM, step_index, angle,
                rate, stepper.yaw_angle_rad, stepper.yaw_rate_rad_s,
                centre_kinematics(self.config.centre_distance_m, angle, rate))
        self._state_publisher.publish(message)
        # Only when someone listens: a /clock nobody reads costs the loop 7-20% of its
        # rate (measured with the simulator and wall_aero alone).
        clock = self._clock_publisher
        if clock is not None and clock.get_subscription_count() > 0:
            clock.publish(ClockMessage(clock=Time(sec=sec, nanosec=nanosec)))
        live = self._live_publisher
        if live is not None and self._live_listened \
                and step_index % self._live_period_steps == 0:
            live.publish(message)
        return step_index, sec * 1_000_000_000 + nanosec

    def integrate(self, force_n: float, stiffness_n_per_m: float,
                  yaw_moment_n_m: float = 0.0, vertical_force_n: float = 0.0,
                  drag_force_n: float = 0.0) -> bool:
        """One stepper step; True if the run goes on (not stopped or finished)."""
        stepper = self.stepper
        if isinstance(stepper, SpatialStepper):
            outcome = stepper.step(force_n, vertical_force_n, drag_force_n, yaw_moment_n_m,
                                   stiffness_n_per_m)
        elif isinstance(stepper, CoupledStepper):
            outcome = stepper.step(force_n, stiffness_n_per_m, yaw_moment_n_m)
        else:
            outcome = stepper.step(force_n, stiffness_n_per_m)
        if outcome.status is not StepStatus.OK:
            self.publish_state()
            self.set_run_state(RunState.WALL_CONTACT if outcome.status is
                               StepStatus.WALL_CONTACT else RunState.BLEW_UP,
                               outcome.message or outcome.status.label)
            return False
        if self.stepper.step_index >= self.config.step_count:
            self.publish_state()
            elapsed_s = time.monotonic() - self.loop.run_started_s
            steps = self.stepper.step_index
            health = 'loop healthy' if self.loop.healthy else 'LOOP NOT HEALTHY'
            self._stop_reason = 'duration reached'
            self.set_run_state(RunState.FINISHED, (
                f'{steps} steps in {elapsed_s:.3f} s ({steps / max(elapsed_s, 1e-9):.0f} '
                f'steps/s; {self.stepper.time_s:.3f} s simulated){self.loop.summary()}; '
                f'{health}'))
            return False
        return True

    def poll_forces(self) -> None:
        """Take every WallForce waiting (at most one: CONTROL_QOS keeps the newest)
        and hand it on as the callback would."""
        for data, _ in take_waiting(self._force_subscription):
            self._on_wall_force(data)

    def destroy_node(self) -> None:
        self.loop.close()
        if self._force_reader is not None:
            self._force_reader.destroy_node()
            self._force_reader = None
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy's Node.destroy_node is unannotated

    # -- callbacks ---------------------------------------------------------------------
    def _on_wall_force(self, data: bytes) -> None:
        """A WallForce, checked and its loads handed to the loop (``ForceIntake``)."""
        accepted = self.forces.take(data)
        if accepted is not None:
            self.loop.on_force(*accepted)

    def _graph_ready(self) -> bool:
        return (self._state_publisher.get_subscription_count() > 0
                and self._force_subscription.get_publisher_count() > 0)

    def _on_watchdog_timer(self) -> None:
        """The watchdog under the loop's lock; its periodic status sent after it."""
        with self.lock:
            status = self._on_watchdog()
        if status is not None:
            self._send_status(status)

    def _on_watchdog(self) -> RunStatus | None:
        """Everything the watchdog checks; the periodic status when one is due."""
        if self._force_rescue is not None:
            self._force_rescue.rescue()
        now_s = time.monotonic()
        live = self._live_publisher
        self._live_subscribers = live.get_subscription_count() if live is not None else 0
        self._live_listened = self._live_subscribers > 0
        status = self._status() if now_s - self._last_status_s >= self._status_period_s \
            else None
        self._watch_run_state(now_s)
        return status

    def _watch_run_state(self, now_s: float) -> None:
        if self.run_state is RunState.WAITING:
            if not self._graph_ready():
                return
            self.set_run_state(RunState.READY, 'wall_aero connected')
        if self.run_state is RunState.READY:
            if self._start_requested:
                self._start_run()
            return
        self.loop.on_watchdog(now_s)

    def _start_run(self) -> None:
        self.loop.run_started_s = time.monotonic()
        self.set_run_state(RunState.RUNNING, 'wall_aero connected' if self._autostart
                           else 'started')
        self.loop.start()

    # -- services ----------------------------------------------------------------------
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response,
                  ) -> Trigger.Response:
        self.stepper.reset()
        self.loop.reset()
        self.forces.rejected_count = 0
        self._stop_reason = ''
        previous = self.run_state
        if previous in (RunState.WAITING, RunState.READY):
            response.success, response.message = True, f'reset; still {previous.value}'
            return response
        self.run_state = RunState.READY
        self._start_requested = True
        self.get_logger().info('reset to step 0')
        self._start_run()
        response.success, response.message = True, 'reset to step 0; running'
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response,
                  ) -> SetBool.Response:
        if request.data:
            if self.run_state is not RunState.RUNNING:
                response.success = False
                response.message = f'not running (run_state {self.run_state.value})'
                return response
            self.set_run_state(RunState.PAUSED, 'pause requested')
            self.loop.pause()
            response.success, response.message = True, 'paused'
            return response
        if self.run_state in (RunState.WAITING, RunState.READY):
            self._start_requested = True
            response.success = True
            response.message = ('starting' if self.run_state is RunState.READY
                                else 'will start once wall_aero is connected')
            self._on_watchdog()
            return response
        if self.run_state is not RunState.PAUSED:
            response.success = False
            response.message = f'not paused (run_state {self.run_state.value})'
            return response
        self.set_run_state(RunState.RUNNING, 'resume requested')
        self.loop.resume()
        response.success, response.message = True, 'resumed'
        return response

    # -- status ------------------------------------------------------------------------
    def publish_diagnostics(self) -> None:
        """The status now (called holding the loop's lock, as every loop event is)."""
        self._send_status(self._status())

    def _send_status(self, status: RunStatus) -> None:
        """Build and publish a status taken by :meth:`_status`; needs no lock (the
        watchdog sends its periodic status after releasing the loop's lock: building
        and publishing it took 0.4-0.8 ms, during which a real-time tick waited)."""
        level, message, values = status
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(f'{self.get_name()}: run', level, message, values)]
        self._diagnostics_publisher.publish(array)

    def _status(self) -> RunStatus:
        """The status now (read under the loop's lock: ``simulator_status``)."""
        return run_status(self)


main = node_main(SimulatorNode)
