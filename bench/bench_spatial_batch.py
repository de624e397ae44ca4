"""Benchmark: a roll-pitch-yaw sweep with simulate_spatial_batch against a solve_ivp loop.

Run from the repository root:

    source env.sh && python bench/bench_spatial_batch.py

The method is bench/bench_yaw_sweep.py's (itself bench_sweep.py's), with pitch free:

1. The sweep: ``--configs`` (200) free-pitch, free-yaw configurations around the
   42-inch preset (image walls; random tunnel width between the 42-inch and the 9-ft
   tunnel, stream 3..9 m/s, box width 0.75..1.25 x the CONEX's, sling yaw stiffness
   0.02..0.2 N m/rad, initial yaw 0.05..0.5 rad, initial pitch 0..0.2 rad, C_D
   0.8..1.3), ``--duration`` (20) s at each dt of ``--dts-ms``, by
   :func:`simulate_spatial_batch` (loads at every RK4 stage, the default scheme): its
   default SIMD loop on one thread and on every core, and its ``exact`` loop (libm,
   simulate_spatial to rounding) on one thread; the one-time compilation is timed apart.
2. Accuracy: on ``--subset`` (5) configurations that ran to the end, the final state
   against a DOP853 reference at rtol = 1e-13 (atol 1e-15), for two subsets apart:
   ``smooth`` runs, whose yaw stays in one quadrant, and ``crossing`` runs, whose yaw
   crosses a multiple of 90 deg, where the drag's projected area
   ``H (w |cos psi| + L |sin psi|)`` has a kink: a fixed-step RK4 loses its order there
   (its error falls as dt^2 rather than dt^4), an adaptive solve_ivp does not. The error is
   ``sqrt(dphi^2 + (dphi'/omega_0)^2 + dtheta^2 + (dtheta'/omega_0)^2 + dpsi^2
   + (dpsi'/omega_0)^2)`` [rad], the largest over the subset.
3. solve_ivp at the same accuracy: of DOP853 (rtol at half decades 1e-5..1e-12) and
   RK45 (decades 1e-5..1e-9), the one with the fewest right-hand-side evaluations whose
   subset error is no larger than the batch's, for each batch step. The search uses the
   kernel's compiled right-hand side (the same function to rounding); the chosen
   tolerance is then timed with two right-hand sides: ``SpatialModel.derivative`` (the
   scalar model as the library gives it: the brief's baseline) and the kernel's compiled
   ``derivative`` (the loop's Python overhead only: the strictest baseline). The
   per-configuration time times ``--configs`` gives the loop's time (timed on the subset
   and scaled; said in the report). The batch and the matched loop are timed in
   ``--repeats`` (2) alternating rounds and the best of each kept; the load average over
   the rounds is printed beside each ratio. When no tolerance tried is as accurate as
   the batch, the most accurate one (still less accurate) gives a lower bound on the
   ratio, marked ``>=``.

The target (issue 22) is a batch at least 30 times faster than a solve_ivp loop of
SpatialModel.derivative at the same accuracy. Absolute times depend on the machine's
load, printed first.
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
import scipy.integrate

from slung_sim.physics.batch.spatial import pack_spatial_inputs, simulate_spatial_batch
from slung_sim.physics.presets import load_preset
from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.yaw.dynamics import YawConfig


def sweep(count: int, seed: int, duration_s: float):
    """Random free-pitch variants of the 42-inch preset: (configs, yaws, pitches)."""
    base = load_preset("conex_42in").replace(wall_model="images", forcing="none",
                                             duration_s=duration_s)
    rng = np.random.default_rng(seed)
    widths = rng.uniform(1.0668, 2.7432, count)
    speeds = rng.uniform(3.0, 9.0, count)
    boxes = rng.uniform(0.75, 1.25, count) * base.box_width_m
    stiffness = rng.uniform(0.02, 0.2, count)
    yaw0 = rng.uniform(0.05, 0.5, count)
    pitch0 = rng.uniform(0.0, 0.2, count)
    drag = rng.uniform(0.8, 1.3, count)
    configs = [base.replace(tunnel_width_m=float(w), freestream_speed_m_s=float(u),
                            box_width_m=float(b)) for w, u, b in zip(widths, speeds, boxes)]
    yaws = [YawConfig(sling_yaw_stiffness_n_m_per_rad=float(k), initial_yaw_rad=float(p))
            for k, p in zip(stiffness, yaw0)]
    pitches = [PitchConfig(mode=PitchMode.FREE, initial_pitch_rad=float(t),
                           drag_coefficient=float(d)) for t, d in zip(pitch0, drag)]
    return configs, yaws, pitches


def compiled_rhs(config, yaw, pitch):
    """The kernel's compiled derivative of one configuration, as a solve_ivp rhs."""
    from slung_sim.physics.batch import spatial_kernel
    inputs = pack_spatial_inputs([config], [yaw], [pitch])
    p, breaks, count, table = (inputs.parameters[0], inputs.breaks[0], int(inputs.counts[0]),
                               inputs.tables[0])
    xx, yy = inputs.closed_xx[0], inputs.closed_yy[0]
    derivative = spatial_kernel.derivative

    def rhs(_t, y):
        return derivative(p, breaks, count, table, xx, yy, y[0], y[1], y[2], y[3], y[4], y[5])
    return rhs


