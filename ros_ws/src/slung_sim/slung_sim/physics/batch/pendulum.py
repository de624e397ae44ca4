"""Many pendulum runs at once: :func:`simulate_batch`, the stepper's scheme vectorized.

It runs :class:`~slung_sim.physics.pendulum.integrate.PendulumStepper`'s scheme (or
forces at every RK4 stage) over many configurations in the compiled loop of
:mod:`slung_sim.physics.batch.pendulum_kernel`. Docs: docs/physics.md, "Integration".
"""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.pendulum.integrate import resolve_forcing
from slung_sim.physics.pendulum.stepper import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.walls.models import ClosedWalls, SectionWalls, make_batch_wall_model


@dataclass
class BatchResult:
    """Many runs at once.

    Attributes
    ----------
    status : ndarray of int, shape (n_configs,)
        StepStatus per configuration.
    stop_step : ndarray of int, shape (n_configs,)
        Index of the last state reached.
    final_angle_rad, final_rate_rad_s : ndarray, shape (n_configs,)
        The last (finite) state.
    amplitude_at_end_rad : ndarray, shape (n_configs,)
        Peak |theta| of the last complete half-cycle (between two zero crossings) before
        the end; NaN for runs that stopped or had fewer than two crossings.
    first_peak_rad : ndarray, shape (n_configs,)
        Peak |theta| of the first complete half-cycle (NaN before two crossings).
    frequency_rad_s : ndarray, shape (n_configs,)
        ``pi (n_crossings - 1) / (t_last - t_first)`` from the zero crossings
        (linearly interpolated); NaN with fewer than three crossings.
    max_abs_angle_rad : ndarray, shape (n_configs,)
        Largest |theta| reached.
    time_s : ndarray, shape (n_steps + 1,) or None
        Only with ``keep_steps``.
    swing_angle_rad : ndarray, shape (n_steps + 1, n_configs) or None
        Every step, only with ``keep_steps``.
    """

    status: npt.NDArray[np.int64]
    stop_step: npt.NDArray[np.int64]
    final_angle_rad: FloatArray
    final_rate_rad_s: FloatArray
    amplitude_at_end_rad: FloatArray
    first_peak_rad: FloatArray
    frequency_rad_s: FloatArray
    max_abs_angle_rad: FloatArray
    time_s: FloatArray | None = None
    swing_angle_rad: FloatArray | None = None
    messages: list[str] = field(default_factory=list)


def _stacked(configs: Sequence[ExperimentConfig],
             getter: Callable[[ExperimentConfig], float]) -> FloatArray:
    return np.array([float(getter(config)) for config in configs])


