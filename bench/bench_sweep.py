"""Benchmark: a Case 5 sweep with the batch stepper against a solve_ivp loop.

Run from the repository root:

    PYTHONPATH=ros_ws/src/slung_sim .venv/bin/python bench/bench_sweep.py

What it measures, in one run:

1. The sweep: ``--configs`` (1000) Case 5 configurations (random tunnel width between
   the 42-inch and the 9-ft tunnel, box width 0.5..1.25 x the CONEX's, flatness
   0.05..1), 50 s at dt = 1 ms, one fixed wall_derivative gain, run by
   :func:`simulate_batch` with forces held over the step (the stepper's scheme) and
   with forces at every RK4 stage, on one thread and on every core; the kernel's
   one-time compilation is timed apart.
2. Accuracy: on a subset of ``--subset`` configurations, the final state at 50 s
   against a DOP853 reference at rtol = 3e-14, atol = 3e-16 of the continuous equation
   (at rtol 1e-12 the reference itself is 2e-8 rad off on the section sweep, more than
   the staged batch's 5e-10: it measured its own error). The error is
   ``sqrt(dtheta^2 + (dtheta' / omega_0)^2)`` [rad], the largest over the subset.
3. solve_ivp at the same accuracy: for each scheme, the loosest rtol (RK45 or DOP853,
   whichever is faster) whose subset error is no larger than the batch's, timed on the
   subset; the per-configuration time times ``--configs`` gives the loop's time. (The
   loop is timed on the subset only, and scaled; this is said in the report.)
4. Memory: tracemalloc peak of the batch for 100 vs 1000 configurations without
   keeping steps, and for 100 configurations with and without keep_steps.

The target is a batch at least 30 times faster than the loop at the same accuracy.
"""
from __future__ import annotations

import argparse
import math
import os
import time
import tracemalloc

import numpy as np
import scipy.integrate

from slung_sim.physics.batch.pendulum import simulate_batch
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.walls.models import make_wall_model

#: The reference's rtol (atol 1e-2 of it): scipy's smallest is 100 eps = 2.2e-14.
REFERENCE_RTOL: float = 3e-14


def sweep_configs(count: int, seed: int, wall_model: str, duration_s: float):
    """Random Case 5 configurations around the 42-inch preset.

    With ``section`` (a table per geometry) the geometry stays the preset's and the
    sweep varies the start angle (5 to 35 deg), the stream (4 to 10 m/s: the table
    scales with rho U^2) and the gain (0.5 to 1.5 x) instead.
    """
    base = ExperimentConfig.from_parameters({}).replace(
        wall_model=wall_model, forcing="wall_derivative", duration_s=duration_s)
    rng = np.random.default_rng(seed)
    if wall_model == "section":
        angles = np.radians(rng.uniform(5.0, 35.0, count))
        speeds = rng.uniform(4.0, 10.0, count)
        gains = rng.uniform(0.5, 1.5, count) * base.forcing_gain_s
        return [base.replace(initial_angle_rad=float(a), freestream_speed_m_s=float(u),
                             forcing_gain_s=float(g))
                for a, u, g in zip(angles, speeds, gains, strict=True)]
    widths = rng.uniform(1.0668, 2.7432, count)
    boxes = rng.uniform(0.5, 1.25, count) * base.box_width_m
    flatness = rng.uniform(0.05, 1.0, count)
    return [base.replace(tunnel_width_m=float(w), box_width_m=float(b),
                         box_height_m=float(f * b))
            for w, b, f in zip(widths, boxes, flatness, strict=True)]


def solve_one(config, rtol: float, method: str):
    """The continuous equation with solve_ivp; returns the state at the end."""
    walls = make_wall_model(config.wall_model, config)
    pendulum = config.pendulum
    length = pendulum.centre_distance_m
    gain = config.forcing_gain_s

    def rhs(_t, state):
        angle, rate = state
        force, stiffness = walls.force_and_stiffness(length * math.sin(angle))
        force = force + gain * stiffness * length * math.cos(angle) * rate
        return (rate, pendulum.angular_acceleration(angle, rate, force))

    end = config.step_count * config.dt_s
    solution = scipy.integrate.solve_ivp(
        rhs, (0.0, end), (config.initial_angle_rad, config.initial_rate_rad_s),
        method=method, rtol=rtol, atol=rtol * 1e-2)
    return solution.y[:, -1]