def model_rhs(config, yaw, pitch):
    """SpatialModel.derivative (the scalar model), as a solve_ivp rhs."""
    model = SpatialModel(config, yaw, pitch)

    def rhs(_t, y):
        return [float(np.real(v)) for v in model.derivative(SpatialState(*(float(x) for x in y)))]
    return rhs


def start_state(config, yaw, pitch):
    return (config.initial_angle_rad, config.initial_rate_rad_s, pitch.initial_pitch_rad,
            pitch.initial_pitch_rate_rad_s, yaw.initial_yaw_rad, yaw.initial_yaw_rate_rad_s)


def solve_counted(rhs, config, yaw, pitch, rtol: float, method: str):
    """The continuous equations by solve_ivp; the state at the end and the rhs count."""
    end = config.step_count * config.dt_s
    solution = scipy.integrate.solve_ivp(rhs, (0.0, end), start_state(config, yaw, pitch),
                                         method=method, rtol=rtol, atol=rtol * 1e-2)
    return solution.y[:, -1], int(solution.nfev)


def state_error(finals: np.ndarray, reference: np.ndarray, omega: np.ndarray) -> float:
    d = finals - reference
    return float(np.max(np.sqrt(d[:, 0] ** 2 + (d[:, 1] / omega) ** 2 + d[:, 2] ** 2
                                + (d[:, 3] / omega) ** 2 + d[:, 4] ** 2
                                + (d[:, 5] / omega) ** 2)))


