"""Benchmark: a free roll-yaw sweep with simulate_yaw_batch against a solve_ivp loop.

Run from the repository root:

    source env.sh && python bench/bench_yaw_sweep.py

What it measures, in one run:

1. The sweep: ``--configs`` (200) free-yaw configurations around the 42-inch preset
   (image walls; random tunnel width between the 42-inch and the 9-ft tunnel, stream
   3..9 m/s, box width 0.75..1.25 x the CONEX's, sling yaw stiffness 0.02..0.2 N m/rad,
   initial yaw 0.05..0.5 rad), ``--duration`` (50) s at each dt of ``--dts-ms``, by
   :func:`simulate_yaw_batch` (loads at every RK4 stage, the default scheme): its
   default SIMD loop on one thread and on every core, and its ``exact`` loop (bit for
   bit with simulate_coupled) on one thread; the one-time compilation is timed apart.
2. Accuracy: on ``--subset`` (5) configurations that ran to the end, the final state
   against a DOP853 reference at rtol = 1e-13 (atol 1e-15). The error is
   ``sqrt(dtheta^2 + (dtheta'/omega_0)^2 + dpsi^2 + (dpsi'/omega_0)^2)`` [rad], the
   largest over the subset.
3. solve_ivp at the same accuracy: of DOP853 (rtol at half decades 1e-5..1e-12) and
   RK45 (decades 1e-5..1e-9), the one with the fewest right-hand-side evaluations whose
   subset error is no larger than the batch's, for each batch step ``--dts-ms`` (1 ms
   is the preset's, the node's rate; a sweep may take a coarser step for the accuracy
   it needs, and the loop its rtol). The search uses the compiled right-hand side (the
   same function to rounding); the chosen tolerance is then timed with two right-hand
   sides: ``CoupledModel.derivative`` (the scalar model as the library gives it) and
   the kernel's compiled ``derivative`` (the loop's Python overhead only: the strictest
   baseline). The per-configuration time times ``--configs`` gives the loop's time
   (timed on the subset and scaled; said in the report). The batch (on one thread and
   on every core) and the matched loop (both right-hand sides) are timed in
   ``--repeats`` (3) alternating rounds and the best of each kept, so that both sides
   see the shared machine's load alike; the load average over the rounds is printed
   beside each ratio. When no tolerance tried is as accurate as the batch, the most
   accurate one (still less accurate) gives a lower
   bound on the ratio, marked ``>=``.

The target (issue 11) is a batch at least 30 times faster than the loop at the same
accuracy. Absolute times depend on the machine's load, printed first.
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
import scipy.integrate

from slung_sim.physics.batch.yaw import pack_kernel_inputs, simulate_yaw_batch
from slung_sim.physics.presets import load_preset
from slung_sim.physics.yaw.dynamics import CoupledModel, State, YawConfig


def sweep(count: int, seed: int, duration_s: float):
    """Random free-yaw variants of the 42-inch preset: (configs, yaws)."""
    base = load_preset("conex_42in").replace(wall_model="images", forcing="none",
                                             duration_s=duration_s)
    rng = np.random.default_rng(seed)
    widths = rng.uniform(1.0668, 2.7432, count)
    speeds = rng.uniform(3.0, 9.0, count)
    boxes = rng.uniform(0.75, 1.25, count) * base.box_width_m
    stiffness = rng.uniform(0.02, 0.2, count)
    yaw0 = rng.uniform(0.05, 0.5, count)
    configs = [base.replace(tunnel_width_m=float(w), freestream_speed_m_s=float(u),
                            box_width_m=float(b)) for w, u, b in zip(widths, speeds, boxes)]
    yaws = [YawConfig(sling_yaw_stiffness_n_m_per_rad=float(k), initial_yaw_rad=float(p))
            for k, p in zip(stiffness, yaw0)]
    return configs, yaws


def compiled_rhs(config, yaw):
    """The kernel's compiled derivative of one configuration, as a solve_ivp rhs."""
    from slung_sim.physics.batch import yaw_kernel as yaw_batch_kernel
    inputs = pack_kernel_inputs([config], [yaw])
    p, breaks, count, table = (inputs.parameters[0], inputs.breaks[0], int(inputs.counts[0]),
                               inputs.tables[0])
    derivative = yaw_batch_kernel.derivative

    def rhs(_t, y):
        return derivative(p, breaks, count, table, y[0], y[1], y[2], y[3])
    return rhs


