"""Benchmark: the ``closed`` section (3-D, floor and ceiling) against ``images`` (2-D strip).

Run from the repository root:

    PYTHONPATH=ros_ws/src/slung_sim .venv/bin/python bench/bench_closed.py

What it measures, per preset, CPU per call side by side (the compiled code warmed up):

1. The closed section's table build (in memory, once per geometry and process).
2. One state's loads: ``images`` as the yaw model evaluates it (``section_flow``, the
   2-D point dipole and its images, times the span) against ``ClosedSection.loads``
   (lateral and vertical force, yaw moment, potential, blockage).
3. wall_aero's answer to one state: the loads plus the lateral stiffness (the closed
   section's complex step; the 2-D one by its own complex step on ``section_flow``).
4. Locked yaw: ``WallModel.evaluate`` (the whole WallForce answer), ``images`` against
   ``closed``.

The target: wall_aero with the 3-D lattice answers a state in <= 100 us.
"""
from __future__ import annotations

import argparse
import os
import time

from slung_sim.physics.presets import load_preset
from slung_sim.physics.walls.closed import table as table_module
from slung_sim.physics.walls.closed.section_model import make_closed_section
from slung_sim.physics.walls.models import make_wall_model
from slung_sim.physics.walls.potential_yaw import SectionShape, section_added_mass, section_flow

PRESETS = ("conex_42in", "conex_harper_7x9")
STATE = (0.17, 0.012, 0.35)  # lateral offset [m], rise [m], yaw [rad]


def per_call_us(function, count: int) -> float:
    function()
    start = time.perf_counter()
    for _ in range(count):
        function()
    return (time.perf_counter() - start) / count * 1e6


def bench_preset(name: str, calls: int) -> None:
    """Print one preset's rows."""
    offset, rise, yaw = STATE
    config = load_preset(name)
    table_module.cached_table.cache_clear()
    start = time.perf_counter()
    closed = make_closed_section(config)
    locked = make_wall_model("closed", config.replace(wall_model="closed"))
    build_s = time.perf_counter() - start
    added = section_added_mass(SectionShape.RECTANGLE, config.box_length_m, config.box_width_m)
    span = config.box_height_m
    stream, rho, width = config.freestream_speed_m_s, config.air_density_kg_m3, \
        config.tunnel_width_m

    def strip_loads() -> tuple[float, float]:
        flow = section_flow(added, yaw, offset, width, stream, rho)
        return span * flow.force_y_n_per_m, span * flow.moment_n_m_per_m

    def strip_answer() -> tuple[float, float]:
        flow = section_flow(added, yaw, offset, width, stream, rho)
        stepped = section_flow(added, yaw, complex(offset, 1e-30), width, stream, rho)
        return span * flow.force_y_n_per_m, span * stepped.force_y_n_per_m.imag / 1e-30

    def closed_answer() -> tuple[object, float]:
        return (closed.loads(offset, rise, yaw),
                closed.lateral_stiffness_n_per_m(offset, rise, yaw))

    images = make_wall_model("images", config)
    print(f"\n{name} (b = {config.tunnel_width_m} m, h = {config.tunnel_height_m} m): "
          f"closed table + locked series {build_s * 1e3:.0f} ms (with the compiled code's "
          f"load)")
    print(f"  {'per call [us]':34s} {'images (2-D)':>14s} {'closed (3-D)':>14s}")
    rows = [
        ("loads at one state", per_call_us(strip_loads, calls),
         per_call_us(lambda: closed.loads(offset, rise, yaw), calls)),
        ("wall_aero answer (loads + dF/dy)", per_call_us(strip_answer, calls),
         per_call_us(closed_answer, calls)),
        ("locked WallModel.evaluate", per_call_us(lambda: images.evaluate(0.3), calls),
         per_call_us(lambda: locked.evaluate(0.3), calls)),
    ]
    for label, strip_us, closed_us in rows:
        print(f"  {label:34s} {strip_us:14.2f} {closed_us:14.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()}")
    for name in PRESETS:
        bench_preset(name, args.calls)
    print(f"\nload average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
