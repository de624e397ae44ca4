"""The box's three angles fitted to marker corners with the box hanging on its sling.

Pure numpy/OpenCV; no rclpy. The box centre is held at R (0, 0, -l) from the pivot, so
only the rotation R (body -> tunnel) is free: Levenberg-Marquardt from a start rotation,
each step a small rotation of the box in the camera frame, with OpenCV's exact
derivatives of the projection (:func:`cv2.projectPoints`). Used by
:class:`.markers.MarkerPoseEstimator` for ``RollPitchSource.SLING``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraPose

#: Most Levenberg-Marquardt steps.
_MAX_STEPS = 50
#: The first damping (Gauss-Newton while the cost falls), its bounds and factors.
_DAMPING_START, _DAMPING_MIN, _DAMPING_MAX = 1e-6, 1e-9, 1e6
_DAMPING_DOWN, _DAMPING_UP = 0.3, 10.0
#: A step whose largest component is below this is converged [rad].
_STEP_CONVERGED_RAD = 1e-9


class SlingFit(NamedTuple):
    """The box on the sling fitted to the corners.

    Attributes
    ----------
    rotation : np.ndarray
        Body -> tunnel rotation, shape (3, 3).
    centre_m : np.ndarray
        The box centre in the tunnel frame, R (0, 0, -l) [m].
    error_px : float
        RMS reprojection error of the corners [px].
    """

    rotation: np.ndarray
    centre_m: np.ndarray
    error_px: float


def fit_on_sling(start_rotation: np.ndarray, object_m: np.ndarray, image_px: np.ndarray,
                 camera_matrix: np.ndarray, distortion: np.ndarray, camera_pose: CameraPose,
                 centre_distance_m: float) -> SlingFit:
    """The rotation alone fitted to the corners, the box on the sling (its points at
    R (p - (0, 0, l))): Levenberg-Marquardt from ``start_rotation`` (body -> tunnel),
    each step a small rotation of the box in the camera frame (OpenCV's exact Jacobian).

    ``object_m`` (n, 3) are the corners in the body frame [m], ``image_px`` (n, 2) where
    they are seen [px]; ``camera_matrix`` and ``distortion`` as OpenCV takes them."""
    _, tvec = camera_pose.rvec_tvec
    hanging = object_m - np.array([0.0, 0.0, centre_distance_m])
    target, zero = image_px.reshape(-1), np.zeros(3)

    def evaluate(r_cb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residuals (2n,) [px] and their Jacobian (2n, 3) [px/rad] at body ->
        camera rotation ``r_cb``, by a small rotation before it."""
        projected, jacobian = cv2.projectPoints(hanging @ r_cb.T, zero, tvec,
                                                camera_matrix, distortion)
        return projected.reshape(-1) - target, jacobian[:, :3]

    r_cb = camera_pose.rotation @ start_rotation
    residual, jacobian = evaluate(r_cb)
    cost = float(residual @ residual)
    damping = _DAMPING_START  # Gauss-Newton while the cost falls, more damped when not
    for _ in range(_MAX_STEPS):
        normal = jacobian.T @ jacobian
        step = np.linalg.solve(normal + damping * np.diag(np.diag(normal) + 1e-12),
                               -(jacobian.T @ residual))
        if float(np.max(np.abs(step))) < _STEP_CONVERGED_RAD or damping > _DAMPING_MAX:
            break
        trial = cv2.Rodrigues(step)[0] @ r_cb
        trial_residual, trial_jacobian = evaluate(trial)
        trial_cost = float(trial_residual @ trial_residual)
        if trial_cost <= cost:
            r_cb, residual, jacobian, cost = trial, trial_residual, trial_jacobian, \
                trial_cost
        damping = (max(_DAMPING_MIN, _DAMPING_DOWN * damping) if trial_cost <= cost
                   else _DAMPING_UP * damping)
    rotation = camera_pose.rotation.T @ r_cb
    error_px = math.sqrt(cost / (0.5 * residual.size))
    centre_m = rotation @ np.array([0.0, 0.0, -centre_distance_m])
    return SlingFit(rotation, centre_m, error_px)
