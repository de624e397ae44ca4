"""The vision node: swing angles (and, with ``pose_file``, the yaw and pitch) tracked
from a recorded tunnel video, into the graph.

It only wires the pure modules to ROS: :class:`~slung_vision.session.TrackingSession`
(or, with ``pose_file``, :class:`~slung_vision.pose.session.PoseTrackingSession`) reads
and analyses the video (the same code as ``slung-track``), :mod:`.vision_messages` builds
the messages, and this node

- declares every parameter of :mod:`slung_vision.params` (node, track and drag
  scopes) with a ParameterDescriptor (unit, range, read-only for structural ones);
  thresholds and gates may change while it runs, checked by the tracker's own
  configuration and rejected with its reason;
- publishes, per frame, ``TrackedAngle`` on /slung/tracked_angle (camera frame) and,
  for an axial camera or any camera with a pose estimator, ``LoadState`` on
  /slung/load_state (source VISION, tunnel frame; the rates by central differences, one
  frame later; NaN when lost; the yaw, its ambiguity and the pitch from the pose, NaN
  without one) so wall_aero and the monitors take it as they take the simulator's;
- for a side camera with ``mass_kg``, ``freestream_speed_m_s`` and
  ``reference_area_m2`` set, publishes ``DragEstimate`` on /slung/drag_estimate every
  half window of video time and at the end;
- optionally publishes the annotated frame as ``sensor_msgs/Image`` (bgr8) on
  /slung/camera/image;
- publishes the run's quality report (``vision: tracking``: the detector chosen and
  why, frames tracked and lost, confidence percentiles, pivot residual, flags such as
  a static lock or a truncated video) on /diagnostics every second and at the end.

Stamps are the video's own frame times plus ``start_time_s``. Playback is real time
(times ``playback_speed``) or, with ``realtime: false``, as fast as possible. With
``wait_for_subscribers: N`` it waits until N subscriptions match before the first
frame; with 0 it still gives discovery up to ``discovery_wait_s`` to match the
subscribers already running, so that a recorder started first gets every frame. At the
end of the video it logs a summary and, with ``exit_when_done``, exits with status 0.
A missing, corrupt or empty video, or a rejected parameter, stops it at start with one
``[ERROR]`` line and status 2.
"""
from __future__ import annotations

import math
import time
from collections.abc import Generator
from dataclasses import dataclass, replace
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node

from slung_sim.errors import SlungSimError
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (
    diagnostic_status,
)
from slung_sim.ros_common.parameters import (
    ParameterSpec,
    declare_parameters,
    install_validation,
    parameter_values,
    refuse_undeclared,
)
from slung_sim.ros_common.runner import node_main, request_stop, side_publisher
from slung_vision import params as vision_params
from slung_vision.drag import DragWindow, dynamic_pressure_pa
from slung_vision.errors import SlungVisionError
from slung_vision.nodes.vision_messages import MessagePublisher
from slung_vision.pose.base import PoseMeasurement, YawAmbiguity
from slung_vision.pose.session import PoseTrackingSession
from slung_vision.session import TrackingSession
from slung_vision.tracking import BackgroundDetection, TrackerConfig, annotate
from slung_vision.video import Frame

#: How long the matched-subscription count must hold before the first frame [s].
DISCOVERY_SETTLE_S: float = 0.25

#: Period of the quality report on /diagnostics (steady clock) [s].
DIAGNOSTICS_PERIOD_S: float = 1.0

#: Frames processed per timer callback when playing as fast as possible, so parameter
#: services still get their turn.
FAST_BATCH_S: float = 0.02


@dataclass(frozen=True)
class VisionParameterSpec(ParameterSpec):
    """A slung_sim ParameterSpec whose value check is slung_vision's own (NaN pivot, arrays)."""

    def check(self, value: Any) -> str | None:
        try:
            vision_params.check_value(self.name, _plain(value, self.default))
        except SlungVisionError as error:
            return str(error)
        return None


def _plain(value: Any, default: Any) -> Any:
    """A ROS parameter value as slung_vision.params takes it (arrays as int tuples)."""
    if isinstance(default, list):
        return tuple(int(v) for v in value)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _specs() -> list[VisionParameterSpec]:
    specs = []
    for spec in vision_params.PARAMETERS:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        specs.append(VisionParameterSpec(
            name=spec.name, default=default, description=spec.description,
            read_only=spec.read_only, minimum=spec.low, maximum=spec.high,
            choices=spec.choices))
    return specs