def state_error(angle, rate, reference, omega):
    return float(np.max(np.hypot(angle - reference[:, 0], (rate - reference[:, 1]) / omega)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configs", type=int, default=1000)
    parser.add_argument("--subset", type=int, default=10)
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--wall-model", default="paper",
                        help="paper, images, images-N or section (section: a fixed geometry, "
                             "see sweep_configs)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    print(f"load average at start: {os.getloadavg()}")
    configs = sweep_configs(args.configs, args.seed, args.wall_model, args.duration)
    subset = configs[:args.subset]
    omega = np.array([c.small_angle_frequency_rad_s for c in subset])
    print(f"Case 5 sweep: {args.configs} configurations, {args.duration} s at dt = "
          f"{configs[0].dt_s * 1e3:g} ms ({configs[0].step_count} steps), wall model "
          f"{args.wall_model}, gain {configs[0].forcing_gain_s:.6g} s")

    reference = np.array([solve_one(c, REFERENCE_RTOL, "DOP853") for c in subset])

    # The kernel compiles on first use; time that apart (once per process and model),
    # with and without a step history (another specialization), so that neither the
    # timings nor the memory peaks below include compilation. The warm-up runs every
    # configuration of the sweep for 10 steps, so that whatever the timed calls compile
    # (a kernel that depends on the configurations' tables, say) is compiled here.
    # Each thread count too: one thread passes whole (contiguous) arrays, more pass
    # slices of them, and numba compiles a loop for each layout.
    short = [c.replace(duration_s=c.dt_s * 10) for c in configs]
    cores = len(os.sched_getaffinity(0))
    start = time.perf_counter()
    simulate_batch(short)
    compile_s = time.perf_counter() - start
    for threads in sorted({1, cores}):
        simulate_batch(short, threads=threads)
        simulate_batch(short, keep_steps=True, threads=threads)
    print(f"kernel compilation (first call, once per process): {compile_s:.2f} s")

    rows = []
    for staged in (False, True):
        for threads in sorted({1, cores}):
            start = time.perf_counter()
            batch = simulate_batch(configs, staged_forces=staged, threads=threads)
            batch_s = time.perf_counter() - start
            contact = int(np.count_nonzero(batch.status))
            error = state_error(batch.final_angle_rad[:args.subset],
                                batch.final_rate_rad_s[:args.subset], reference, omega)
            rows.append((staged, threads, batch_s, error, contact))

    candidates = []
    # Down to 1e-13: the staged batch's error (5e-10 rad on the section sweep) lies
    # below what RK45 reaches at 1e-11 (2.5e-9).
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13):
        for method in ("RK45", "DOP853"):
            start = time.perf_counter()
            finals = np.array([solve_one(c, rtol, method) for c in subset])
            per_config = (time.perf_counter() - start) / len(subset)
            candidates.append((rtol, method, per_config,
                               state_error(finals[:, 0], finals[:, 1], reference, omega)))
    print("\nsolve_ivp on the subset (per configuration):")
    for rtol, method, per_config, error in candidates:
        print(f"  {method:6s} rtol {rtol:.0e}: {per_config * 1e3:8.1f} ms, error {error:.2e} rad")

    print("\nscheme                 threads  batch [s]  error [rad]  solve_ivp match          "
          "  loop [s] (scaled)  ratio")
    for staged, threads, batch_s, error, _contact in rows:
        matching = [c for c in candidates if c[3] <= error]
        name = "forces at RK4 stages" if staged else "forces held (stepper)"
        if not matching:
            print(f"{name:22s} {threads:7d}  {batch_s:9.2f}  {error:.2e}   no solve_ivp "
                  f"tolerance tried reaches it")
            continue
        rtol, method, per_config, ivp_error = min(matching, key=lambda c: c[2])
        loop_s = per_config * args.configs
        print(f"{name:22s} {threads:7d}  {batch_s:9.2f}  {error:.2e}   {method} rtol {rtol:.0e} "
              f"({ivp_error:.1e})  {loop_s:10.1f}        {loop_s / batch_s:6.1f}x")
    print(f"(wall contacts in the sweep: {rows[0][4]}; the solve_ivp loop was timed on "
          f"{args.subset} configurations and scaled to {args.configs}; the loop is one "
          f"thread, the batch is shown on one thread and on all {cores} cores)")

    print("\nmemory (tracemalloc peak):")
    for count, keep in ((100, False), (1000, False), (100, True)):
        chosen = sweep_configs(count, args.seed, args.wall_model, args.duration)
        tracemalloc.start()
        simulate_batch(chosen, keep_steps=keep)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"  {count:5d} configurations, keep_steps={keep!s:5s}: {peak / 1e6:8.2f} MB")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
