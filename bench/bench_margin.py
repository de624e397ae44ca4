"""Benchmark: an 8-speed subcritical sweep offline against the same runs through the graph.

Run from the repository root:

    source env.sh && python bench/bench_margin.py [--duration 20] [--speeds 1.0:3.0:8]

Both sides are ``slung-speed-sweep`` as a user runs it, each in a fresh process, one
after the other in this run. The offline side runs twice: first as it finds numba's
on-disk cache of the yaw batch's kernels (in a fresh install: empty, so it compiles and
fills it, as a user's first sweep does), then again with the cache filled (every later
sweep). The runs: the 42-inch preset with the four-leg sling 0.02, 0.05, 0.25 m,
``--speeds``, one run per speed (``--second-amplitude 0``) of ``--duration`` s at dt = 2
ms, offline (the compiled batch) and ``--graph lockstep`` (slung-closed-loop per speed: simulator,
wall_aero, monitors and recorder as processes, the bag read back). The target (issue 20)
is the offline sweep in under 10 % of the graph's time. It prints the wall times, both
ratios (first and later offline sweep), the predicted divergence speeds and the load
average before and after each side.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _sweep(out: Path, speeds: str, duration: float, extra: list[str]) -> tuple[float, dict]:
    command = [sys.executable, "-c", "from slung_sim.tools.speed_sweep.cli import main; "
               "import sys; sys.exit(main())", "--four-leg", "0.02,0.05,0.25", "--speeds",
               speeds, "--duration", repr(duration), "--second-amplitude", "0",
               "--no-progress", "--json", "--out", str(out), *extra]
    start = time.monotonic()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    elapsed = time.monotonic() - start
    return elapsed, json.loads((out / "speed_sweep.json").read_text())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--speeds", default="1.0:3.0:8")
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}", flush=True)
    with tempfile.TemporaryDirectory() as directory:
        root = Path(directory)
        first_s, offline = _sweep(root / "offline_first", args.speeds, args.duration, [])
        print(f"offline, as the kernel cache was found: {first_s:.1f} s, load "
              f"{os.getloadavg()}", flush=True)
        offline_s, offline = _sweep(root / "offline", args.speeds, args.duration, [])
        print(f"offline, cache filled: {offline_s:.1f} s, load {os.getloadavg()}", flush=True)
        graph_s, graph = _sweep(root / "graph", args.speeds, args.duration,
                                ["--graph", "lockstep"])
        print(f"graph (lockstep): {graph_s:.1f} s, load {os.getloadavg()}", flush=True)
    truth = offline["linear_truth"]["onset_speed_m_s"]
    for name, data in (("offline", offline), ("graph", graph)):
        prediction = data["prediction"]
        print(f"{name}: predicted {prediction['zero_speed_m_s']:.4f} m/s, band "
              f"{prediction['band_m_s']}, linear truth {truth:.4f} m/s "
              f"({100 * (prediction['zero_speed_m_s'] / truth - 1):+.3f} %)")
    for name, seconds in (("first offline sweep", first_s), ("later offline sweeps", offline_s)):
        ratio = seconds / graph_s
        print(f"{name} / graph = {ratio:.4f} (target < 0.10: "
              f"{'met' if ratio < 0.1 else 'MISSED'})")
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
