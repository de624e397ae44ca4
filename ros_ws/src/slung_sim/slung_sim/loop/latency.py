"""Latency compensation of a held wall force, and what a fixed latency does offline.

A real-time loop integrates step ``n`` with the force wall_aero computed from state
``k = n - a`` (``a`` the force age in steps). With the stiffness ``dF/dy`` that
WallForce carries, the force at the state now is, to first order,

    F(y_n) ~= F(y_k) + dF/dy(y_k) (y_n - y_k),

so the error of the held force drops from ``O(F' dy)`` to ``O(F'' dy^2)`` with
``dy = y_n - y_k ~= y' a dt`` (derivation and figures: docs/nodes.md). The stiffness
itself, which the ``wall_derivative`` yaw stand-in uses, stays ``a`` steps old (its
correction would need ``F''``). In lockstep ``a = 0`` and the correction is the
identity, so lockstep stays exact.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from slung_sim.loop.health import HeldForce
from slung_sim.physics.pendulum.integrate import PendulumStepper, StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.walls.models import make_wall_model


def compensated_force_n(held: HeldForce, lateral_offset_now_m: float) -> float:
    """``F + dF/dy (y_now - y_k)`` [N]; the held force itself when ``y_k`` is unknown."""
    if not math.isfinite(held.lateral_offset_m):
        return held.force_n
    return held.force_n + held.stiffness_n_per_m * (lateral_offset_now_m
                                                    - held.lateral_offset_m)


class DelayedRun(NamedTuple):
    """An offline run whose wall force is a fixed number of steps old."""

    time_s: np.ndarray
    swing_angle_rad: np.ndarray
    #: True when the run reached its duration (no wall contact or blow-up).
    ok: bool


def delayed_force_run(config: ExperimentConfig, delay_steps: int,
                      compensate: bool = False) -> DelayedRun:
    """Run ``config`` with the wall force of the state ``delay_steps`` steps back.

    The scheme of the nodes (RK4, forces held over the step), but step ``n`` holds the
    force computed at state ``max(n - delay_steps, 0)``, optionally corrected with
    :func:`compensated_force_n`: what a real-time loop with a constant force age does.
    ``delay_steps = 0`` is exactly ``physics.integrate.simulate``.
    """
    if delay_steps < 0:
        raise ValueError(f'delay_steps must be >= 0, got {delay_steps}')
    walls = make_wall_model(config.wall_model, config)
    stepper = PendulumStepper(config)
    count = config.step_count + 1
    angle = np.full(count, np.nan)
    angle[0] = stepper.swing_angle_rad
    history: list[HeldForce] = []
    last = 0
    for index in range(config.step_count):
        result = walls.evaluate(stepper.swing_angle_rad)
        history.append(HeldForce(result.lateral_force_n, result.stiffness_n_per_m, index,
                                 stepper.lateral_offset_m, 0.0))
        held = history[max(index - delay_steps, 0)]
        force = (compensated_force_n(held, stepper.lateral_offset_m) if compensate
                 else held.force_n)
        outcome = stepper.step(force, held.stiffness_n_per_m)
        if outcome.status is not StepStatus.OK:
            break
        angle[index + 1] = outcome.swing_angle_rad
        last = index + 1
    time_s = np.arange(last + 1) * config.dt_s
    return DelayedRun(time_s, angle[:last + 1], last == config.step_count)
