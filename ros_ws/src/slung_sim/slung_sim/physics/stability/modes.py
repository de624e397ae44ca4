"""Linear stability of roll and yaw: equilibria, eigenvalues against speed, divergence speeds.

The Jacobian of the coupled equations (yaw_dynamics.CoupledModel.derivative) is taken
by complex-step derivatives (exact to rounding, no finite differences). The equilibria
are followed from "narrow" (psi = 0, length along the stream) and "broadside"
(psi = 90 deg) by Newton's method in speed. Definitions: docs/physics.md, "Stability".
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.yaw.dynamics import CoupledModel, State, YawConfig

#: Complex step [-] (any tiny value: no subtraction, so no cancellation).
COMPLEX_STEP: float = 1e-30
#: A growth rate counts as unstable above ``ABSOLUTE + RELATIVE |lambda|`` [1/s]: an
#: undamped neutral mode's rounding noise is ~1e-15 |lambda|.
GROWTH_TOLERANCE_ABSOLUTE_PER_S: float = 1e-7
GROWTH_TOLERANCE_RELATIVE: float = 1e-6
#: Branch names and their yaw at the start of the continuation [rad].
BRANCH_GUESSES: dict[str, float] = {"narrow": 0.0, "broadside": 0.5 * math.pi}
#: A turned equilibrium closer than this to psi = 0 has merged into the narrow one [rad].
MERGED_YAW_RAD: float = 1e-6


class Mode(NamedTuple):
    """One eigenvalue with Im >= 0 and its mode shape.

    ``yaw_per_roll`` is |dpsi| / |dtheta| of the eigenvector [rad/rad] (inf for pure
    yaw); ``phase_deg`` is arg(dpsi / dtheta) [deg], yaw leading roll when positive
    (NaN for a pure mode); ``dominant`` is ``roll`` or ``yaw`` by kinetic energy.
    """

    eigenvalue: complex
    growth_rate_per_s: float
    frequency_rad_s: float
    yaw_per_roll: float
    phase_deg: float
    dominant: str

    @property
    def unstable(self) -> bool:
        """Growth above the tolerance."""
        return self.growth_rate_per_s > GROWTH_TOLERANCE_ABSOLUTE_PER_S \
            + GROWTH_TOLERANCE_RELATIVE * abs(self.eigenvalue)

    @property
    def oscillatory(self) -> bool:
        """A complex pair."""
        return self.frequency_rad_s > GROWTH_TOLERANCE_ABSOLUTE_PER_S \
            + GROWTH_TOLERANCE_RELATIVE * abs(self.eigenvalue)


class Linearisation(NamedTuple):
    """The model linearised at one equilibrium and speed."""

    speed_m_s: float
    swing_angle_rad: float
    yaw_angle_rad: float
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    modes: tuple[Mode, ...]

    @property
    def statically_divergent(self) -> bool:
        """A real eigenvalue above the tolerance."""
        return any(m.unstable and not m.oscillatory for m in self.modes)

    @property
    def oscillatory_growth_per_s(self) -> float:
        """Largest growth rate among complex pairs [1/s] (-inf if none)."""
        rates = [m.growth_rate_per_s for m in self.modes if m.oscillatory]
        return max(rates) if rates else -math.inf

    def frequency_of(self, dominant: str) -> float:
        """Frequency of the neutral or growing oscillatory mode dominated by roll or yaw
        [rad/s] (NaN if none)."""
        found = [m.frequency_rad_s for m in self.modes if m.oscillatory and m.dominant == dominant]
        return max(found) if found else math.nan


class Onset(NamedTuple):
    """Where a branch loses stability: speed [m/s] and the mode there."""

    speed_m_s: float
    mode: Mode | None
    note: str


class BranchResult(NamedTuple):
    """One equilibrium branch over the speeds."""

    name: str
    points: tuple[Linearisation, ...]
    static_divergence: Onset | None
    oscillatory_instability: Onset | None


class StabilityReport(NamedTuple):
    """Stability of one configuration (tunnel or free air) against speed."""

    label: str
    speeds_m_s: np.ndarray
    branches: tuple[BranchResult, ...]

    def branch(self, name: str) -> BranchResult:
        """The branch called ``name``."""
        for branch in self.branches:
            if branch.name == name:
                return branch
        raise SlungSimError(f"no branch {name!r}; branches: {[b.name for b in self.branches]}")


def _at_speed(config: ExperimentConfig, speed_m_s: float) -> ExperimentConfig:
    return config.replace(freestream_speed_m_s=float(speed_m_s), forcing="none")


def state_jacobian(model: CoupledModel, state: State) -> np.ndarray:
    """d(derivative)/d(state), 4 x 4, by complex steps."""
    columns = []
    base = [complex(x) for x in state]
    for index in range(4):
        shifted = list(base)
        shifted[index] += 1j * COMPLEX_STEP
        columns.append([np.imag(value) / COMPLEX_STEP
                        for value in model.derivative(State(*shifted))])
    return np.array(columns, dtype=float).T


def find_equilibrium(model: CoupledModel, swing_guess_rad: float, yaw_guess_rad: float,
                     iterations: int = 60) -> tuple[float, float] | None:
    """Newton on (theta'', psi'') = 0 at rest; None if it does not converge."""
    angle, yaw = float(swing_guess_rad), float(yaw_guess_rad)
    for _ in range(iterations):
        accelerations = model.derivative(State(angle, 0.0, yaw, 0.0))[1::2]
        residual = np.array([float(np.real(v)) for v in accelerations])
        matrix = np.empty((2, 2))
        steps = ((1j * COMPLEX_STEP, 0.0), (0.0, 1j * COMPLEX_STEP))
        for column, (d_angle, d_yaw) in enumerate(steps):
            values = model.derivative(State(angle + d_angle, 0.0, yaw + d_yaw, 0.0))[1::2]
            matrix[:, column] = [np.imag(v) / COMPLEX_STEP for v in values]
        if np.max(np.abs(residual)) < 1e-13:
            return angle, yaw
        try:
            step = np.linalg.solve(matrix, -residual)
        except np.linalg.LinAlgError:
            return (angle, yaw) if np.max(np.abs(residual)) < 1e-10 else None
        scale = min(1.0, 0.3 / max(float(np.max(np.abs(step))), 1e-300))
        angle, yaw = angle + scale * step[0], yaw + scale * step[1]
        if not (math.isfinite(angle) and math.isfinite(yaw)) or abs(angle) >= 0.5 * math.pi:
            return None
    final = model.derivative(State(angle, 0.0, yaw, 0.0))[1::2]
    return (angle, yaw) if max(abs(float(np.real(v))) for v in final) < 1e-10 else None


def _modes(model: CoupledModel, state: State, jacobian: np.ndarray) -> tuple[Mode, ...]:
    values, vectors = np.linalg.eig(jacobian)
    roll_inertia = float(np.real(model.roll_inertia(state.yaw_angle_rad)[0]))
    modes = []
    for value, vector in zip(values, vectors.T):
        if value.imag < 0.0:
            continue
        roll, yaw = vector[0], vector[2]
        roll_energy = roll_inertia * abs(roll) ** 2
        yaw_energy = model.yaw_inertia_kg_m2 * abs(yaw) ** 2
        total = roll_energy + yaw_energy
        pure = min(roll_energy, yaw_energy) <= 1e-20 * total
        ratio = math.inf if abs(roll) <= 1e-300 else abs(yaw) / abs(roll)
        phase = math.nan if pure else math.degrees(np.angle(yaw / roll))
        modes.append(Mode(complex(value), float(value.real), float(value.imag),
                          0.0 if yaw_energy <= 1e-20 * total else ratio, phase,
                          "roll" if roll_energy >= yaw_energy else "yaw"))
    return tuple(sorted(modes, key=lambda m: (m.frequency_rad_s, m.growth_rate_per_s)))


def linearise(config: ExperimentConfig, yaw: YawConfig, speed_m_s: float,
              guess: tuple[float, float]) -> Linearisation | None:
    """Equilibrium near ``guess`` (theta, psi) at ``speed_m_s``, its Jacobian and modes."""
    model = CoupledModel(_at_speed(config, speed_m_s), yaw)
    found = find_equilibrium(model, *guess)
    if found is None:
        return None
    state = State(found[0], 0.0, found[1], 0.0)
    jacobian = state_jacobian(model, state)
    if not np.all(np.isfinite(jacobian)):
        return None
    return Linearisation(float(speed_m_s), found[0], found[1], jacobian,
                         np.linalg.eigvals(jacobian), _modes(model, state, jacobian))


def _crossing(config: ExperimentConfig, yaw: YawConfig, points: list[Linearisation],
              onset: Callable[[Linearisation], bool],
              measure: Callable[[Linearisation], float]) -> tuple[int, float] | None:
    """(index, speed) of the first point where ``onset`` holds, the speed refined by
    brentq on ``measure`` between that point and the one before (None: never)."""
    for index, point in enumerate(points):
        if not onset(point):
            continue
        if index == 0:
            return 0, point.speed_m_s
        previous = points[index - 1]
        guess = (previous.swing_angle_rad, previous.yaw_angle_rad)

        def function(speed: float, guess: tuple[float, float] = guess) -> float:
            found = linearise(config, yaw, speed, guess)
            if found is None:
                raise SlungSimError(f"the equilibrium was lost at {speed!r} m/s")
            return measure(found)
        if function(previous.speed_m_s) == 0.0:
            return index, previous.speed_m_s
        return index, float(brentq(function, previous.speed_m_s, point.speed_m_s,
                                   xtol=1e-10, rtol=1e-12))
    return None


def _static_onset(config: ExperimentConfig, yaw: YawConfig, points: list[Linearisation]
                  ) -> Onset | None:
    # det(J) is the product of the eigenvalues: it changes sign when a real one crosses 0.
    found = _crossing(config, yaw, points, lambda p: p.statically_divergent,
                      lambda p: float(np.linalg.det(p.jacobian)))
    if found is None:
        return None
    index, speed = found
    if index == 0:
        return Onset(speed, None, "divergent at the lowest speed given")
    return Onset(speed, None, "no yaw stiffness: divergent at any speed" if speed == 0.0 else "")


def _oscillatory_onset(config: ExperimentConfig, yaw: YawConfig,
                       points: list[Linearisation]) -> Onset | None:
    found = _crossing(config, yaw, points,
                      lambda p: any(m.unstable and m.oscillatory for m in p.modes),
                      lambda p: p.oscillatory_growth_per_s)
    if found is None:
        return None
    index, speed = found
    if index == 0:
        first = max((m for m in points[0].modes if m.oscillatory),
                    key=lambda m: m.growth_rate_per_s)
        return Onset(speed, first, "growing at the lowest speed given")
    previous = points[index - 1]
    at_onset = linearise(config, yaw, speed, (previous.swing_angle_rad, previous.yaw_angle_rad))
    mode = None if at_onset is None else min(
        (m for m in at_onset.modes if m.oscillatory), key=lambda m: abs(m.growth_rate_per_s))
    return Onset(speed, mode, "")


def analyse(config: ExperimentConfig, yaw: YawConfig, speeds_m_s: np.ndarray,
            label: str = "") -> StabilityReport:
    """Eigenvalues of each branch at each speed, and where each branch goes unstable.

    Raises
    ------
    SlungSimError
        For locked yaw, a negative or unsorted speed list.
    """
    if yaw.locked:
        raise SlungSimError("stability of roll and yaw needs free yaw (locked=False)")
    speeds = np.asarray(speeds_m_s, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(speeds < 0.0) \
            or np.any(np.diff(speeds) <= 0.0) or not np.all(np.isfinite(speeds)):
        raise SlungSimError(f"speeds must be at least two increasing finite values >= 0 m/s, "
                            f"not {speeds.tolist()!r}")
    branches = []
    for name, yaw_guess in BRANCH_GUESSES.items():
        # The narrow branch is followed up in speed from psi = 0. The turned (broadside)
        # branch is followed down from the highest speed, where the Munk moment holds it
        # near 90 deg, until it merges into the narrow one (a pitchfork at the
        # divergence speed when the sling has stiffness).
        turned = yaw_guess != 0.0
        guess = (0.0, yaw_guess)
        points: list[Linearisation] = []
        for speed in (speeds[::-1] if turned else speeds):
            point = linearise(config, yaw, float(speed), guess)
            if point is None or (turned and abs(point.yaw_angle_rad) < MERGED_YAW_RAD):
                break
            points.append(point)
            guess = (point.swing_angle_rad, point.yaw_angle_rad)
        if turned:
            points.reverse()
        branches.append(BranchResult(name, tuple(points), _static_onset(config, yaw, points),
                                     _oscillatory_onset(config, yaw, points)))
    return StabilityReport(label or config.wall_model, speeds, tuple(branches))