def model_rhs(config, yaw):
    """CoupledModel.derivative (numpy on scalars), as a solve_ivp rhs."""
    model = CoupledModel(config, yaw)

    def rhs(_t, y):
        return [float(np.real(v)) for v in model.derivative(State(y[0], y[1], y[2], y[3]))]
    return rhs


def solve_counted(rhs, config, yaw, rtol: float, method: str) -> tuple[np.ndarray, int]:
    """The continuous equations by solve_ivp; the state at the end."""
    start = (config.initial_angle_rad, config.initial_rate_rad_s, yaw.initial_yaw_rad,
             yaw.initial_yaw_rate_rad_s)
    end = config.step_count * config.dt_s
    solution = scipy.integrate.solve_ivp(rhs, (0.0, end), start, method=method, rtol=rtol,
                                         atol=rtol * 1e-2)
    return solution.y[:, -1], int(solution.nfev)


def solve(rhs, config, yaw, rtol: float, method: str) -> np.ndarray:
    """The state at the end (solve_counted without the count)."""
    return solve_counted(rhs, config, yaw, rtol, method)[0]


def state_error(finals: np.ndarray, reference: np.ndarray, omega: np.ndarray) -> float:
    d = finals - reference
    return float(np.max(np.sqrt(d[:, 0] ** 2 + (d[:, 1] / omega) ** 2 + d[:, 2] ** 2
                                + (d[:, 3] / omega) ** 2)))


