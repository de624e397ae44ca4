"""Camera motion compensation: the camera's motion against the first frame, per frame.

Pure numpy/OpenCV; no rclpy. :class:`~.motion.CameraStabiliser` estimates, for each
frame, the similarity (shift, roll, scale) that maps the first frame's pixels onto it,
from background features tracked with pyramidal Lucas-Kanade and a RANSAC fit that
leaves out what moves on its own (the load, people). The tracker measures in the
frame and reports in the first frame's coordinates (:class:`~.motion.CameraMotion`).
The method is in docs/vision.md ("Camera motion").
"""
from slung_vision.stabilise.motion import (
    CameraMotion,
    CameraStabiliser,
    MotionRecord,
    align_to_reference,
)

__all__ = ['CameraMotion', 'CameraStabiliser', 'MotionRecord', 'align_to_reference']
