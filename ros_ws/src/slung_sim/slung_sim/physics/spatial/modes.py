"""Small motions of roll, pitch and yaw about the trailing equilibrium, against speed.

At each speed the equilibrium (phi, theta, psi; rates 0) is found by Newton's method
from phi = 0, the trailing pitch and the branch's yaw (``narrow`` psi = 0, ``broadside``
psi = 90 deg, as :mod:`slung_sim.physics.stability.modes`); the 6 x 6 Jacobian of
:meth:`SpatialModel.derivative` is taken by complex steps (exact to rounding) and its
eigenvalues are the modes. Growth tolerances are stability.modes' (not imported: it
sits above this package).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
from slung_sim.physics.spatial.equilibrium import trailing_pitch_of
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.yaw.dynamics import YawConfig

#: Complex step [-] (no subtraction, so no cancellation).
COMPLEX_STEP: float = 1e-30
#: Branch names and their yaw at the start of Newton's method [rad].
BRANCH_GUESSES: dict[str, float] = {"narrow": 0.0, "broadside": 0.5 * math.pi}
#: Newton's method: iterations and the step below which it has converged [rad].
NEWTON_ITERATIONS: int = 40
NEWTON_TOLERANCE_RAD: float = 1e-13


class SpatialModesTable(NamedTuple):
    """Modes per branch (first axis) and speed (second axis); NaN where Newton failed.

    ``eigenvalues`` has shape (branches, speeds, 6) (yaw locked: the yaw pair is 0),
    sorted by decreasing real part; ``growth_rate_per_s`` is the largest real part and
    ``frequency_rad_s`` the imaginary part of that eigenvalue (>= 0).
    """

    speeds_m_s: np.ndarray
    branches: tuple[str, ...]
    swing_angle_rad: np.ndarray
    pitch_angle_rad: np.ndarray
    yaw_angle_rad: np.ndarray
    eigenvalues: np.ndarray
    growth_rate_per_s: np.ndarray
    frequency_rad_s: np.ndarray


def spatial_jacobian(model: SpatialModel, state: SpatialState) -> np.ndarray:
    """d(derivative)/d(state), 6 x 6, by complex steps."""
    base = [complex(float(np.real(value))) for value in state]
    jacobian = np.empty((6, 6))
    for column in range(6):
        stepped = list(base)
        stepped[column] += 1j * COMPLEX_STEP
        jacobian[:, column] = [complex(value).imag / COMPLEX_STEP
                               for value in model.derivative(SpatialState(*stepped))]
    return jacobian


def find_spatial_equilibrium(model: SpatialModel, guess: tuple[float, float, float]
                             ) -> tuple[float, float, float] | None:
    """(phi, theta, psi) at rest with zero accelerations, by Newton's method; None if it
    does not converge."""
    angles = np.array(guess, dtype=float)
    for _ in range(NEWTON_ITERATIONS):
        state = SpatialState(angles[0], 0.0, angles[1], 0.0, angles[2], 0.0)
        jacobian = spatial_jacobian(model, state)
        rows = [1, 3, 5] if not model.yaw_locked else [1, 3]
        cols = [0, 2, 4] if not model.yaw_locked else [0, 2]
        residual = np.array([float(np.real(value)) for value in model.derivative(state)])[rows]
        try:
            delta = np.linalg.solve(jacobian[np.ix_(rows, cols)], -residual)
        except np.linalg.LinAlgError:
            return None
        angles[[c // 2 for c in cols]] += delta
        if not np.all(np.isfinite(angles)):
            return None
        if np.max(np.abs(delta)) < NEWTON_TOLERANCE_RAD:
            return float(angles[0]), float(angles[1]), float(angles[2])
    return None


def spatial_modes(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                  speeds_m_s: Sequence[float] | np.ndarray,
                  branches: Sequence[str] = ("narrow", "broadside")) -> SpatialModesTable:
    """The modes about each branch's trailing equilibrium at each speed (pitch free).

    A locked yaw keeps only the narrow branch's yaw (psi = 0) whatever the branch name.
    """
    free = dataclasses.replace(pitch, mode=PitchMode.FREE, initial_pitch_rad=0.0,
                               initial_pitch_rate_rad_s=0.0)
    speeds = np.asarray(speeds_m_s, dtype=float)
    shape = (len(branches), speeds.size)
    angles = [np.full(shape, np.nan) for _ in range(3)]
    eigenvalues = np.full((*shape, 6), np.nan, dtype=complex)
    for j, speed in enumerate(speeds):
        model = SpatialModel(config.replace(freestream_speed_m_s=float(speed)), yaw, free)
        for i, branch in enumerate(branches):
            yaw_guess = 0.0 if yaw.locked else BRANCH_GUESSES[branch]
            found = find_spatial_equilibrium(
                model, (0.0, trailing_pitch_of(model, yaw_guess), yaw_guess))
            if found is None:
                continue
            for k in range(3):
                angles[k][i, j] = found[k]
            state = SpatialState(found[0], 0.0, found[1], 0.0, found[2], 0.0)
            values = np.linalg.eigvals(spatial_jacobian(model, state))
            eigenvalues[i, j] = values[np.lexsort((-values.imag, -values.real))]
    growth = eigenvalues[..., 0].real
    frequency = np.abs(eigenvalues[..., 0].imag)
    return SpatialModesTable(speeds, tuple(branches), angles[0], angles[1], angles[2],
                             eigenvalues, growth, frequency)
