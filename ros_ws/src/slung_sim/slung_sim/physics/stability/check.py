"""Time-domain confirmation of the linear stability: nonlinear runs started along a mode.

A run starts at the equilibrium plus a small real perturbation along an eigenvector;
the deviation projected on the mode's left eigenvector, ``z(t) = w^H (x(t) - x_eq)``,
is ``c exp(lambda t)`` in the linear limit (the other modes project to zero), so the
slope of ``log |z|`` is the measured growth rate. See docs/physics.md, "Stability".
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import scipy.linalg

from slung_sim.errors import SlungSimError
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.stability.modes import Linearisation
from slung_sim.physics.yaw.dynamics import (
    CoupledTrajectory,
    YawConfig,
    simulate_coupled,
)


class ModalRun(NamedTuple):
    """A nonlinear run along one mode.

    Attributes
    ----------
    eigenvalue : complex
        The linear prediction [1/s].
    growth_rate_per_s : float
        Least-squares slope of ``log |z(t)|`` [1/s].
    amplitude_ratio : float
        ``|z(end)| / |z(0)|`` [-]: below 1 decays, above 1 grows.
    trajectory : CoupledTrajectory
        The run.
    """

    eigenvalue: complex
    growth_rate_per_s: float
    amplitude_ratio: float
    trajectory: CoupledTrajectory


def modal_run(config: ExperimentConfig, yaw: YawConfig, point: Linearisation,
              eigenvalue: complex, amplitude: float, duration_s: float,
              dt_s: float) -> ModalRun:
    """Run the nonlinear model from ``x_eq + amplitude * Re(v) / max|Re(v)|``.

    Parameters
    ----------
    config, yaw : the model (``config`` at any speed: ``point.speed_m_s`` is used).
    point : Linearisation
        The equilibrium and its Jacobian.
    eigenvalue : complex
        Which mode (the nearest eigenvalue of ``point.jacobian``).
    amplitude : float
        Largest component of the perturbation [rad or rad/s].
    duration_s, dt_s : float
        Run length and step [s].

    Raises
    ------
    SlungSimError
        If the run stops (wall contact, blow-up) before ``duration_s``.
    """
    values, left, right = scipy.linalg.eig(point.jacobian, left=True, right=True)
    index = int(np.argmin(np.abs(values - eigenvalue)))
    direction = np.real(right[:, index])
    if np.max(np.abs(direction)) < 1e-12:
        direction = np.imag(right[:, index])
    direction = direction / np.max(np.abs(direction))
    start = np.array([point.swing_angle_rad, 0.0, point.yaw_angle_rad, 0.0]) \
        + amplitude * direction
    run_config = config.replace(freestream_speed_m_s=point.speed_m_s, forcing="none",
                                initial_angle_rad=float(start[0]),
                                initial_rate_rad_s=float(start[1]), duration_s=duration_s,
                                dt_s=dt_s)
    run_yaw = dataclasses.replace(yaw, initial_yaw_rad=float(start[2]),
                                  initial_yaw_rate_rad_s=float(start[3]))
    trajectory = simulate_coupled(run_config, run_yaw)
    if trajectory.status is not StepStatus.OK:
        raise SlungSimError(f"the modal run at {point.speed_m_s:.6g} m/s stopped: "
                            f"{trajectory.message}")
    deviation = np.vstack([trajectory.swing_angle_rad - point.swing_angle_rad,
                           trajectory.swing_rate_rad_s,
                           trajectory.yaw_angle_rad - point.yaw_angle_rad,
                           trajectory.yaw_rate_rad_s])
    projection = np.conj(left[:, index]) @ deviation
    log_amplitude = np.log(np.abs(projection))
    slope = float(np.polyfit(trajectory.time_s, log_amplitude, 1)[0])
    ratio = float(abs(projection[-1]) / abs(projection[0]))
    return ModalRun(complex(values[index]), slope, ratio, trajectory)
