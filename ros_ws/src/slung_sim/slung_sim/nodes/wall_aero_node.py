"""The wall_aero node: image-doublet wall forces for every LoadState it hears.

It subscribes to LoadState on /slung/load_state from any source (the simulator, the
vision tracker, an encoder, a bag being played back) and answers each with a
WallForce on /slung/wall_force carrying the same header (stamp and frame) and
step_index, computed by ``physics.walls.make_wall_model(wall_model, config)`` at the
state's swing angle. The configuration (geometry, flow, ``wall_model``) comes from the
same physics parameters as the simulator's, normally the same preset file.

With ``yaw_mode: free`` (the yaw parameters of ``slung_sim.physics.yaw.parameters``,
read from the same file as the simulator's) it answers with the yawed section's loads
instead (``physics.coupled_stepper.coupled_wall_loads`` at the state's swing angle and
rate, yaw angle and rate): the exact image series (free air with ``wall_model: none``;
the section's own exact flow from its table with ``wall_model: section``),
an airload map's side force, and the yaw moment, in WallForce's contract-version-2
fields. A state without a yaw (a source that does not measure it) then has no force.

With ``pitch_mode: free`` (``slung_sim.physics.spatial.parameters``, the same file again)
it answers with the loads of the load in three dimensions
(``physics.spatial.spatial_wall_loads`` at the state's swing, pitch and yaw angles and
rates; yaw 0 with yaw locked): the lateral force and its stiffness, the vertical force
(0 with side walls only; the closed section's floor and ceiling give one), the drag
and the generalized pitch moment, in WallForce's contract-version-3 fields. With pitch
locked those three are NaN. A state without a pitch (a camera, an encoder) then has no
force.

A state it cannot evaluate (a NaN angle, e.g. vision lost the load, or an angle that
puts the load outside the tunnel) never stops the node. With ``nan_policy``

- ``publish_nan`` (default): it answers with a WallForce whose floats are all NaN and
  whose image list is empty, so a recording keeps the sample and a lockstep simulator
  knows at once that the step has no usable force (it rejects it with a warning);
- ``skip``: it publishes nothing for that sample.

Either way it logs a warning (throttled to one a second) and counts the samples in
/diagnostics.

It answers the newest state only (``qos.CONTROL_QOS``, KEEP_LAST(1)): a state that a
newer one replaced before wall_aero got to it is dropped, never answered late, and
counted from the gaps in ``step_index`` (``states_dropped`` in /diagnostics). In
lockstep only one state is ever in flight, so nothing is dropped there.

On the wire: it reads each LoadState from its raw CDR and packs each answer itself
(``slung_sim.loop.wire``), the same message rclpy's serializer makes, without building
a message object on either side.
"""
from __future__ import annotations

import gc
import math
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.errors import SlungSimError
from slung_sim.loop.scheduling import MAX_LOOP_PRIORITY, use_realtime_priority
from slung_sim.loop.throttle import LogThrottle
from slung_sim.loop.wire import StateOnWire, WallForceFields, pack_wall_force, read_load_state
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
from slung_sim.physics.spatial.stepper import spatial_wall_loads
from slung_sim.physics.walls.models import make_wall_model
from slung_sim.physics.yaw.dynamics import CoupledModel, State, free_contact_limit_m
from slung_sim.physics.yaw.stepper import coupled_wall_loads
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (
    coupled_wall_force_fields,
    diagnostic_status,
    nan_wall_force_fields,
    spatial_wall_force_fields,
    wall_force_fields,
)
from slung_sim.ros_common.executors import LostWakeupRescue
from slung_sim.ros_common.parameters import (
    ParameterSpec,
    declare_parameters,
    declare_physics_parameters,
)
from slung_sim.ros_common.pitch_parameters import declare_pitch_parameters
from slung_sim.ros_common.runner import node_main, side_publisher
from slung_sim.ros_common.tunnel_speed import FOLLOW_SPEC, TunnelSpeedFollower
from slung_sim.ros_common.yaw_parameters import declare_yaw_parameters
from slung_sim.topics import LIVE_WALL_FORCE_TOPIC, LOAD_STATE_TOPIC, WALL_FORCE_TOPIC

#: How often the state subscription is checked for a state the executor did not hand
#: over [s] (the simulator's watchdog does the same for its forces).
RESCUE_PERIOD_S: float = 0.02

