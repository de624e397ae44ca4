"""The load's pose in the tunnel frame: swing (roll), pitch and yaw, and the box's
rotation and centre they give.

Pure numpy; no rclpy. The convention is LoadState's (tunnel frame, REP 103: x
downstream, y toward the port wall, z up, origin at the sling pivot). The box hangs on
a rigid sling of length l (pivot to box centre) and turns with it, so its rotation is

    R = Rx(roll) @ Ry(-pitch) @ Rz(yaw),

body axes: x along the box's length, y along its width, z up through its height. With
all angles zero the box hangs below the pivot with its length along the stream. Its
centre is R @ (0, 0, -l) = l (sin p, cos p sin r, -cos p cos r): positive roll swings
the load toward +y (y = l sin r with p = 0), positive pitch trails it downstream, and
positive yaw turns it counter-clockwise seen from above, about the sling axis.
"""
from __future__ import annotations

import math
from typing import NamedTuple, cast

import numpy as np


class BoxPose(NamedTuple):
    """The load's three angles [rad] (LoadState's swing, pitch and yaw)."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float


def rotation_x(angle_rad: float) -> np.ndarray:
    """Rotation by ``angle_rad`` about x, shape (3, 3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_y(angle_rad: float) -> np.ndarray:
    """Rotation by ``angle_rad`` about y, shape (3, 3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_z(angle_rad: float) -> np.ndarray:
    """Rotation by ``angle_rad`` about z, shape (3, 3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box_rotation(pose: BoxPose) -> np.ndarray:
    """R: body axes to tunnel axes, shape (3, 3)."""
    return cast(np.ndarray,
                rotation_x(pose.roll_rad) @ rotation_y(-pose.pitch_rad) @ rotation_z(pose.yaw_rad))


def box_centre_m(pose: BoxPose, centre_distance_m: float) -> np.ndarray:
    """The box centre in the tunnel frame [m], shape (3,)."""
    return cast(np.ndarray, box_rotation(pose) @ np.array([0.0, 0.0, -centre_distance_m]))


def pose_from_rotation(rotation: np.ndarray) -> BoxPose:
    """The angles of a box rotation (the inverse of :func:`box_rotation`).

    R's third column is the body z axis in the tunnel frame, (-sin p, -cos p sin r,
    cos p cos r), the sling's direction reversed: roll and pitch come from it, and yaw
    from the body x axis turned back by roll and pitch. Pitch is in
    [-pi/2, pi/2]; at |pitch| = pi/2 roll and yaw are not separable (never for a slung
    load).
    """
    r = np.asarray(rotation, dtype=float)
    zx, zy, zz = r[0, 2], r[1, 2], r[2, 2]
    pitch = math.atan2(-zx, math.hypot(zy, zz))
    roll = math.atan2(-zy, zz)
    unturned = (rotation_x(roll) @ rotation_y(-pitch)).T @ r
    yaw = math.atan2(unturned[1, 0], unturned[0, 0])
    return BoxPose(roll, pitch, yaw)


def swing_pitch_from_centre(centre_m: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) [rad] of the sling that puts the box centre at ``centre_m`` (tunnel
    frame, relative to the pivot)."""
    x, y, z = (float(v) for v in np.asarray(centre_m, dtype=float).reshape(3))
    return math.atan2(y, -z), math.atan2(x, math.hypot(y, z))


def wrap_half_turn(yaw_rad: float) -> float:
    """A yaw folded modulo pi into [-pi/2, pi/2) (LoadState's YAW_MODULO_HALF_TURN)."""
    return (yaw_rad + 0.5 * math.pi) % math.pi - 0.5 * math.pi


def fold_magnitude(yaw_rad: float) -> float:
    """|yaw| folded into [0, pi/2] (LoadState's YAW_MAGNITUDE_ONLY): what a view along the
    stream can tell of a box symmetric under a half turn and a mirror."""
    return abs(wrap_half_turn(yaw_rad))
