"""Benchmark: the ``section`` wall model against ``images``, side by side in one run.

Run from the repository root (XDG_CACHE_HOME decides which table cache is used):

    PYTHONPATH=ros_ws/src/slung_sim .venv/bin/python bench/bench_section.py [--build]

What it measures:

1. The table's build time per preset (``--build``: cold, into a temporary cache; else
   the time to read it from the cache, and the build time is not measured).
2. CPU per state, as wall_aero spends it: locked yaw ``WallModel.evaluate`` (the whole
   WallForce answer), and free yaw ``coupled_wall_loads`` (loads plus the
   complex-step stiffness), ``images`` against ``section``; and the bare compiled table
   evaluation.

The target is wall_aero's section answer in <= 30 us a state. For the batches at the
same accuracy as solve_ivp, run ``bench/bench_sweep.py --wall-model section``.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

from slung_sim.physics.presets import load_preset
from slung_sim.physics.walls.models import make_wall_model
from slung_sim.physics.walls.section import table as table_module
from slung_sim.physics.yaw.dynamics import CoupledModel, State, YawConfig
from slung_sim.physics.yaw.stepper import coupled_wall_loads

PRESETS = ("conex_42in", "conex_harper_7x9")


def per_call_us(function, count: int) -> float:
    function()
    start = time.perf_counter()
    for _ in range(count):
        function()
    return (time.perf_counter() - start) / count * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", action="store_true",
                        help="build each preset's table cold (minutes each)")
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()}")
    print("\ntable per preset:")
    for name in PRESETS:
        config = load_preset(name)
        spec = table_module.box_table_spec(config.box_length_m, config.box_width_m,
                                           config.tunnel_width_m)
        if args.build:
            with tempfile.TemporaryDirectory() as cache:
                os.environ["XDG_CACHE_HOME"] = cache
                start = time.perf_counter()
                table_module.load_or_build_table(spec)
                print(f"  {name:18s} cold build {time.perf_counter() - start:8.1f} s")
        table_module.cached_table.cache_clear()
        start = time.perf_counter()
        table_module.cached_table(spec)
        print(f"  {name:18s} load from cache {1e3 * (time.perf_counter() - start):8.1f} ms "
              f"(or build, if it was not cached)")

    config = load_preset("conex_42in").replace(forcing="none")
    print(f"\nCPU per state on conex_42in ({args.calls} calls each):")
    print(f"  {'wall_aero answer':44s} {'images [us]':>12s} {'section [us]':>13s}")
    locked = {m: make_wall_model(m, config.replace(wall_model=m)) for m in ("images", "section")}
    times = [per_call_us(lambda m=m: locked[m].evaluate(0.3), args.calls) for m in locked]
    print(f"  {'locked yaw: evaluate (WallForce fields)':44s} {times[0]:12.2f} {times[1]:13.2f}")
    times = [per_call_us(lambda m=m: locked[m].force_and_stiffness(0.14), args.calls)
             for m in locked]
    print(f"  {'locked yaw: force_and_stiffness':44s} {times[0]:12.2f} {times[1]:13.2f}")
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05)
    state = State(0.3, 0.1, 0.4, 0.2)
    coupled = {m: CoupledModel(config.replace(wall_model=m), yaw) for m in ("images", "section")}
    times = [per_call_us(lambda m=m: coupled_wall_loads(coupled[m], state), args.calls)
             for m in coupled]
    print(f"  {'free yaw: coupled_wall_loads (+stiffness)':44s} {times[0]:12.2f} "
          f"{times[1]:13.2f}")
    # Within FOLD_WIDTH_RAD of psi = 0 the table also sums the fold's correction (two
    # more series): the section's dearest state, and where a free yaw starts.
    folded = state._replace(yaw_angle_rad=0.2)
    times = [per_call_us(lambda m=m: coupled_wall_loads(coupled[m], folded), args.calls)
             for m in coupled]
    print(f"  {'free yaw, psi = 0.2 (the fold correction)':44s} {times[0]:12.2f} "
          f"{times[1]:13.2f}")
    table = coupled["section"].section_table
    assert table is not None
    bare = per_call_us(lambda: table.evaluate(0.14, 0.4), args.calls)
    print(f"  {'section table evaluate alone':44s} {'-':>12s} {bare:13.2f}")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
