#!/usr/bin/env python3
"""Realtime mode at 500 Hz: the 99th percentile of the simulator's step jitter.

    source env.sh && python bench/bench_realtime.py [--seconds 20] [--rate-hz 500]

Measured side by side in one run, each on a private ROS_DOMAIN_ID:

1. **reference**: a bare rclpy steady-clock timer at the same rate in its own process
   (SingleThreadedExecutor, an empty callback): the jitter the executor itself has here;
2. **realtime simulator**: the ``simulator`` (``mode:=realtime``, dt = 1/rate) with
   ``wall_aero`` on the Case-4 preset, as separate processes; jitter, tick rate and the
   age of the held force, as the simulator reports them at the end of the run.

Jitter is ``|tick interval - dt|``. The report gives both p99s and their ratio (the
simulator's loop over the bare timer's); the tick rate must stay within 1% of the rate
asked for (exit status 1 otherwise): a late tick takes the steps it missed
(``max_catch_up_steps``), so simulation time keeps up with the wall clock.
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lockstep import REPO_ROOT, _Domain, _spawn, _stop, _wait_for

sys.path.insert(0, str(REPO_ROOT / 'tools'))

_REFERENCE = re.compile(r'reference: rate ([0-9.]+) Hz, p50 ([0-9.]+) ms, p99 ([0-9.]+) ms, '
                        r'max ([0-9.]+) ms')
_SIMULATOR = re.compile(
    r'(?P<steps>\d+) steps in (?P<elapsed>[0-9.]+) s \(\d+ steps/s; [0-9.]+ s simulated\); '
    r'ticks \d+, tick rate ([0-9.]+) Hz, catch-up steps \d+, jitter p50 ([0-9.]+) ms, '
    r'p99 ([0-9.]+) ms, max ([0-9.]+) ms; force age p50 \d+, p99 \d+, max \d+ steps, '
    r'mean ([0-9.]+) steps; .*time since arrival \(secondary\) max ([0-9.]+) ms')


def _reference_main(rate_hz: float, seconds: float) -> int:
    """A bare rclpy timer at ``rate_hz`` for ``seconds`` (runs in its own process)."""
    import time

    import numpy as np
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    rclpy.init()
    node = Node('bench_reference_timer')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    ticks: list[float] = []
    count = int(rate_hz * seconds)
    node.create_timer(1.0 / rate_hz, lambda: ticks.append(time.monotonic()),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    while len(ticks) < count:
        executor.spin_once(timeout_sec=1.0)
    intervals = np.diff(ticks)
    jitter = np.abs(intervals - 1.0 / rate_hz)
    print(f'reference: rate {1.0 / np.mean(intervals):.2f} Hz, p50 '
          f'{np.percentile(jitter, 50) * 1e3:.3f} ms, p99 {np.percentile(jitter, 99) * 1e3:.3f} '
          f'ms, max {np.max(jitter) * 1e3:.3f} ms', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def measure_reference(rate_hz: float, seconds: float, work: Path) -> re.Match:
    domain = _Domain()
    log = work / 'reference.log'
    process = _spawn([sys.executable, __file__, '--reference', '--rate-hz', str(rate_hz),
                      '--seconds', str(seconds)], domain.env, log)
    try:
        return _wait_for(process, log, _REFERENCE, seconds + 60.0)
    finally:
        _stop([process])
        domain.close()


def measure_simulator(rate_hz: float, seconds: float, work: Path) -> re.Match:
    from ros2_run import find_executable
    domain = _Domain()
    processes = []
    try:
        common = ['--ros-args', '-p', 'preset:=conex_42in', '-p', 'forcing:=wall_derivative',
                  '-p', f'dt_s:={1.0 / rate_hz!r}', '-p', f'duration_s:={float(seconds)!r}']
        wall_log, sim_log = work / 'wall_aero.log', work / 'simulator.log'
        processes.append(_spawn(
            [str(find_executable('slung_sim', 'wall_aero')), *common], domain.env, wall_log))
        processes.append(_spawn(
            [str(find_executable('slung_sim', 'simulator')), *common, '-p', 'mode:=realtime'],
            domain.env, sim_log))
        return _wait_for(processes[1], sim_log, _SIMULATOR, seconds + 60.0)
    finally:
        _stop(processes)
        domain.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rate-hz', type=float, default=500.0)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--reference', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.reference:
        return _reference_main(args.rate_hz, args.seconds)
    with tempfile.TemporaryDirectory(prefix='bench-realtime-') as tmp:
        reference = measure_reference(args.rate_hz, args.seconds, Path(tmp))
        simulator = measure_simulator(args.rate_hz, args.seconds, Path(tmp))
    ref_p99, sim_p99 = float(reference.group(3)), float(simulator.group(5))
    tick_rate = float(simulator.group(3))
    # Steps per second of wall time, start-up (the first force) excluded by the
    # simulator's own count of the run.
    sim_rate = int(simulator.group('steps')) / float(simulator.group('elapsed'))
    print(f'bare rclpy timer at {args.rate_hz:g} Hz: rate {float(reference.group(1)):.2f} Hz, '
          f'jitter p50 {reference.group(2)} ms, p99 {ref_p99:.3f} ms, max {reference.group(4)} ms')
    print(f'realtime simulator + wall_aero:  steps {sim_rate:.2f} /s, ticks {tick_rate:.2f} '
          f'Hz, jitter p50 {simulator.group(4)} ms, p99 {sim_p99:.3f} ms, max '
          f'{simulator.group(6)} ms; held force age mean {simulator.group(7)} steps; time since '
          f'arrival max {simulator.group(8)} ms')
    print(f'p99 jitter ratio simulator / bare timer: {sim_p99 / max(ref_p99, 1e-6):.2f}')
    ok = abs(sim_rate - args.rate_hz) <= 0.01 * args.rate_hz
    print(f'step rate within 1% of {args.rate_hz:g} Hz: {"yes" if ok else "NO"}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
