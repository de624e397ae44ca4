"""Messages to plain numbers and back, for every node of the graph.

Reusable by any node that publishes or consumes the project's messages (the simulator,
wall_aero, the monitor, the recorder and player, the vision node):

- :func:`stamp_from_seconds`, :func:`seconds_from_stamp`: ``builtin_interfaces/Time``
  and float seconds (integer nanoseconds, so a stamp made twice from the same time is
  the same stamp and a copied stamp matches exactly).
- :func:`load_state_message`: a LoadState from an angle, a rate and the pivot-to-centre
  distance (centre position and velocity follow; NaN inputs give NaN fields).
- :func:`wall_force_message`, :func:`nan_wall_force_message`: a WallForce from a
  ``physics.walls.WallForceResult``, or the documented "no force for this sample".
- :func:`coupled_wall_force_message`: the same for a free yaw (``CoupledWallLoads``).
- :func:`wall_force_loads`: the loads the stepper integrates, checked finite.
- :func:`angle_sample`: ``(time_s, swing_angle_rad)`` from a LoadState or TrackedAngle.
- :func:`diagnostic_status`: a diagnostic_msgs/DiagnosticStatus from key/values.

Nothing here does physics: the numbers come from the physics modules or the source.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from slung_interfaces.msg import LoadState, TrackedAngle, WallForce
from slung_sim.loop.health import WallLoads
from slung_sim.loop.wire import WallForceFields
from slung_sim.physics.coupled_stepper import CoupledWallLoads
from slung_sim.physics.load import centre_kinematics
from slung_sim.run_id import RUN_ID_KEY, current_run_id

#: Default frame of the tunnel (origin at the pivot, REP 103), as in LoadState.msg.
TUNNEL_FRAME_ID: str = 'tunnel'

_NANOSECONDS_PER_SECOND: int = 1_000_000_000


def stamp_from_seconds(time_s: float) -> Time:
    """A ``builtin_interfaces/Time`` for ``time_s`` seconds (>= 0), rounded to 1 ns."""
    if not (math.isfinite(time_s) and time_s >= 0.0):
        raise ValueError(f'time_s={time_s!r}: a stamp needs a finite time >= 0 s')
    total_ns = round(time_s * _NANOSECONDS_PER_SECOND)
    seconds, nanoseconds = divmod(total_ns, _NANOSECONDS_PER_SECOND)
    return Time(sec=seconds, nanosec=nanoseconds)


def seconds_from_stamp(stamp: Time) -> float:
    """The time of a stamp in seconds [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_nanoseconds(stamp: Time) -> int:
    """The time of a stamp in integer nanoseconds (exact, for matching)."""
    return stamp.sec * _NANOSECONDS_PER_SECOND + stamp.nanosec


def load_state_message(step_index: int, time_s: float, swing_angle_rad: float,
                       swing_rate_rad_s: float, centre_distance_m: float,
                       source: int = LoadState.SOURCE_SIM,
                       frame_id: str = TUNNEL_FRAME_ID,
                       yaw_angle_rad: float = math.nan,
                       yaw_rate_rad_s: float = math.nan,
                       stamp: Time | None = None,
                       pitch_angle_rad: float = math.nan,
                       pitch_rate_rad_s: float = math.nan,
                       yaw_ambiguity: int = LoadState.YAW_UNAMBIGUOUS) -> LoadState:
    """A LoadState at one instant.

    Parameters
    ----------
    step_index : int
        Integration step or video frame index [-].
    time_s : float
        The instant the state describes [s] (ignored when ``stamp`` is given).
    swing_angle_rad, swing_rate_rad_s : float
        theta [rad] and theta' [rad/s]; NaN when not measured.
    centre_distance_m : float
        Pivot to box centre, l [m]; the centre is at ``(0, l sin theta, -l cos theta)``
        and moves at ``(0, l cos theta theta', l sin theta theta')``. NaN gives NaN.
    source : int
        One of the ``LoadState.SOURCE_*`` constants.
    frame_id : str
        The tunnel frame.
    yaw_angle_rad, yaw_rate_rad_s : float
        Box yaw and its rate; NaN (the default) when not measured.
    stamp : Time, optional
        Use this stamp instead of one made from ``time_s``.
    pitch_angle_rad, pitch_rate_rad_s : float
        The sling's fore-aft angle and its rate; NaN (the default) when not measured.
        With a finite pitch p the centre is at ``l (sin p, cos p sin theta,
        -cos p cos theta)`` and its velocity the derivative (NaN with a NaN rate).
    yaw_ambiguity : int
        One of the ``LoadState.YAW_*`` constants: what ``yaw_angle_rad`` means.

    Returns
    -------
    LoadState
    """
    message = LoadState()
    message.header.stamp = stamp if stamp is not None else stamp_from_seconds(time_s)
    message.header.frame_id = frame_id
    message.source = source
    message.step_index = int(step_index)
    angle = float(swing_angle_rad)
    rate = float(swing_rate_rad_s)
    message.swing_angle_rad = angle
    message.swing_rate_rad_s = rate
    message.yaw_angle_rad = float(yaw_angle_rad)
    message.yaw_rate_rad_s = float(yaw_rate_rad_s)
    message.contract_version = LoadState.CONTRACT_VERSION
    message.pitch_angle_rad = float(pitch_angle_rad)
    message.pitch_rate_rad_s = float(pitch_rate_rad_s)
    message.yaw_ambiguity = int(yaw_ambiguity)
    if math.isfinite(pitch_angle_rad):
        position, velocity = _centre_with_pitch(centre_distance_m, angle, rate,
                                                float(pitch_angle_rad), float(pitch_rate_rad_s))
    else:
        y, z, vy, vz = centre_kinematics(centre_distance_m, angle, rate)
        position, velocity = (0.0, y, z), (0.0, vy, vz)
    (message.centre_position_m.x, message.centre_position_m.y,
     message.centre_position_m.z) = position
    (message.centre_velocity_m_s.x, message.centre_velocity_m_s.y,
     message.centre_velocity_m_s.z) = velocity
    return message


def _centre_with_pitch(length_m: float, roll: float, roll_rate: float, pitch: float,
                       pitch_rate: float) -> tuple[tuple[float, float, float],
                                                   tuple[float, float, float]]:
    """The centre l (sin p, cos p sin r, -cos p cos r) and its time derivative: the planar
    kinematics of a sling l cos p long plus the pitch's terms (so that pitch 0 gives the
    planar numbers bit for bit)."""
    sin_pitch = math.sin(pitch)
    y, z, vy, vz = centre_kinematics(length_m * math.cos(pitch), roll, roll_rate)
    pitch_speed = length_m * sin_pitch * pitch_rate
    position = (length_m * sin_pitch, y, z)
    velocity = (length_m * math.cos(pitch) * pitch_rate,
                vy - pitch_speed * math.sin(roll), vz + pitch_speed * math.cos(roll))
    return position, velocity
