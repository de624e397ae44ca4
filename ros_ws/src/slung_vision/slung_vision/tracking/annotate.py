"""Drawing a frame's measurement (pivot, centroid, sling direction, angle) for people.

Pure OpenCV: the annotated video of ``annotate_path`` and the node's image topic.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from slung_vision.tracking.config import FrameMeasurement, TrackerConfig


def annotate(image: np.ndarray, measurement: FrameMeasurement, config: TrackerConfig) -> np.ndarray:
    """Draw the pivot, the centroid, the sling direction and the angle on a copy of a frame.

    Parameters
    ----------
    image : numpy.ndarray
        BGR frame, uint8.
    measurement : FrameMeasurement
        The frame's measurement.
    config : TrackerConfig
        For the pivot and the region of interest.

    Returns
    -------
    numpy.ndarray
        The annotated copy.
    """
    out = image.copy()
    if config.roi is not None:
        x, y, w, h = config.roi
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (255, 200, 0), 1)
    pivot = None
    if config.pivot_known:
        pivot = (round(config.pivot_u_px), round(config.pivot_v_px))
        cv2.drawMarker(out, pivot, (255, 0, 255), cv2.MARKER_CROSS, 12, 1)
    if measurement.lost:
        cv2.putText(out, f'#{measurement.frame_index} LOST', (8, 20), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5, (0, 0, 255), 1, cv2.LINE_AA)
        return out
    centre = (round(measurement.centroid_u_px), round(measurement.centroid_v_px))
    if pivot is not None:
        cv2.line(out, pivot, centre, (0, 200, 0), 1, cv2.LINE_AA)
    cv2.drawMarker(out, centre, (0, 255, 0), cv2.MARKER_CROSS, 10, 1)
    angle = measurement.view_angle_rad(config.camera_view)
    cv2.putText(out, f'#{measurement.frame_index} {math.degrees(angle):+.2f} deg '
                f'c={measurement.confidence:.2f}', (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (0, 160, 0), 1, cv2.LINE_AA)
    return out