WALL_AERO_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('nan_policy', 'publish_nan', read_only=True,
                  choices=('publish_nan', 'skip'),
                  description='For a state with no valid force (NaN angle, outside the '
                              'tunnel): publish_nan answers with an all-NaN WallForce, '
                              'skip publishes nothing.'),
    ParameterSpec('test_delay_per_state_s', 0.0, minimum=0.0, maximum=10.0,
                  description='For tests only: sleep this long before answering each '
                              'state, as a CPU-starved wall_aero would [s]; 0 in use.'),
    ParameterSpec('status_period_s', 1.0, minimum=0.01, maximum=3600.0, read_only=True,
                  description='Period of the /diagnostics status, on the steady clock [s].'),
    ParameterSpec('realtime_priority', 0, minimum=0, maximum=MAX_LOOP_PRIORITY, read_only=True,
                  description='The answering thread\'s SCHED_FIFO priority, ahead of '
                              'ordinary work on the machine, for a real-time loop (needs '
                              'CAP_SYS_NICE; without it, one warning); 0 = the ordinary '
                              'scheduler [-].'),
    ParameterSpec('live_view_period_steps', 20, minimum=0, maximum=1_000_000, read_only=True,
                  description='A copy of the answer to every state whose step_index is a '
                              'multiple of this on /slung/live/wall_force for the live view, '
                              'while it listens; 0 = none [steps].'),
    FOLLOW_SPEC,
)