def timed_loop(make_rhs, pairs, rtol, method):
    start = time.perf_counter()
    finals = np.array([solve(make_rhs(c, y), c, y, rtol, method) for c, y in pairs])
    return (time.perf_counter() - start) / len(pairs), finals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configs", type=int, default=200)
    parser.add_argument("--subset", type=int, default=5)
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--dts-ms", default="1,5,10,20",
                        help="the batch's steps [ms], comma-separated (1 = the preset's)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3,
                        help="best of this many timings, for the batch and the matched loop")
    args = parser.parse_args()
    dts = [float(x) * 1e-3 for x in args.dts_ms.split(",")]

    print(f"load average at start: {' '.join(f'{x:.1f}' for x in os.getloadavg())} "
          f"({os.cpu_count()} cores)")
    configs, yaws = sweep(args.configs, args.seed, args.duration)
    print(f"free roll-yaw sweep: {args.configs} configurations, {args.duration} s, image "
          f"walls, loads at every RK4 stage, at dt = {args.dts_ms} ms")

    short = [c.replace(duration_s=c.dt_s * 10) for c in configs[:4]]
    for exact in (False, True):
        start = time.perf_counter()
        simulate_yaw_batch(short, yaws[:4], exact=exact)
        print(f"{'exact' if exact else 'SIMD'} loop compilation (first call, once per "
              f"process): {time.perf_counter() - start:.2f} s")

    cores = len(os.sched_getaffinity(0))
    # (exact, threads): the SIMD loop on one thread and on every core, the exact one.
    variants = [(False, threads) for threads in sorted({1, cores})] + [(True, 1)]
    stepped = {dt: [c.replace(dt_s=dt) for c in configs] for dt in dts}
    # The results first (they do not depend on the threads: tests/physics/test_yaw_batch.py);
    # the timings below alternate with the loop's, so that both see the same machine load.
    results = {(dt, exact): simulate_yaw_batch(stepped[dt], yaws, exact=exact)
               for dt in dts for exact in (False, True)}
    # The accuracy subset: runs that reach the end at every dt.
    ran = np.flatnonzero(np.all([batch.status == 0 for batch in results.values()], axis=0))
    chosen = ran[:args.subset]
    pairs = [(configs[i], yaws[i]) for i in chosen]
    omega = np.array([configs[i].small_angle_frequency_rad_s for i in chosen])
    print(f"runs that ended at a wall (dt = {args.dts_ms.split(',')[0]} ms): "
          f"{int(np.count_nonzero(results[(dts[0], False)].status))}; accuracy subset: "
          f"{chosen.size} "
          f"that ran to the end")

    reference = np.array([solve(compiled_rhs(c, y), c, y, 1e-13, "DOP853") for c, y in pairs])
    looser = np.array([solve(compiled_rhs(c, y), c, y, 1e-12, "DOP853") for c, y in pairs])
    print(f"reference check: DOP853 at rtol 1e-12 differs from it by "
          f"{state_error(looser, reference, omega):.2e} rad")
    candidates = []
    # DOP853 at half decades (the faster one here), RK45 at decades: a fine enough grid
    # that the matched loop is not much more accurate than the batch.
    grid = [(10.0 ** -e, "DOP853") for e in np.arange(5.0, 12.5, 0.5)]
    grid += [(10.0 ** -e, "RK45") for e in range(5, 10)]
    for rtol, method in grid:
        per_config, finals = timed_loop(compiled_rhs, pairs, rtol, method)
        evaluations = np.mean([solve_counted(compiled_rhs(c, y), c, y, rtol, method)[1]
                               for c, y in pairs])
        candidates.append((rtol, method, per_config, state_error(finals, reference, omega),
                           float(evaluations)))
    print("\nsolve_ivp on the subset, compiled rhs (per configuration):")
    for rtol, method, per_config, error, evaluations in candidates:
        print(f"  {method:6s} rtol {rtol:.1e}: {per_config * 1e3:8.1f} ms, error {error:.2e} "
              f"rad, {evaluations:8.0f} rhs evaluations")

    loop_times: dict[tuple[float, str], list[float]] = {}
    print("\n dt [ms] loop  threads batch [s] error [rad] | solve_ivp match              "
          "loop rhs                 loop [s]  ratio  load")
    for dt in dts:
        errors = {exact: state_error(results[(dt, exact)].final_state[chosen], reference,
                                     omega) for exact in (False, True)}
        # The looser of the two (they differ at the rounding level) sets the match.
        error = max(errors.values())
        matching = [c for c in candidates if c[3] <= error]
        bound = ""
        if not matching:
            # No tolerance tried is as accurate: the most accurate one, less accurate than
            # the batch and still slower, gives a lower bound on the ratio.
            matching = [min(candidates, key=lambda c: c[3])]
            bound = ">="
        # The fewest right-hand-side evaluations (a count, not a time: one timing of
        # each candidate on the shared machine is too noisy to pick by).
        rtol, method, _, ivp_error, _ = min(matching, key=lambda c: (c[4], c[2]))
        # Rounds of (the batch on each thread count, then the loop with each rhs): the
        # best of each over the rounds, so that a burst of load on the shared machine
        # does not favour either side.
        batch_s = dict.fromkeys(variants, math.inf)
        time_loop = (rtol, method) not in loop_times
        loop_s = loop_times.setdefault((rtol, method), [math.inf, math.inf])
        loads = []
        for _ in range(args.repeats):
            for exact, threads in variants:
                start = time.perf_counter()
                simulate_yaw_batch(stepped[dt], yaws, threads=threads, exact=exact)
                batch_s[(exact, threads)] = min(batch_s[(exact, threads)],
                                                time.perf_counter() - start)
            if time_loop:
                for index, make in enumerate((model_rhs, compiled_rhs)):
                    per_config = timed_loop(make, pairs, rtol, method)[0]
                    loop_s[index] = min(loop_s[index], per_config * args.configs)
            loads.append(os.getloadavg()[0])
        load = f"{min(loads):.1f}-{max(loads):.1f}"
        for exact, threads in variants:
            seconds = batch_s[(exact, threads)]
            head = (f"{dt * 1e3:8g} {'exact' if exact else 'SIMD':5s} {threads:7d} "
                    f"{seconds:9.2f}  {errors[exact]:.2e} |")
            for name, loop in zip(("CoupledModel.derivative", "compiled derivative"), loop_s):
                print(f"{head} {method:6s} rtol {rtol:.1e} ({ivp_error:.1e})  {name:23s} "
                      f"{loop:8.1f} {bound:>2s}{loop / seconds:5.1f}x  {load}")
    print(f"(the solve_ivp loop was timed on {chosen.size} configurations and scaled to "
          f"{args.configs}; the loop is one thread, the SIMD batch is shown on one thread and "
          f"on all {cores} cores, the exact one on one thread; load average at the end: "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())})")


if __name__ == "__main__":
    main()