def timed_loop(make_rhs, triples, rtol, method):
    start = time.perf_counter()
    finals = np.array([solve_counted(make_rhs(*t), *t, rtol, method)[0] for t in triples])
    return (time.perf_counter() - start) / len(triples), finals


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configs", type=int, default=200)
    parser.add_argument("--subset", type=int, default=5)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--dts-ms", default="1,5,10",
                        help="the batch's steps [ms], comma-separated (1 = the preset's)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=2,
                        help="best of this many timings, for the batch and the matched loop")
    args = parser.parse_args()
    dts = [float(x) * 1e-3 for x in args.dts_ms.split(",")]

    print(f"load average at start: {_load()} ({os.cpu_count()} cores)")
    configs, yaws, pitches = sweep(args.configs, args.seed, args.duration)
    print(f"roll-pitch-yaw sweep: {args.configs} configurations, {args.duration} s, image "
          f"walls, loads at every RK4 stage, at dt = {args.dts_ms} ms")

    short = [c.replace(duration_s=c.dt_s * 10) for c in configs[:4]]
    cores = len(os.sched_getaffinity(0))
    for exact in (False, True):
        start = time.perf_counter()
        simulate_spatial_batch(short, yaws[:4], pitches[:4], exact=exact)
        print(f"{'exact' if exact else 'SIMD'} loop compilation (first call, once per process; "
              f"cached on disk): {time.perf_counter() - start:.2f} s")
        for threads in sorted({1, cores}):
            simulate_spatial_batch(short, yaws[:4], pitches[:4], threads=threads, exact=exact)

    stepped = {dt: [c.replace(dt_s=dt) for c in configs] for dt in dts}
    results = {dt: simulate_spatial_batch(stepped[dt], yaws, pitches) for dt in dts}
    exact_results = {dt: simulate_spatial_batch(stepped[dt], yaws, pitches, exact=True)
                     for dt in dts}
    for dt in dts:
        gap = np.max(np.abs(results[dt].final_state - exact_results[dt].final_state))
        same = bool(np.array_equal(results[dt].status, exact_results[dt].status))
        print(f"dt = {dt * 1e3:g} ms: SIMD against the exact loop, largest final-state "
              f"difference {gap:.1e}, same stops: {same}")
    ran = np.flatnonzero(np.all([batch.status == 0 for batch in results.values()], axis=0))
    subsets = {name: ran[np.isin(ran, rows)][:args.subset]
               for name, rows in zip(("smooth", "crossing"), split_by_kinks(
                   [stepped[min(dts)][i] for i in ran], [yaws[i] for i in ran],
                   [pitches[i] for i in ran], ran))}
    print(f"runs that ended at a wall (dt = {args.dts_ms.split(',')[0]} ms): "
          f"{int(np.count_nonzero(results[dts[0]].status))}; of the {ran.size} that ran to the "
          f"end, {len(split_by_kinks_cache['smooth'])} keep psi in one quadrant (smooth) and "
          f"{len(split_by_kinks_cache['crossing'])} cross psi = 0 or 90 deg (crossing)")
    print("(the drag's projected area H (w |cos psi| + L |sin psi|) has a kink at every "
          "multiple of 90 deg: a fixed-step RK4 loses its order at each crossing, an "
          "adaptive solve_ivp does not; so the two kinds are matched separately)")
    for name, chosen in subsets.items():
        if chosen.size == 0:
            print(f"\nno {name} run in the sweep: skipped")
            continue
        compare(name, chosen, configs, yaws, pitches, dts, stepped, results, args, cores)
    print(f"(each solve_ivp loop was timed on its subset and scaled to {args.configs}; the loop "
          f"is one thread, the batch (the whole sweep; its error is the SIMD loop's, the exact "
          f"one's equal to rounding) is shown on one thread and on all {cores} cores (SIMD), "
          f"one thread (exact); load average at the end: {_load()})")


split_by_kinks_cache: dict[str, list[int]] = {"smooth": [], "crossing": []}


def split_by_kinks(configs, yaws, pitches, rows):
    """(smooth rows, crossing rows): whether sin psi and cos psi keep their signs."""
    batch = simulate_spatial_batch(configs, yaws, pitches, keep_steps=True)
    assert batch.history is not None
    yaw = batch.history[4]
    sine, cosine = np.sign(np.sin(yaw)), np.sign(np.cos(yaw))
    kept = np.all(sine == sine[:1], axis=0) & np.all(cosine == cosine[:1], axis=0)
    split_by_kinks_cache["smooth"] = [int(r) for r in np.asarray(rows)[kept]]
    split_by_kinks_cache["crossing"] = [int(r) for r in np.asarray(rows)[~kept]]
    return split_by_kinks_cache["smooth"], split_by_kinks_cache["crossing"]