class WallAeroNode(Node):
    """wall_aero; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('wall_aero')
        physics_values = declare_physics_parameters(self)
        options = declare_parameters(self, WALL_AERO_SPECS)
        # Every physics parameter wall_aero uses is structural (read-only); the runtime
        # ones (forcing, damping, duration) do not enter the wall force.
        self._config = ExperimentConfig.from_parameters(physics_values)
        self._model = make_wall_model(self._config.wall_model, self._config)
        yaw, _ = declare_yaw_parameters(self)
        self._yaw = yaw
        self._pitch = declare_pitch_parameters(self)[0]
        self._spatial = None if self._pitch.locked else SpatialModel(self._config, yaw,
                                                                    self._pitch)
        self._coupled = None if yaw.locked or self._spatial is not None \
            else CoupledModel(self._config, yaw)
        # What the yawed answers say they are (CoupledModel: exact images or free air).
        wall_model = self._config.wall_model
        self._yawed_model: tuple[int, str] = (
            (WallForce.MODEL_NONE, 'none') if wall_model == 'none'
            else (self._model.code, wall_model) if wall_model in ('section', 'closed')
            else (WallForce.MODEL_IMAGES, 'images'))
        if (self._coupled is not None or self._spatial is not None) \
                and wall_model not in ('none', 'images', 'section', 'closed'):
            self.get_logger().warning(
                f'{"pitch_mode" if self._spatial is not None else "yaw_mode"} free with '
                f'wall_model={self._config.wall_model!r}: the yawed '
                f'section is modelled by the exact image series (the paper\'s face formula '
                f'and a truncated series have no yaw), so the walls are "images"')
        priority = options['realtime_priority']
        problem = use_realtime_priority(priority)
        if priority and problem is not None:
            self.get_logger().warning(f'realtime_priority {priority}: {problem}; wall_aero '
                                      f'stays on the ordinary scheduler')
        elif priority:
            self.get_logger().info(f'wall_aero runs on SCHED_FIFO at priority {priority}')
        self._publish_nan = options['nan_policy'] == 'publish_nan'
        self._answered_count = 0
        self._dropped_count = 0
        self._last_step_index: int | None = None
        self._delay_s: float = options['test_delay_per_state_s']
        self._invalid_count = 0
        self._unreadable_count = 0
        self._invalid_log = LogThrottle(1.0)
        self._last_problem = ''
        self._publisher = self.create_publisher(WallForce, WALL_FORCE_TOPIC,
                                                qos.STREAM_QOS)
        self._diagnostics = side_publisher(self, DiagnosticArray, '/diagnostics',
                                           qos.STATUS_QOS)
        self._live_period_steps: int = options['live_view_period_steps']
        self._live_publisher = side_publisher(
            self, WallForce, LIVE_WALL_FORCE_TOPIC, qos.STREAM_QOS) \
            if self._live_period_steps else None
        subscription = self.create_subscription(LoadState, LOAD_STATE_TOPIC,
                                                self._on_state, qos.CONTROL_QOS, raw=True)
        # A lockstep simulator waits for the answer to every state: what the executor
        # did not hand over is taken here (executors.LostWakeupRescue).
        self._rescue = LostWakeupRescue(subscription, self._on_state)
        self.create_timer(RESCUE_PERIOD_S, self._rescue.rescue,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(options['status_period_s'], self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._speed_follower = TunnelSpeedFollower(
            self, self._config.freestream_speed_m_s, self._follow_speed) \
            if options['follow_tunnel_speed'] else None
        # Everything built so far lives as long as the node: out of the collector's
        # reach, so that a full collection in the run scans only what the run made (a
        # full collection of the start-up's ~90 000 objects stalled the answers for
        # about 40 ms, 40 steps of a 1 kHz real-time loop).
        gc.collect()
        gc.freeze()
        self.get_logger().info(
            f'wall_aero ready: wall_model={self._model.name}, yaw '
            f'{"locked" if yaw.locked else "free"}, pitch '
            f'{"locked" if self._spatial is None else "free"}, tunnel '
            f'{self._config.tunnel_width_m} m wide, U={self._config.freestream_speed_m_s} '
            f'm/s; {LOAD_STATE_TOPIC} -> {WALL_FORCE_TOPIC}')

    def _follow_speed(self, stamp_s: float, speed_m_s: float) -> None:
        """A new tunnel speed, before the answer to the first state at or after its stamp
        (the executor runs one callback at a time). The speed sets the images' doublet
        strength (the wall force and its stiffness go as U^2 through it) and, with yaw
        free, the yawed section's flow, its yaw moment and an airload map's dynamic
        pressure: both models are rebuilt."""
        self._config = self._config.replace(freestream_speed_m_s=speed_m_s)
        self._model = make_wall_model(self._config.wall_model, self._config)
        if self._coupled is not None:
            self._coupled = CoupledModel(self._config, self._yaw)
        if self._spatial is not None:
            self._spatial = SpatialModel(self._config, self._yaw, self._pitch)
        self.get_logger().info(f'tunnel speed {speed_m_s:.6g} m/s (of t={stamp_s:.6g} s) '
                               f'from the state after {self._last_step_index} on')

    def _on_state(self, data: bytes) -> None:
        try:
            message = read_load_state(data)
        except SlungSimError as exc:
            self._unreadable_count += 1
            if self._invalid_log.due():
                self.get_logger().error(f'{LOAD_STATE_TOPIC}: unreadable state ({exc}); '
                                        f'not answered ({self._unreadable_count} so far)')
            return
        if self._speed_follower is not None:   # the speed in force at this state
            self._speed_follower.advance(message.stamp_sec + message.stamp_nanosec * 1e-9)
        step_index = message.step_index
        last = self._last_step_index
        if last is not None and step_index > last + 1:
            self._dropped_count += step_index - last - 1
        self._last_step_index = step_index
        if self._delay_s > 0.0:
            time.sleep(self._delay_s)
        if self._spatial is not None:
            self._answer_spatial(message, self._spatial)
            return
        if self._coupled is not None:
            self._answer_yawed(message, self._coupled)
            return
        angle = message.swing_angle_rad
        if math.isfinite(angle):
            try:
                result = self._model.evaluate(angle)
            except SlungSimError as exc:
                self._invalid(message, str(exc))
                return
            self._publish(message, wall_force_fields(result, step_index))
            return
        self._invalid(message, f'swing_angle_rad={angle!r} is not a number '
                               '(the source lost the load)')

    def _answer_yawed(self, message: StateOnWire, model: CoupledModel) -> None:
        if message.yaw_ambiguity == LoadState.YAW_MAGNITUDE_ONLY:
            # A half turn leaves the box and its airload as they were (YAW_MODULO_HALF_TURN
            # is answered); a mirror does not: the side force's sign is the yaw's.
            self._invalid(message, 'the yaw is a magnitude only (its sign unknown: an axial '
                                   "camera's apparent width); yaw_mode free needs its sign")
            return
        # The wire's floats: State's fields are complex (the models' complex step).
        values = (message.swing_angle_rad, message.swing_rate_rad_s,
                  message.yaw_angle_rad, message.yaw_rate_rad_s)
        state = State(*values)
        missing = [name for name, value in zip(State._fields, values)
                   if not math.isfinite(value)]
        if missing:
            self._invalid(message, f'{", ".join(missing)} not a number (yaw_mode free needs '
                                   f'the whole state; a source that does not measure yaw '
                                   f'cannot drive the yawed model)')
            return
        limit_m = free_contact_limit_m(model, message.yaw_angle_rad)
        offset_m = model.length_m * math.sin(message.swing_angle_rad)
        if self._config.wall_model != 'none' and abs(offset_m) >= limit_m:
            self._invalid(message, f'the box reaches a wall (|y| = {abs(offset_m):.6g} m at '
                                   f'yaw {message.yaw_angle_rad:.6g} rad)')
            return
        loads = coupled_wall_loads(model, state)
        if not all(math.isfinite(value) for value in loads[:5]):
            self._invalid(message, f'the yawed loads are not finite: {loads}')
            return
        self._publish(message, coupled_wall_force_fields(
            loads, message.step_index, *self._yawed_model, model.length_m,
            message.swing_angle_rad))

    def _answer_spatial(self, message: StateOnWire, model: SpatialModel) -> None:
        yaw_free = not self._yaw.locked
        if yaw_free and message.yaw_ambiguity == LoadState.YAW_MAGNITUDE_ONLY:
            self._invalid(message, 'the yaw is a magnitude only (its sign unknown: an axial '
                                   "camera's apparent width); yaw_mode free needs its sign")
            return
        # With yaw locked the box stays at yaw 0 whatever the source says of it.
        yaw, yaw_rate = ((message.yaw_angle_rad, message.yaw_rate_rad_s) if yaw_free
                         else (0.0, 0.0))
        # The wire's floats: SpatialState's fields are complex (the models' complex step).
        values = (message.swing_angle_rad, message.swing_rate_rad_s,
                  message.pitch_angle_rad, message.pitch_rate_rad_s, yaw, yaw_rate)
        state = SpatialState(*values)
        missing = [name for name, value in zip(SpatialState._fields, values)
                   if not math.isfinite(value)]
        if missing:
            self._invalid(message, f'{", ".join(missing)} not a number (pitch_mode free needs '
                                   f'the whole state; a source that does not measure pitch '
                                   f'cannot drive the model in three dimensions)')
            return
        margin_m = model.contact_margin_m(state)
        if self._config.wall_model != 'none' and not margin_m > 0.0:
            self._invalid(message, f'the box reaches a wall (margin {margin_m:.6g} m at '
                                   f'swing {message.swing_angle_rad:.6g} rad, pitch '
                                   f'{message.pitch_angle_rad:.6g} rad, yaw {yaw:.6g} rad)')
            return
        loads = spatial_wall_loads(model, state)
        code, name = self._yawed_model
        fields = spatial_wall_force_fields(
            loads, message.step_index, code, name, self._config.centre_distance_m,
            message.swing_angle_rad, message.pitch_angle_rad, yaw_free)
        if not all(math.isfinite(value) for value in (
                fields.lateral_force_n, fields.stiffness_n_per_m, fields.vertical_force_n,
                fields.drag_force_n, fields.pitch_moment_n_m)) \
                or (yaw_free and not math.isfinite(fields.yaw_moment_n_m)):
            self._invalid(message, f'the loads are not finite: {loads}')
            return
        self._publish(message, fields)

    def _publish(self, state: StateOnWire, fields: WallForceFields) -> None:
        """Answer ``state`` with ``fields``, under its header (stamp and frame)."""
        answer = pack_wall_force(state.stamp_sec, state.stamp_nanosec, state.frame_id, fields)
        self._publisher.publish(answer)
        self._answered_count += 1
        live = self._live_publisher
        if live is not None and fields.step_index % self._live_period_steps == 0 \
                and live.get_subscription_count() > 0:
            live.publish(answer)

    def _invalid(self, message: StateOnWire, problem: str) -> None:
        self._invalid_count += 1
        self._last_problem = problem
        if self._invalid_log.due():
            action = 'answered with a NaN force' if self._publish_nan else 'skipped'
            self.get_logger().warning(
                f'state {message.step_index} has no wall force: {problem}; {action} '
                f'({self._invalid_count} so far)')
        if self._publish_nan:
            self._publisher.publish(pack_wall_force(
                message.stamp_sec, message.stamp_nanosec, message.frame_id,
                nan_wall_force_fields(message.step_index, self._model.code,
                                      self._model.name, self._model.image_count)))

    def _publish_diagnostics(self) -> None:
        values: dict[str, Any] = {
            'wall_model': self._model.name, 'answered': self._answered_count,
            'states_dropped': self._dropped_count,
            'invalid_states': self._invalid_count, 'last_problem': self._last_problem,
            'unreadable_states': self._unreadable_count,
            'lost_wakeups_rescued': self._rescue.rescued,
            'nan_policy': 'publish_nan' if self._publish_nan else 'skip',
            'freestream_speed_m_s': self._config.freestream_speed_m_s,
            # Matched readers of the thinned live copy (a live view's): the main job's
            # --wait-for-viewer waits for them before the run starts.
            'live_wall_force_subscribers': self._live_publisher.get_subscription_count()
            if self._live_publisher is not None else 0}
        level = DiagnosticStatus.WARN if self._invalid_count else DiagnosticStatus.OK
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(
            f'{self.get_name()}: walls', level,
            f'{self._invalid_count} state(s) without a force' if self._invalid_count
            else 'ok', values)]
        self._diagnostics.publish(array)


main = node_main(WallAeroNode)