class VisionNode(Node):
    """The vision node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('vision')
        self._specs = _specs()
        raw = declare_parameters(self, self._specs)
        # Before the video is opened and surveyed with a misspelt name's default.
        refuse_undeclared(self)
        self._values = {spec.name: _plain(raw[spec.name], spec.default) for spec in self._specs}
        values = self._values
        if not values['video_path']:
            raise SlungSimError('vision: rejected parameters: video_path is empty; give the '
                                'recorded video (any container FFmpeg decodes)')
        #: The pose session (``pose_file`` given) and the swing tracker (its own, or the
        #: one the pose session runs beside an estimator that does not measure the swing).
        self._pose: PoseTrackingSession | None = None
        self._session: TrackingSession | None = None
        try:
            if values['pose_file']:
                self._pose = PoseTrackingSession(values['video_path'], values)
                self._session = self._pose.swing_session
            else:
                self._session = TrackingSession(values['video_path'], values)
            drag_window = self._drag_window(values)
        except SlungVisionError as error:
            raise SlungSimError(f'vision: {error}') from None
        if self._session is not None and self._session.pivot_fit is not None:
            fit = self._session.pivot_fit
            self.get_logger().info(
                f'pivot calibrated at ({fit.pivot_u_px:.2f}, {fit.pivot_v_px:.2f}) px, radius '
                f'{fit.radius_px:.2f} px, residual {fit.residual_rms_px:.3f} px over '
                f'{fit.arc_deg:.1f} deg')
        centre = values['centre_distance_m']
        if self._pose is not None:
            # The pose gives the swing in the tunnel frame from any camera view.
            publishes_state = self._pose.estimator.measures_swing or (
                self._session is not None and self._session.config.camera_view == 'axial')
            ambiguity: YawAmbiguity | None = self._pose.estimator.yaw_ambiguity
            if not centre > 0.0:
                centre = self._pose.pose_config.centre_distance_m
        else:
            assert self._session is not None
            publishes_state = self._session.config.camera_view == 'axial'
            ambiguity = None
        self._publisher = MessagePublisher(
            self, values['camera_frame_id'], values['tunnel_frame_id'],
            centre if centre > 0.0 else math.nan, load_state=publishes_state,
            publish_image=values['publish_image'], drag_window=drag_window,
            yaw_ambiguity=ambiguity)
        install_validation(self, self._specs, current=self._current_values,
                           check_consistency=self._check, apply=self._apply)
        source = self._pose if self._pose is not None else self._session
        assert source is not None
        self._frames: Generator[Frame, None, None] = source.frames(prefetch=8)
        self._pending: Frame | None = None
        self._last_time_s = 0.0
        self._started_wall_s: float | None = None
        # Discovery bookkeeping for the start (see _ready_to_start).
        self._created_wall_s = time.monotonic()
        self._matched_count = 0
        self._matched_since_s = self._created_wall_s
        self._first_media_s = 0.0
        self._done = False
        info = source.info
        pace = ('real time x' + format(values['playback_speed'], 'g') if values['realtime']
                else 'as fast as possible')
        self.get_logger().info(
            f'tracking {info.path} ({info.width_px}x{info.height_px} px, {source.fps:g} '
            f'fps, {info.fourcc}), {pace}')
        if self._session is not None:
            self.get_logger().info(f'swing: detector {self._session.detector_name}: '
                                   f'{self._session.detector_reason}')
        if self._pose is not None:
            estimator = self._pose.estimator
            self.get_logger().info(
                f'pose: {self._pose.pose_config.method} from {values["pose_file"]}, yaw '
                f'{estimator.yaw_ambiguity.name.lower()}, filter delay '
                f'{estimator.delay_frames:g} frames; the swing '
                f'{"from the pose" if estimator.measures_swing else "from the swing tracker"}')
        self._diagnostics = side_publisher(self, DiagnosticArray, '/diagnostics', qos.STATUS_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics,
                                                    clock=steady)
        period = (0.25 / (source.fps * values['playback_speed']) if values['realtime']
                  else 0.0)
        self._timer = self.create_timer(max(period, 1e-4) if values['realtime'] else 0.0,
                                        self._on_timer, clock=steady)

    # -- parameters ------------------------------------------------------------------
    @staticmethod
    def _drag_window(values: dict[str, Any]) -> DragWindow | None:
        if values['camera_view'] != 'side' or values['mass_kg'] <= 0.0:
            return None
        if values['freestream_speed_m_s'] <= 0.0 or values['reference_area_m2'] <= 0.0:
            raise SlungVisionError('a drag estimate (side view, mass_kg > 0) needs '
                                   'freestream_speed_m_s > 0 and reference_area_m2 > 0')
        q = dynamic_pressure_pa(values['air_density_kg_m3'], values['freestream_speed_m_s'])
        return DragWindow(values['drag_window_s'], values['mass_kg'], q,
                          values['reference_area_m2'], values['gravity_m_s2'])

    def _current_values(self) -> dict[str, Any]:
        raw = parameter_values(self, [spec.name for spec in self._specs])
        return {spec.name: _plain(raw[spec.name], spec.default) for spec in self._specs}

    def _new_config(self, values: dict[str, Any]) -> TrackerConfig:
        # The structural settings (pivot, background, template) stay those resolved at start.
        assert self._session is not None
        built = vision_params.tracker_config(values)
        current = self._session.config
        detection = built.detection
        if values['detector'] == 'auto':
            detection = current.detection   # the detector auto chose at the start stays
        if isinstance(detection, BackgroundDetection) \
                and isinstance(current.detection, BackgroundDetection):
            detection = replace(detection, background_image=current.detection.background_image)
        return replace(built, detection=detection, pivot_u_px=current.pivot_u_px,
                       pivot_v_px=current.pivot_v_px)

    def _check(self, values: dict[str, Any]) -> str | None:
        # The tracker's own configuration checks the thresholds and gates together.
        if self._session is None:
            return ('no swing tracker runs (the pose estimator of pose_file measures the '
                    'swing): its thresholds and gates would change nothing')
        try:
            self._new_config(values)
        except SlungVisionError as error:
            return str(error)
        return None

    def _apply(self, values: dict[str, Any]) -> None:
        config = self._new_config(values)
        assert self._session is not None
        self._session.tracker.reconfigure(config)
        self._session.config = config
        self.get_logger().info('tracker thresholds and gates updated')

    # -- playback --------------------------------------------------------------------
    def _next_frame(self) -> Frame | None:
        if self._pending is None:
            self._pending = next(self._frames, None)
        return self._pending

    def _process(self, frame: Frame) -> None:
        self._pending = None
        pose: PoseMeasurement | None = None
        if self._pose is not None:
            measurement, pose = self._pose.process(frame)
        else:
            assert self._session is not None
            measurement = self._session.process(frame)
        image = None
        if self._publisher.image_publisher is not None:
            image = annotate(frame.image, measurement, self._session.config) \
                if self._session is not None else frame.image
        self._publisher.publish(measurement, image, pose)
        self._last_time_s = frame.time_s

    def _on_timer(self) -> None:
        if self._done:
            return
        if self._started_wall_s is None:
            if not self._ready_to_start():
                return
            self.get_logger().info(
                f'first frame after {time.monotonic() - self._created_wall_s:.2f} s, '
                f'{self._matched_count} subscription(s) matched')
            self._started_wall_s = time.monotonic()
            first = self._next_frame()
            self._first_media_s = first.time_s if first is not None else 0.0
        if self._values['realtime']:
            due_s = self._first_media_s + (time.monotonic() - self._started_wall_s) \
                * self._values['playback_speed']
            frame = self._next_frame()
            while frame is not None and frame.time_s <= due_s:
                self._process(frame)
                frame = self._next_frame()
        else:
            deadline = time.monotonic() + FAST_BATCH_S
            frame = self._next_frame()
            while frame is not None:
                self._process(frame)
                if time.monotonic() > deadline:
                    break
                frame = self._next_frame()
        if self._next_frame() is None:
            self._finish()

    def _ready_to_start(self) -> bool:
        """Whether the first frame may go out.

        A new process takes a few hundred ms to discover the subscribers already in the
        graph (a recorder, a monitor), and a frame published before they match reaches
        none of them. So even with ``wait_for_subscribers: 0`` the node waits up to
        ``discovery_wait_s``, starting as soon as some subscription has matched and the
        matched count has held for DISCOVERY_SETTLE_S.
        """
        now = time.monotonic()
        matched = self._publisher.subscription_count()
        if matched != self._matched_count:
            self._matched_count, self._matched_since_s = matched, now
        if matched < self._values['wait_for_subscribers']:
            return False
        if self._values['wait_for_subscribers'] > 0:
            return True
        if now - self._created_wall_s >= self._values['discovery_wait_s']:
            return True
        return matched > 0 and now - self._matched_since_s >= DISCOVERY_SETTLE_S

    def finish_on_stop(self) -> None:
        """The runner's stop hook (SIGINT, SIGTERM), before the acknowledgement wait:
        the frames tracked so far are summarised and the last LoadState published."""
        if not self._done:
            self._finish(stopped=True)

    def _publish_diagnostics(self) -> None:
        statuses = []
        if self._session is not None:
            report = self._session.report()
            level = DiagnosticStatus.WARN if report.flags else DiagnosticStatus.OK
            message = (f'{report.tracked}/{report.frames} frames tracked; flags: '
                       f'{", ".join(report.flags) or "none"}')
            if report.static_lock or report.truncation:
                message += f'; {report.static_lock or report.truncation}'
            statuses.append(diagnostic_status(f'{self.get_name()}: tracking', level, message,
                                              report.flat_values()))
        if self._pose is not None:
            pose = self._pose.report()
            level = DiagnosticStatus.WARN if pose.frames and pose.lost_fraction > 0.02 \
                else DiagnosticStatus.OK
            statuses.append(diagnostic_status(
                f'{self.get_name()}: pose', level, pose.lines()[0],
                {'method': pose.method, 'frames': pose.frames, 'posed': pose.posed,
                 'yaw_ambiguity': pose.yaw_ambiguity,
                 'reprojection_error_p95_px': pose.reprojection_error_px['p95'],
                 **{f'lost_{name.lower()}': count
                    for name, count in pose.lost_by_status.items()}}))
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = statuses
        self._diagnostics.publish(array)

    def _finish(self, stopped: bool = False) -> None:
        self._done = True
        self._timer.cancel()
        # Ends and joins the decoding thread: one still inside OpenCV when the
        # interpreter exits is unwound by force ('terminate called without an active
        # exception', status 134).
        self._frames.close()
        result = self._publisher.finish(self._last_time_s)
        # Stopped (Ctrl-C): the frames not decoded are not a truncated video.
        if self._pose is not None:
            self._pose.close()
            self._pose.finish(self._publisher.frames, reached_end=not stopped)
        elif self._session is not None:
            self._session.close()
            self._session.finish(self._publisher.frames, reached_end=not stopped)
        self._publish_diagnostics()
        elapsed = time.monotonic() - (self._started_wall_s or time.monotonic())
        frames, lost = self._publisher.frames, self._publisher.lost
        rate = f'{frames / elapsed:.0f} frames/s' if frames and elapsed > 0.0 \
            else 'before the first frame'
        line = f'{"stopped" if stopped else "done"}: {frames} frames, {lost} lost, {rate}'
        if self._session is not None:
            report = self._session.report()
            for text in (report.static_lock, report.truncation):
                if text:
                    self.get_logger().warning(text)
            line += (f'; confidence p50 {report.confidence_percentiles["p50"]:.2f}; flags '
                     f'{", ".join(report.flags) or "none"}')
        if self._pose is not None:
            line += '; ' + '; '.join(self._pose.report().lines()[:2])
        if result is not None:
            line += (f'; drag coefficient {result.drag_coefficient:.4g} from trailing angle '
                     f'{math.degrees(result.trailing_angle_rad):.3f} deg over '
                     f'{result.sample_count} frames')
        self.get_logger().info(line)
        if self._values['exit_when_done'] and not stopped:
            request_stop()   # the spin ends; publishers wait for acknowledgements; status 0


main = node_main(VisionNode)
