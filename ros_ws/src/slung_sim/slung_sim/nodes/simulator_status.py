"""The simulator's run status on /diagnostics: what it says, read from the node.

Taken under the loop's lock (every loop event holds it); built into a DiagnosticArray
and published by the node, after the lock is released when it is periodic.
"""
from __future__ import annotations

import math
import time
from collections import deque
from typing import Any, NamedTuple, Protocol

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.publisher import Publisher

from slung_sim.loop.health import RunState
from slung_sim.nodes.simulator_loops import SimulatorLoop
from slung_sim.physics import presets
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.ros_common.executors import LostWakeupRescue


class RunStatus(NamedTuple):
    """One status of the simulator's run."""

    level: bytes                #: DiagnosticStatus.OK, WARN or ERROR
    message: str
    values: dict[str, Any]      #: the key-value pairs


class StatusSource(Protocol):
    """What the status reads of the simulator node (``SimulatorNode`` provides it)."""

    stepper: Any                 #: the stepper (FixedStepper, CoupledStepper)
    loop: SimulatorLoop
    run_state: RunState
    config: presets.ExperimentConfig
    yaw: YawConfig
    _pitch_free: bool
    _mode: str
    _stop_reason: str
    _last_status_s: float
    _rate_window: deque[tuple[float, int]]
    forces: Any                  #: the ForceIntake (its rejected_count)
    _force_rescue: LostWakeupRescue | None
    _state_publisher: Publisher
    _live_subscribers: int


def run_status(node: StatusSource) -> RunStatus:
    """The run's status now, from ``node`` (held under its loop's lock)."""
    stepper = node.stepper
    now_s = time.monotonic()
    node._last_status_s = now_s
    node._rate_window.append((now_s, stepper.step_index))
    steps_per_s = math.nan
    if len(node._rate_window) == 2:
        (t0, k0), (t1, k1) = node._rate_window
        if t1 > t0:
            steps_per_s = (k1 - k0) / (t1 - t0)
    healthy = node.loop.healthy
    values: dict[str, Any] = {
        'mode': node._mode, 'run_state': node.run_state.value,
        'stop_reason': node._stop_reason,
        'step_index': stepper.step_index, 'time_s': stepper.time_s,
        'step_count': node.config.step_count, 'dt_s': node.config.dt_s,
        'steps_per_s': steps_per_s,
        'wall_time_s': now_s - node.loop.run_started_s,
        'swing_angle_rad': stepper.swing_angle_rad,
        'yaw_mode': 'locked' if node.yaw.locked else 'free',
        'yaw_angle_rad': stepper.yaw_angle_rad,
        'pitch_mode': 'free' if node._pitch_free else 'locked',
        'pitch_angle_rad': getattr(stepper, 'pitch_angle_rad', 0.0),
        'freestream_speed_m_s': node.config.freestream_speed_m_s,
        'nan_forces_rejected': node.forces.rejected_count,
        'lost_wakeups_rescued': (node._force_rescue.rescued
                                 if node._force_rescue is not None else 0),
        'waiting_for_force': node.loop.waiting_for_force,
        'loop_health': 'ok' if healthy else 'overrun',
        # Matched subscriptions of the LoadState publisher: a launcher waits for
        # every listener before it starts a run with autostart false.
        'load_state_subscribers': node._state_publisher.get_subscription_count(),
        # Matched readers of the thinned live copy, as the loop sees them (it sends
        # the copy only then): a launcher waiting for a viewer waits for this.
        'live_load_state_subscribers': node._live_subscribers,
    }
    values.update(node.loop.statistics())
    level = DiagnosticStatus.OK
    message = node.run_state.value
    if node.run_state in (RunState.WALL_CONTACT, RunState.BLEW_UP, RunState.OVERRUN):
        level, message = DiagnosticStatus.ERROR, (f'{node.run_state.value}: '
                                                  f'{node._stop_reason}')
    elif not healthy:
        level = DiagnosticStatus.ERROR
        message = f'loop overrun: {values.get("last_overrun") or "held steps"}'
    elif node.loop.waiting_for_force:
        level, message = DiagnosticStatus.WARN, 'waiting for the wall force (timeout)'
    return RunStatus(level, message, values)
