"""The simulator's intake of wall forces: each WallForce read, checked and turned into
the loads its stepper integrates, or rejected with one line that names the fix.

With pitch locked the loads are the lateral force, its stiffness and (yaw free) the yaw
moment (``conversions.wall_force_loads``); with pitch free also the vertical force and
the drag of WallForce contract version 3 (``conversions.spatial_force_loads``). A
mismatch between the two nodes (a free simulator and a locked wall_aero, or the other
way round) is said once, or, for a rejected force, at most once a second.
Also here: why a configuration cannot run with a free yaw or pitch.
"""
from __future__ import annotations

import math
from typing import Any

from slung_sim.errors import SlungSimError
from slung_sim.loop.health import WallLoads
from slung_sim.loop.throttle import LogThrottle
from slung_sim.loop.wire import ForceOnWire, read_wall_force
from slung_sim.physics import presets
from slung_sim.physics.spatial.parameters import PitchConfig
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.ros_common.conversions import SpatialLoads, spatial_force_loads, wall_force_loads


class ForceIntake:
    """Reads and checks every WallForce for a simulator (see the module docstring).

    Parameters
    ----------
    logger
        The node's logger.
    yaw_free, pitch_free : bool
        The simulator's degrees of freedom.
    """

    def __init__(self, logger: Any, yaw_free: bool, pitch_free: bool) -> None:
        self._logger = logger
        self.yaw_free, self.pitch_free = yaw_free, pitch_free
        #: Forces rejected (unreadable or not finite) since the start or a reset [-].
        self.rejected_count = 0
        self._rejection_log = LogThrottle(1.0)
        self._ignored_yaw_moment = False
        self._ignored_pitch_loads = False

    def get_logger(self) -> Any:
        return self._logger

    def take(self, data: bytes) -> tuple[ForceOnWire, WallLoads | SpatialLoads] | None:
        """The message and its loads, or None (rejected, and said so)."""
        try:
            message = read_wall_force(data)
        except SlungSimError as exc:
            self.rejected_count += 1
            if self._rejection_log.due():
                self.get_logger().error(f'rejected an unreadable wall force ({exc}); not '
                                        f'integrated ({self.rejected_count} so far)')
            return None
        loads = (self._spatial_loads(message) if self.pitch_free
                 else self._planar_loads(message))
        return None if loads is None else (message, loads)

    def _planar_loads(self, message: ForceOnWire) -> WallLoads | None:
        """A WallForce for a simulator with pitch locked."""
        yaw_free = self.yaw_free
        loads = wall_force_loads(message, yaw_free)
        if loads is None:
            self.rejected_count += 1
            if not self._rejection_log.due():
                return None
            if yaw_free and wall_force_loads(message) is not None:
                self.get_logger().error(
                    f'rejected the wall force for step {message.step_index}: it has no yaw '
                    f'moment (yaw_moment_n_m={message.yaw_moment_n_m}), so wall_aero runs '
                    f'with yaw locked while this simulator has yaw_mode free; start '
                    f'wall_aero with the same parameter file (yaw_mode: free) '
                    f'({self.rejected_count} so far)')
                return None
            self.get_logger().warning(
                f'rejected a non-finite wall force for step {message.step_index} '
                f'(lateral_force_n={message.lateral_force_n}, stiffness_n_per_m='
                f'{message.stiffness_n_per_m}); not integrated '
                f'({self.rejected_count} so far)')
            return None
        if not yaw_free and not self._ignored_yaw_moment \
                and math.isfinite(message.yaw_moment_n_m):
            self._ignored_yaw_moment = True
            self.get_logger().warning(
                f'wall_aero sends a yaw moment ({message.yaw_moment_n_m:.6g} N m at step '
                f'{message.step_index}: its yaw_mode is free) but this simulator has yaw '
                f'locked: the moment is ignored and the force is that of the yawed '
                f'section at psi = 0; give both nodes the same yaw_mode')
        if not self._ignored_pitch_loads and math.isfinite(message.drag_force_n):
            self._ignored_pitch_loads = True
            self.get_logger().warning(
                f'wall_aero sends pitch loads (drag {message.drag_force_n:.6g} N at step '
                f'{message.step_index}: its pitch_mode is free) but this simulator has '
                f'pitch locked: they are ignored; give both nodes the same pitch_mode')
        return loads

    def _spatial_loads(self, message: ForceOnWire) -> SpatialLoads | None:
        """A WallForce for a simulator with pitch free: its vertical force and drag
        (contract version 3) must be finite, and its yaw moment with yaw free."""
        yaw_free = self.yaw_free
        loads = spatial_force_loads(message, yaw_free)
        if loads is not None:
            if not yaw_free and not self._ignored_yaw_moment \
                    and math.isfinite(message.yaw_moment_n_m):
                self._ignored_yaw_moment = True
                self.get_logger().warning(
                    f'wall_aero sends a yaw moment ({message.yaw_moment_n_m:.6g} N m) but '
                    f'this simulator has yaw locked: the moment is ignored; give both nodes '
                    f'the same yaw_mode')
            return loads
        self.rejected_count += 1
        if not self._rejection_log.due():
            return None
        if wall_force_loads(message, yaw_free) is not None:
            self.get_logger().error(
                f'rejected the wall force for step {message.step_index}: it has no pitch '
                f'loads (vertical_force_n={message.vertical_force_n}, drag_force_n='
                f'{message.drag_force_n}: contract version {message.contract_version}), so '
                f'wall_aero runs with pitch locked while this simulator has pitch_mode free; '
                f'start wall_aero with the same parameter file (pitch_mode: free) '
                f'({self.rejected_count} so far)')
            return None
        self.get_logger().warning(
            f'rejected a non-finite wall force for step {message.step_index} '
            f'(lateral_force_n={message.lateral_force_n}, vertical_force_n='
            f'{message.vertical_force_n}, drag_force_n={message.drag_force_n}, '
            f'yaw_moment_n_m={message.yaw_moment_n_m}); not integrated '
            f'({self.rejected_count} so far)')
        return None


def free_yaw_problem(config: presets.ExperimentConfig, yaw: YawConfig) -> str | None:
    """Why ``config`` cannot run with this yaw, or None (free yaw replaces the stand-ins)."""
    if yaw.locked or config.forcing == 'none':
        return None
    return (f'forcing={config.forcing!r} with yaw_mode free: the yaw stand-ins (Cases 3 '
            f'to 5) are for a locked yaw, and a free yaw is the physics they stand in for; '
            f'set forcing: none')


def free_pitch_problem(config: presets.ExperimentConfig, pitch: PitchConfig) -> str | None:
    """Why ``config`` cannot run with this pitch, or None (the stand-ins are planar)."""
    if pitch.locked or config.forcing == 'none':
        return None
    return (f'forcing={config.forcing!r} with pitch_mode free: the yaw stand-ins (Cases 3 '
            f'to 5) are for the planar model; set forcing: none')