def compare(name, chosen, configs, yaws, pitches, dts, stepped, results, args, cores):
    """The accuracy match and the timed rounds of one subset."""
    triples = [(configs[i], yaws[i], pitches[i]) for i in chosen]
    omega = np.array([configs[i].small_angle_frequency_rad_s for i in chosen])
    print(f"\n== {name} subset: {chosen.size} runs (sweep rows {chosen.tolist()})")
    reference = np.array([solve_counted(compiled_rhs(*t), *t, 1e-13, "DOP853")[0]
                          for t in triples])
    looser = np.array([solve_counted(compiled_rhs(*t), *t, 1e-12, "DOP853")[0]
                       for t in triples])
    print(f"reference check: DOP853 at rtol 1e-12 differs from it by "
          f"{state_error(looser, reference, omega):.2e} rad")
    candidates = []
    grid = [(10.0 ** -e, "DOP853") for e in np.arange(5.0, 12.5, 0.5)]
    grid += [(10.0 ** -e, "RK45") for e in range(5, 10)]
    for rtol, method in grid:
        per_config, finals = timed_loop(compiled_rhs, triples, rtol, method)
        evaluations = np.mean([solve_counted(compiled_rhs(*t), *t, rtol, method)[1]
                               for t in triples])
        candidates.append((rtol, method, per_config, state_error(finals, reference, omega),
                           float(evaluations)))
    print("solve_ivp on the subset, compiled rhs (per configuration):")
    for rtol, method, per_config, error, evaluations in candidates:
        print(f"  {method:6s} rtol {rtol:.1e}: {per_config * 1e3:8.1f} ms, error {error:.2e} "
              f"rad, {evaluations:8.0f} rhs evaluations")

    loop_times: dict[tuple[float, str], list[float]] = {}
    print(" dt [ms] loop  threads batch [s] error [rad] | solve_ivp match              "
          "loop rhs                  loop [s]  ratio  load")
    for dt in dts:
        error = state_error(results[dt].final_state[chosen], reference, omega)
        matching = [c for c in candidates if c[3] <= error]
        bound = ""
        if not matching:
            matching = [min(candidates, key=lambda c: c[3])]
            bound = ">="
        rtol, method, _, ivp_error, _ = min(matching, key=lambda c: (c[4], c[2]))
        # (exact, threads): the SIMD loop on one thread and on every core, the exact one.
        variants = [(False, threads) for threads in sorted({1, cores})] + [(True, 1)]
        batch_s = dict.fromkeys(variants, math.inf)
        time_loop = (rtol, method) not in loop_times
        loop_s = loop_times.setdefault((rtol, method), [math.inf, math.inf])
        loads = []
        for _ in range(args.repeats):
            for exact, threads in variants:
                start = time.perf_counter()
                simulate_spatial_batch(stepped[dt], yaws, pitches, threads=threads, exact=exact)
                batch_s[(exact, threads)] = min(batch_s[(exact, threads)],
                                                time.perf_counter() - start)
            if time_loop:
                for index, make in enumerate((model_rhs, compiled_rhs)):
                    per_config = timed_loop(make, triples, rtol, method)[0]
                    loop_s[index] = min(loop_s[index], per_config * args.configs)
            loads.append(os.getloadavg()[0])
        load = f"{min(loads):.1f}-{max(loads):.1f}"
        for (exact, threads), seconds in batch_s.items():
            head = (f"{dt * 1e3:8g} {'exact' if exact else 'SIMD':5s} {threads:7d} "
                    f"{seconds:9.2f}  {error:.2e} |")
            for rhs_name, loop in zip(("SpatialModel.derivative", "compiled derivative"),
                                      loop_s):
                print(f"{head} {method:6s} rtol {rtol:.1e} ({ivp_error:.1e})  {rhs_name:23s} "
                      f"{loop:8.1f} {bound:>2s}{loop / seconds:6.1f}x  {load}")


if __name__ == "__main__":
    main()