def simulate_batch(configs: Sequence[ExperimentConfig], *, keep_steps: bool = False,
                   staged_forces: bool = False, threads: int | None = None) -> BatchResult:
    """Run many configurations at once with the stepper's scheme, vectorized.

    Parameters
    ----------
    configs : sequence of ExperimentConfig
        All with the same ``dt_s`` and ``step_count``; wall models and forcings may differ.
    keep_steps : bool
        Keep every step's angle (memory n_steps x n_configs); otherwise only running
        summaries, so memory does not grow with the number of steps.
    staged_forces : bool
        False (default): hold the forces over each step, exactly the scheme of
        :class:`PendulumStepper` (results agree with :func:`simulate` to rounding).
        True: evaluate the wall force and the yaw stand-in at every RK4 stage, the
        classical fourth-order scheme for the continuous equation (no node graph can
        do this; it is for accurate sweeps).
    threads : int, optional
        Threads to run chunks of configurations in; by default the cores this process
        may use. The result does not depend on it.

    Returns
    -------
    BatchResult

    Raises
    ------
    SlungSimError
        If the configurations disagree on dt_s or the number of steps, or are empty.
    """
    # numba is imported here, not with the module: the nodes' stepper does not need it.
    from slung_sim.physics.batch import pendulum_kernel as batch_kernel
    configs = list(configs)
    if not configs:
        raise SlungSimError("simulate_batch needs at least one configuration")
    dt = float(configs[0].dt_s)
    steps = configs[0].step_count
    for index, config in enumerate(configs):
        if config.dt_s != dt or config.step_count != steps:
            raise SlungSimError(f"configuration {index} has dt_s={config.dt_s!r}, "
                                f"{config.step_count} steps; the batch needs dt_s={dt!r}, "
                                f"{steps} steps for all")
    n = len(configs)
    length = _stacked(configs, lambda c: c.centre_distance_m)
    inverse_inertia = 1.0 / _stacked(configs, lambda c: c.resolved_inertia_about_pivot_kg_m2)
    # Per unit inertia, so that each stage is theta'' = lever F cos - gravity sin - damping r.
    gravity = _stacked(configs, lambda c: c.mass_kg * c.gravity_m_s2 * c.centre_distance_m) \
        * inverse_inertia
    damping = _stacked(configs, lambda c: c.damping_n_m_s_per_rad) * inverse_inertia
    lever = length * inverse_inertia
    max_offset = _stacked(configs, lambda c: c.max_lateral_offset_m)
    forcings = [resolve_forcing(config) for config in configs]
    sine = np.array([f.kind == "sine" for f in forcings])
    derivative = np.array([f.kind == "wall_derivative" for f in forcings])
    amplitude = np.where(sine, [f.amplitude_n for f in forcings], 0.0)
    frequency = np.where(sine, [f.frequency_rad_s for f in forcings], 0.0)
    phase = np.where(sine, [f.phase_rad for f in forcings], 0.0)
    gain = np.where(derivative, [f.gain_s for f in forcings], 0.0)

    inputs = dict(length=length, lever=lever, gravity=gravity, damping=damping,
                  max_offset=max_offset, amplitude=amplitude, frequency=frequency,
                  phase=phase, gain=gain)
    angle = _stacked(configs, lambda c: c.initial_angle_rad)
    # Updated in place by the kernel.
    running = dict(
        angle=angle, rate=_stacked(configs, lambda c: c.initial_rate_rad_s),
        status=np.zeros(n, dtype=np.int64), stop_step=np.full(n, steps, dtype=np.int64),
        segment_peak=np.abs(angle), last_peak=np.full(n, np.nan),
        first_peak=np.full(n, np.nan), first_crossing_s=np.full(n, np.nan),
        last_crossing_s=np.full(n, np.nan), crossings=np.zeros(n, dtype=np.int64),
        max_abs=np.abs(angle))
    history: FloatArray | None = None
    if keep_steps:
        history = np.empty((steps + 1, n))
        history[0] = angle
    groups: dict[str, list[int]] = {}
    for index, config in enumerate(configs):
        groups.setdefault(config.wall_model, []).append(index)
    threads = len(os.sched_getaffinity(0)) if threads is None else int(threads)
    if threads < 1:
        raise SlungSimError(f"threads={threads} must be at least 1")
    for name, indices in groups.items():
        # One kernel call per wall model (the configurations are independent), so that
        # the model is fixed inside the compiled loop.
        rows = np.array(indices)
        model = make_batch_wall_model(name, [configs[i] for i in indices])
        group = {key: value[rows] for key, value in running.items()}
        if history is None:
            group_history: FloatArray = np.empty((0, rows.size))
        else:
            group_history = history if rows.size == n else history[:, rows]
        law_table = model.law.kernel_table() \
            if isinstance(model, (SectionWalls, ClosedWalls)) else None
        batch_kernel.run_batch(
            model.code, model.image_count, bool(staged_forces), steps, dt,
            min(threads, rows.size), model.kernel_coefficients(), group_history,
            law_table, **{key: value[rows] for key, value in inputs.items()}, **group)
        for key, value in group.items():
            running[key][rows] = value
        if history is not None and rows.size != n:
            history[:, rows] = group_history
    status, stop_step = running["status"], running["stop_step"]
    crossings = running["crossings"]
    messages = [""] * n
    for i in np.flatnonzero(status == StepStatus.BLEW_UP):
        messages[i] = (f"the state became non-finite at step {stop_step[i] + 1}: "
                       f"the run blew up")
    for i in np.flatnonzero(status == StepStatus.WALL_CONTACT):
        messages[i] = f"wall contact at t = {stop_step[i] * dt:.6g} s"
    amplitude_at_end = np.where(status == StepStatus.OK, running["last_peak"], np.nan)
    frequency_rad_s = np.full(n, np.nan)
    counted = crossings >= 3
    frequency_rad_s[counted] = np.pi * (crossings[counted] - 1) / (
        running["last_crossing_s"][counted] - running["first_crossing_s"][counted])
    return BatchResult(
        status=status, stop_step=stop_step, final_angle_rad=running["angle"],
        final_rate_rad_s=running["rate"], amplitude_at_end_rad=amplitude_at_end,
        first_peak_rad=running["first_peak"], frequency_rad_s=frequency_rad_s,
        max_abs_angle_rad=running["max_abs"],
        time_s=np.arange(steps + 1, dtype=np.float64) * dt if keep_steps else None,
        swing_angle_rad=history,
        messages=messages)
