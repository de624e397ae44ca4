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
- :func:`spatial_wall_force_fields`: the same for a free pitch (contract version 3's
  vertical force, drag and pitch moment, from ``physics.spatial``'s wall loads).
- :func:`wall_force_loads`: the loads the stepper integrates, checked finite
  (:class:`SpatialLoads` with pitch free).
- :func:`centre_with_pitch`: the load centre's position and velocity with pitch.
- :func:`angle_sample`: ``(time_s, swing_angle_rad)`` from a LoadState or TrackedAngle.
- :func:`diagnostic_status`: a diagnostic_msgs/DiagnosticStatus from key/values.

Nothing here does physics: the numbers come from the physics modules or the source.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from slung_interfaces.msg import LoadState, TrackedAngle, WallForce
from slung_sim.loop.health import WallLoads
from slung_sim.loop.wire import WallForceFields
from slung_sim.physics.pendulum.load import centre_kinematics
from slung_sim.physics.yaw.stepper import CoupledWallLoads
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
    return float(stamp.sec + stamp.nanosec * 1e-9)


def stamp_nanoseconds(stamp: Time) -> int:
    """The time of a stamp in integer nanoseconds (exact, for matching)."""
    return int(stamp.sec * _NANOSECONDS_PER_SECOND + stamp.nanosec)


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
        position, velocity = centre_with_pitch(centre_distance_m, angle, rate,
                                                float(pitch_angle_rad), float(pitch_rate_rad_s))
    else:
        y, z, vy, vz = centre_kinematics(centre_distance_m, angle, rate)
        position, velocity = (0.0, y, z), (0.0, vy, vz)
    (message.centre_position_m.x, message.centre_position_m.y,
     message.centre_position_m.z) = position
    (message.centre_velocity_m_s.x, message.centre_velocity_m_s.y,
     message.centre_velocity_m_s.z) = velocity
    return message


def centre_with_pitch(length_m: float, roll: float, roll_rate: float, pitch: float,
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


def wall_force_fields(result: Any, step_index: int) -> WallForceFields:
    """The fields (all but the header) of the WallForce answering state ``step_index``
    with ``result``, a ``physics.walls.WallForceResult`` (the fields map 1:1)."""
    return WallForceFields(
        step_index=int(step_index), model=int(result.model_code),
        model_name=str(result.model_name), image_count=int(result.image_count),
        lateral_force_n=float(result.lateral_force_n),
        pivot_moment_n_m=float(result.pivot_moment_n_m),
        positive_wall_force_n=float(result.positive_wall_force_n),
        negative_wall_force_n=float(result.negative_wall_force_n),
        image_positions_m=tuple(float(y) for y in result.image_positions_m),
        blockage_velocity_ratio=float(result.blockage_velocity_ratio),
        stiffness_n_per_m=float(result.stiffness_n_per_m),
        contract_version=WallForce.CONTRACT_VERSION,
        yaw_moment_n_m=math.nan, airload_side_force_n=math.nan)


def coupled_wall_force_fields(loads: CoupledWallLoads, step_index: int, model_code: int,
                              model_name: str, centre_distance_m: float,
                              swing_angle_rad: float) -> WallForceFields:
    """The fields of a WallForce answering a state with yaw free (contract version 2's
    yaw fields).

    ``pivot_moment_n_m`` is ``l cos(theta) F``; the per-wall parts are NaN (the yawed
    section's image series is summed whole); ``image_count`` is 0 (closed form).
    """
    return WallForceFields(
        step_index=int(step_index), model=int(model_code), model_name=str(model_name),
        image_count=0, lateral_force_n=loads.lateral_force_n,
        pivot_moment_n_m=(float(centre_distance_m) * math.cos(swing_angle_rad)
                          * loads.lateral_force_n),
        positive_wall_force_n=math.nan, negative_wall_force_n=math.nan,
        image_positions_m=tuple(float(y) for y in loads.image_positions_m),
        blockage_velocity_ratio=loads.blockage_velocity_ratio,
        stiffness_n_per_m=loads.stiffness_n_per_m,
        contract_version=WallForce.CONTRACT_VERSION, yaw_moment_n_m=loads.yaw_moment_n_m,
        airload_side_force_n=loads.airload_side_force_n)


class _SpatialWallLoads(Protocol):
    """What ``physics.spatial.spatial_wall_loads`` answers a state with (the fields read)."""

    @property
    def lateral_force_n(self) -> float: ...
    @property
    def stiffness_n_per_m(self) -> float: ...
    @property
    def yaw_moment_n_m(self) -> float: ...
    @property
    def airload_side_force_n(self) -> float: ...
    @property
    def blockage_velocity_ratio(self) -> float: ...
    @property
    def image_positions_m(self) -> tuple[float, ...]: ...
    @property
    def vertical_force_n(self) -> float: ...
    @property
    def drag_force_n(self) -> float: ...
    @property
    def pitch_moment_n_m(self) -> float: ...


def spatial_wall_force_fields(loads: _SpatialWallLoads, step_index: int, model_code: int,
                              model_name: str, centre_distance_m: float,
                              swing_angle_rad: float, pitch_angle_rad: float,
                              yaw_free: bool) -> WallForceFields:
    """The fields of a WallForce answering a state with pitch free (contract version 3).

    ``pivot_moment_n_m`` is the lateral force's moment about the pivot's x axis,
    ``l cos(pitch) cos(swing) F`` (the lever of the lateral force at the centre); the
    per-wall parts are NaN (summed whole) and ``image_count`` 0. With yaw locked the yaw
    fields are NaN, as WallForce.msg documents for a locked yaw.
    """
    lever_m = float(centre_distance_m) * math.cos(pitch_angle_rad) * math.cos(swing_angle_rad)
    return WallForceFields(
        step_index=int(step_index), model=int(model_code), model_name=str(model_name),
        image_count=0, lateral_force_n=float(loads.lateral_force_n),
        pivot_moment_n_m=lever_m * float(loads.lateral_force_n),
        positive_wall_force_n=math.nan, negative_wall_force_n=math.nan,
        image_positions_m=tuple(float(y) for y in loads.image_positions_m),
        blockage_velocity_ratio=float(loads.blockage_velocity_ratio),
        stiffness_n_per_m=float(loads.stiffness_n_per_m),
        contract_version=WallForce.CONTRACT_VERSION,
        yaw_moment_n_m=float(loads.yaw_moment_n_m) if yaw_free else math.nan,
        airload_side_force_n=float(loads.airload_side_force_n) if yaw_free else math.nan,
        vertical_force_n=float(loads.vertical_force_n),
        drag_force_n=float(loads.drag_force_n),
        pitch_moment_n_m=float(loads.pitch_moment_n_m))


def nan_wall_force_fields(step_index: int, model_code: int, model_name: str,
                          image_count: int) -> WallForceFields:
    """The fields of the WallForce for a state with no valid force: every float NaN, no
    images.

    wall_aero answers a LoadState whose angle is NaN (vision lost the load) or outside
    the tunnel with this, so a recorder keeps the sample and a lockstep simulator sees
    at once that this step has no usable force (it rejects it with a warning).
    """
    return WallForceFields(
        step_index=int(step_index), model=int(model_code), model_name=str(model_name),
        image_count=int(image_count), lateral_force_n=math.nan, pivot_moment_n_m=math.nan,
        positive_wall_force_n=math.nan, negative_wall_force_n=math.nan,
        image_positions_m=(), blockage_velocity_ratio=math.nan, stiffness_n_per_m=math.nan,
        contract_version=WallForce.CONTRACT_VERSION, yaw_moment_n_m=math.nan,
        airload_side_force_n=math.nan)


def wall_force_from_fields(fields: WallForceFields, header: Header) -> WallForce:
    """The WallForce message with ``fields`` and ``header`` (copied: a lockstep simulator
    matches its stamp)."""
    message = WallForce()
    message.header = header
    for name, value in fields._asdict().items():
        setattr(message, name, list(value) if name == 'image_positions_m' else value)
    return message


def wall_force_message(result: Any, header: Header, step_index: int) -> WallForce:
    """A WallForce answering the LoadState with ``header`` and ``step_index``, from a
    ``physics.walls.WallForceResult`` (:func:`wall_force_fields`)."""
    return wall_force_from_fields(wall_force_fields(result, step_index), header)


def coupled_wall_force_message(loads: CoupledWallLoads, header: Header, step_index: int,
                               model_code: int, model_name: str,
                               centre_distance_m: float, swing_angle_rad: float) -> WallForce:
    """A WallForce answering a LoadState with yaw free (:func:`coupled_wall_force_fields`)."""
    return wall_force_from_fields(coupled_wall_force_fields(
        loads, step_index, model_code, model_name, centre_distance_m, swing_angle_rad), header)


def nan_wall_force_message(header: Header, step_index: int, model_code: int,
                           model_name: str, image_count: int) -> WallForce:
    """The all-NaN WallForce (:func:`nan_wall_force_fields`) with ``header``."""
    return wall_force_from_fields(nan_wall_force_fields(step_index, model_code, model_name,
                                                        image_count), header)


class _Loads(Protocol):
    """What the loop reads of a force: a WallForce, or the loop's ``ForceOnWire``."""

    @property
    def lateral_force_n(self) -> float: ...
    @property
    def stiffness_n_per_m(self) -> float: ...
    @property
    def yaw_moment_n_m(self) -> float: ...


class _PitchLoads(_Loads, Protocol):
    """A force with contract version 3's pitch loads (``ForceOnWire``, a WallForce)."""

    @property
    def vertical_force_n(self) -> float: ...
    @property
    def drag_force_n(self) -> float: ...


class SpatialLoads(NamedTuple):
    """What the simulator integrates from one WallForce with pitch free (all finite);
    the first three are :class:`~slung_sim.loop.health.WallLoads`'."""

    #: Lateral force on the load [N].
    force_n: float
    #: dF/dy at the state it answers [N/m].
    stiffness_n_per_m: float
    #: Yaw moment about the sling axis [N m]; 0 with yaw locked.
    yaw_moment_n_m: float
    #: Vertical force at the box centre, +z [N].
    vertical_force_n: float
    #: Drag along +x [N].
    drag_force_n: float


def wall_force_loads(message: _Loads, yaw_free: bool = False) -> WallLoads | None:
    """The loads to integrate, or None if one of them is not finite.

    With ``yaw_free`` the yaw moment must be finite too (a wall_aero with yaw locked
    sends NaN); with yaw locked it is not read and counts as 0.
    """
    force = message.lateral_force_n
    stiffness = message.stiffness_n_per_m
    if not (math.isfinite(force) and math.isfinite(stiffness)):
        return None
    if not yaw_free:
        return WallLoads(force, stiffness)
    moment = message.yaw_moment_n_m
    return WallLoads(force, stiffness, moment) if math.isfinite(moment) else None


def spatial_force_loads(message: _PitchLoads, yaw_free: bool) -> SpatialLoads | None:
    """The loads to integrate with pitch free, or None if one of them is not finite (a
    wall_aero with pitch locked sends NaN vertical force and drag; a version-2 WallForce
    has none). With yaw locked the yaw moment is not read and counts as 0."""
    planar = wall_force_loads(message, yaw_free)
    vertical, drag = message.vertical_force_n, message.drag_force_n
    if planar is None or not (math.isfinite(vertical) and math.isfinite(drag)):
        return None
    return SpatialLoads(planar.force_n, planar.stiffness_n_per_m, planar.yaw_moment_n_m,
                        vertical, drag)


def angle_sample(message: LoadState | TrackedAngle) -> tuple[float, float]:
    """``(time_s, swing_angle_rad)`` of a LoadState or TrackedAngle (angle may be NaN)."""
    return seconds_from_stamp(message.header.stamp), float(message.swing_angle_rad)


def diagnostic_status(name: str, level: bytes, message: str,
                      values: Mapping[str, Any], hardware_id: str = '') -> DiagnosticStatus:
    """A DiagnosticStatus whose values are ``str(value)`` (floats with repr precision).

    Parameters
    ----------
    name : str
        ``'<node name>: <what>'``, as diagnostic aggregators expect.
    level : bytes
        ``DiagnosticStatus.OK``, ``WARN``, ``ERROR`` or ``STALE``.
    message : str
        One human-readable line.
    values : mapping
        Key/values to attach.
    """
    status = DiagnosticStatus(name=name, level=level, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=str(key), value=_diagnostic_value(value))
                     for key, value in values.items()]
    run_id = current_run_id()
    if run_id and RUN_ID_KEY not in values:   # the main job's run this node belongs to
        status.values.append(KeyValue(key=RUN_ID_KEY, value=run_id))
    return status


def _diagnostic_value(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return ', '.join(_diagnostic_value(v) for v in value)
    return str(value)


def diagnostic_values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/values of a DiagnosticStatus as a dict (for tests and tools)."""
    return {pair.key: pair.value for pair in status.values}

