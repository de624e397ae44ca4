"""What the vision node publishes, built from the pure results: TrackedAngle and
LoadState per frame (with the pose's fields when a pose estimator runs), the annotated
image, and the running drag estimate. :mod:`.vision_node` owns the node and its timing.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Image

from slung_interfaces.msg import DragEstimate, LoadState, TrackedAngle
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import load_state_message, stamp_from_seconds
from slung_sim.topics import DRAG_TOPIC, IMAGE_TOPIC, LOAD_STATE_TOPIC, TRACKED_ANGLE_TOPIC
from slung_vision.drag import DragResult, DragWindow
from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseMeasurement, YawAmbiguity
from slung_vision.pose.session import PoseFrame, PoseRates, PoseState
from slung_vision.session import SwingRates, SwingState
from slung_vision.tracking import FrameMeasurement

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time


class MessagePublisher:
    """Builds and publishes the node's messages from the pure results.

    Parameters
    ----------
    node : Node
        Owner of the publishers.
    camera_frame_id, tunnel_frame_id : str
        frame_id of TrackedAngle/Image and of LoadState.
    centre_distance_m : float
        Pivot to load centre for LoadState positions; NaN leaves them NaN.
    load_state : bool
        Publish LoadState (an axial camera sees the swing; a side camera does not).
    publish_image : bool
        Publish the annotated frames.
    drag_window : DragWindow or None
        Running drag estimate (side view), published every half window.
    yaw_ambiguity : YawAmbiguity or None
        With a pose estimator: what its yaws say (LoadState gets the yaw, the pitch and
        their rates); None without one (yaw and pitch NaN).
    """

    def __init__(self, node: Node, camera_frame_id: str = 'camera_optical',
                 tunnel_frame_id: str = 'tunnel', centre_distance_m: float = math.nan,
                 load_state: bool = True, publish_image: bool = False,
                 drag_window: DragWindow | None = None,
                 yaw_ambiguity: YawAmbiguity | None = None) -> None:
        self.node = node
        self.camera_frame_id = camera_frame_id
        self.tunnel_frame_id = tunnel_frame_id
        self.centre_distance_m = centre_distance_m
        self.tracked_publisher = node.create_publisher(TrackedAngle, TRACKED_ANGLE_TOPIC,
                                                       qos.STATE_QOS)
        self.state_publisher = node.create_publisher(
            LoadState, LOAD_STATE_TOPIC, qos.STATE_QOS) if load_state else None
        self.image_publisher = node.create_publisher(Image, IMAGE_TOPIC, qos.IMAGE_QOS) \
            if publish_image else None
        self.drag_window = drag_window
        self.drag_publisher = node.create_publisher(
            DragEstimate, DRAG_TOPIC, qos.STATUS_QOS) if drag_window is not None else None
        self.rates = SwingRates()
        self.pose_rates = PoseRates(yaw_ambiguity) if yaw_ambiguity is not None else None
        self._yaw_ambiguity = yaw_ambiguity
        self._last_drag_s = -math.inf
        self._own_node = False
        self.frames = 0
        self.lost = 0

    @classmethod
    def standalone(cls, name: str) -> MessagePublisher:
        """A publisher on a node of its own (for the benchmark); :meth:`close` destroys it."""
        publisher = cls(Node(name))
        publisher._own_node = True
        return publisher

    def subscription_count(self) -> int:
        """Matched subscriptions on TrackedAngle and LoadState (``wait_for_subscribers``)."""
        count = self.tracked_publisher.get_subscription_count()
        if self.state_publisher is not None:
            count += self.state_publisher.get_subscription_count()
        return count

    def publish(self, measurement: FrameMeasurement, image: np.ndarray | None = None,
                pose: PoseMeasurement | None = None) -> None:
        """Publish one frame's messages (LoadState of the frame before: its rate needs this
        one); ``pose`` is the frame's pose when a pose estimator runs."""
        self.frames += 1
        self.lost += measurement.lost
        stamp = stamp_from_seconds(measurement.time_s)
        message = TrackedAngle()
        message.header.stamp = stamp
        message.header.frame_id = self.camera_frame_id
        message.frame_index = int(measurement.frame_index)
        message.swing_angle_rad = float(measurement.swing_angle_rad)
        message.centroid_u_px = float(measurement.centroid_u_px)
        message.centroid_v_px = float(measurement.centroid_v_px)
        message.confidence = float(measurement.confidence)
        message.trailing_angle_rad = float(measurement.trailing_angle_rad)
        message.contract_version = TrackedAngle.CONTRACT_VERSION
        if pose is None:
            message.yaw_angle_rad = message.pitch_angle_rad = math.nan
            message.reprojection_error_px = math.nan
            message.pose_status = TrackedAngle.POSE_NOT_MEASURED
        else:
            message.yaw_angle_rad = float(pose.yaw_rad)
            message.pitch_angle_rad = float(pose.pitch_rad)
            message.yaw_ambiguity = int(pose.yaw_ambiguity)
            message.pose_status = int(pose.status)
            message.reprojection_error_px = float(pose.reprojection_error_px)
            message.markers_used = int(pose.markers_used)
        self.tracked_publisher.publish(message)
        if self.state_publisher is not None and self.pose_rates is not None and pose is not None:
            self._publish_pose_state(self.pose_rates.push(PoseFrame(measurement, pose)))
        elif self.state_publisher is not None:
            self._publish_state(self.rates.push(measurement.frame_index, measurement.time_s,
                                                measurement.swing_angle_rad))
        if self.image_publisher is not None and image is not None:
            self.image_publisher.publish(self._image_message(image, stamp))
        if self.drag_window is not None:
            self.drag_window.add(measurement.time_s, measurement.trailing_angle_rad)
            if measurement.time_s - self._last_drag_s >= 0.5 * self.drag_window.window_s:
                self._publish_drag(measurement.time_s)

    def finish(self, time_s: float) -> DragResult | None:
        """Publish the last LoadState and the final drag estimate; return the latter."""
        if self.state_publisher is not None and self.pose_rates is not None:
            self._publish_pose_state(self.pose_rates.flush())
        elif self.state_publisher is not None:
            self._publish_state(self.rates.flush())
        if self.drag_window is not None:
            return self._publish_drag(time_s)
        return None

    def close(self) -> None:
        """Destroy the node if it is this publisher's own."""
        if self._own_node:
            self.node.destroy_node()

    def _publish_state(self, state: SwingState | None) -> None:
        if state is None or self.state_publisher is None:
            return
        self.state_publisher.publish(load_state_message(
            state.frame_index, state.time_s, state.swing_angle_rad, state.swing_rate_rad_s,
            self.centre_distance_m, source=LoadState.SOURCE_VISION,
            frame_id=self.tunnel_frame_id))

    def _publish_pose_state(self, state: PoseState | None) -> None:
        if state is None or self.state_publisher is None or self._yaw_ambiguity is None:
            return
        self.state_publisher.publish(load_state_message(
            state.frame_index, state.time_s, state.swing_angle_rad, state.swing_rate_rad_s,
            self.centre_distance_m, source=LoadState.SOURCE_VISION,
            frame_id=self.tunnel_frame_id, yaw_angle_rad=state.yaw_angle_rad,
            yaw_rate_rad_s=state.yaw_rate_rad_s, pitch_angle_rad=state.pitch_angle_rad,
            pitch_rate_rad_s=state.pitch_rate_rad_s, yaw_ambiguity=int(self._yaw_ambiguity)))

    def _image_message(self, image: np.ndarray, stamp: Time) -> Image:
        message = Image()
        message.header.stamp = stamp
        message.header.frame_id = self.camera_frame_id
        message.height, message.width = int(image.shape[0]), int(image.shape[1])
        message.encoding = 'bgr8'
        message.is_bigendian = 0
        message.step = int(image.shape[1] * 3)
        message.data = image.tobytes()
        return message

    def _publish_drag(self, time_s: float) -> DragResult | None:
        if self.drag_window is None or self.drag_publisher is None:
            return None
        try:
            result = self.drag_window.estimate()
        except SlungVisionError as error:
            # A mean trailing angle out of range (e.g. negative): say so, publish NaN.
            self.node.get_logger().warning(f'drag estimate: {error}', throttle_duration_sec=5.0)
            mass, q, area, _ = self.drag_window.constants
            result = DragResult(math.nan, math.nan, q, area, mass, math.nan, 0)
        if result is None:
            return None
        self._last_drag_s = time_s
        message = DragEstimate()
        message.header.stamp = stamp_from_seconds(time_s)
        message.header.frame_id = self.camera_frame_id
        message.trailing_angle_rad = result.trailing_angle_rad
        message.trailing_angle_std_rad = result.trailing_angle_std_rad
        message.dynamic_pressure_pa = result.dynamic_pressure_pa
        message.reference_area_m2 = result.reference_area_m2
        message.mass_kg = result.mass_kg
        message.drag_coefficient = result.drag_coefficient
        message.sample_count = result.sample_count
        self.drag_publisher.publish(message)
        return result
