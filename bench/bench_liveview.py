#!/usr/bin/env python3
"""What a Foxglove viewer costs the lockstep loop: no viewer, a reading one, a stalled one.

    source env.sh && python bench/run_all.py liveview
    python bench/bench_liveview.py [--seconds 10] [--rounds 5] [--target 0.95]

Every run is the main job, ``slung-closed-loop`` (simulator, wall_aero, monitor and
recorder as separate processes on a private ROS_DOMAIN_ID), in lockstep on Case 4 of
the 42-inch preset at dt = 1 ms for ``--seconds``, in one of three variants:

- **none**: no ``--live``, no bridge;
- **reading**: ``--live 0`` and a viewer (``liveview_viewer.py --mode read``) that
  subscribes to every channel the bridge advertises and reads every frame;
- **stalled**: ``--live 0`` and a viewer (``--mode stall``) that subscribes to
  /slung/load_state and /slung/divergence and then never reads its socket, so the TCP
  buffers fill and the bridge's queue for it overflows for the rest of the run.

The variants run in interleaved rounds, the order rotated each round (none, reading,
stalled; then reading, stalled, none; ...), so a drift in the shared machine's load
hits each variant alike. Reported: each variant's median steps/s (steps over the
main job's wall time of the run) and its ratio to the no-viewer median (and the median
of the ratios within a round); each process's CPU time per step while the loop ran
(/proc, start-up left out); and whether every run's result is the same: the summary's
verdict, alert times, growth, amplitude and frequency, and the recorded bag's every
LoadState and DivergenceStatus (all fields but the receive time), bit for bit.

A viewer run counts only if the bridge subscribed to the state for the viewer before
the run started (the main job does not wait for viewers), checked from the nodes' logs;
one whose viewer joined late is run again (``bench_hil.run_viewed_job``, 3 tries).
Targets: the reading and the stalled viewer each at least ``--target`` (0.95) of the
no-viewer rate, every result equal. Exit status 0 when met, 1 otherwise, each miss
printed with its figure and what the CPU figures say about its cause.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import re
import statistics
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_hil import JobResult, run_job, run_viewed_job

#: Variant name -> the viewer ``run_job`` starts for it.
VARIANTS: dict[str, str | None] = {'none': None, 'reading': 'read', 'stalled': 'stall'}
_SUMMARY_LINES = re.compile(r'\] +(frequency|growth|amplitude|verdict|alert|run): +(.*)')


class Run(NamedTuple):
    """One run of the main job in one variant."""

    variant: str
    round_index: int
    result: JobResult
    #: The summary's result lines, the wall time taken out.
    outcome: tuple[str, ...]
    #: Digest of the bag's LoadState and DivergenceStatus streams (receive times left out).
    bag_digest: str
    viewer_lead_s: float

    @property
    def rate(self) -> float:
        return self.result.steps / self.result.wall_s

    def cpu_per_step_us(self) -> dict[str, float]:
        steps = max(self.result.steps, 1)
        return {name: seconds / steps * 1e6
                for name, seconds in self.result.run_cpu_s.items()}

    @property
    def valid(self) -> bool:
        """A viewer run whose viewer joined before the run (or a run without one)."""
        return VARIANTS[self.variant] is None or self.viewer_lead_s > 0.0


def summary_outcome(output: str) -> tuple[str, ...]:
    """The summary's result lines; the run line without its wall time."""
    lines = []
    for key, value in _SUMMARY_LINES.findall(output):
        if key == 'run':
            value = value.split(' in ', 1)[0]
        lines.append(f'{key}: {value}')
    return tuple(lines)


def bag_digest(bag: Path | None) -> str:
    """SHA-256 over every field but ``log_time_ns`` of the bag's states and statuses."""
    if bag is None:
        return 'no bag'
    from slung_sim.bag.reader import read_topic_arrays
    digest = hashlib.sha256()
    for topic in ('/slung/load_state', '/slung/divergence'):
        arrays = read_topic_arrays(bag, topic)
        for name in sorted(arrays):
            if name != 'log_time_ns':
                digest.update(name.encode())
                digest.update(arrays[name].tobytes())
    return digest.hexdigest()[:16]


def bridge_forwarded(result: JobResult) -> str:
    """The bridge's count of messages forwarded per topic, from its log."""
    run_dir = result.run_dir
    log = run_dir / 'logs' / 'live_view.log' if run_dir is not None else None
    if log is None or not log.exists():
        return ''
    match = re.search(r'messages forwarded: (\{.*\})', log.read_text(errors='replace'))
    return match.group(1) if match else '?'


#: The loop's own processes (the bridge and the viewer are what is measured).
LOOP_PROCESSES = ('simulator', 'wall_aero', 'monitor', 'recorder')


def format_cpu(cpu: dict[str, float]) -> str:
    loop = sum(cpu.get(name, 0.0) for name in LOOP_PROCESSES)
    return (', '.join(f'{name} {us:.0f}' for name, us in sorted(cpu.items()))
            + f' us; the loop\'s four {loop:.0f} us')


def median_cpu(runs: list[Run]) -> dict[str, float]:
    names = sorted({name for run in runs for name in run.cpu_per_step_us()})
    return {name: statistics.median(run.cpu_per_step_us().get(name, 0.0) for run in runs)
            for name in names}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='simulated seconds of each run (default 10)')
    parser.add_argument('--rounds', type=int, default=5,
                        help='interleaved rounds of the three variants (default 5)')
    parser.add_argument('--work-dir', type=Path, default=None,
                        help='keep every run (logs, bags) here (default: a temporary '
                             'directory, removed)')
    parser.add_argument('--target', type=float, default=0.95,
                        help='least viewer / no-viewer steps/s ratio (default 0.95)')
    args = parser.parse_args(argv)
    names = list(VARIANTS)
    load_start = os.getloadavg()
    print(f'load average at start: {load_start[0]:.2f} {load_start[1]:.2f} '
          f'{load_start[2]:.2f} (2 cores)', flush=True)
    timeout_s = 20.0 * args.seconds + 120.0
    runs: list[Run] = []
    failures: list[str] = []
    with tempfile.TemporaryDirectory(prefix='bench-liveview-') as tmp:
        if args.work_dir is not None:
            tmp = str(args.work_dir.resolve())
        for round_index in range(args.rounds):
            order = names[round_index % 3:] + names[:round_index % 3]
            round_dir = Path(tmp) / f'round{round_index}'
            round_dir.mkdir(parents=True)
            for variant in order:
                arguments = ['--duration-s', str(args.seconds), '--no-plot']
                viewer = VARIANTS[variant]
                try:
                    result = (run_job(arguments, round_dir, timeout_s) if viewer is None
                              else run_viewed_job(arguments, round_dir, timeout_s, viewer))
                except RuntimeError as exc:   # the main job failed: a result changed
                    lines = str(exc).splitlines()
                    failures.append(f'round {round_index + 1} {variant}: the main job '
                                    f'failed: {lines[-1] if lines else exc}')
                    print(f'round {round_index + 1} {variant:8s} FAILED: {failures[-1]}',
                          flush=True)
                    continue
                run = Run(variant, round_index, result, summary_outcome(result.output),
                          bag_digest(result.bag),
                          result.viewer_lead_s)
                runs.append(run)
                viewer_read = re.search(r'frames read: (\{.*\})', result.viewer_output)
                print(f'round {round_index + 1} {variant:8s} {run.rate:6.0f} steps/s '
                      f'({result.steps} steps in {result.wall_s:.2f} s), load '
                      f'{os.getloadavg()[0]:.1f}; CPU per step: '
                      f'{format_cpu(run.cpu_per_step_us())}'
                      + (f'; viewer subscribed {run.viewer_lead_s:.2f} s before the run, '
                         f'bridge forwarded {bridge_forwarded(result)}'
                         + (f', viewer read {viewer_read.group(1)}' if viewer_read else '')
                         if VARIANTS[variant] else ''), flush=True)
    load_end = os.getloadavg()
    print(f'load average at end: {load_end[0]:.2f} {load_end[1]:.2f} {load_end[2]:.2f}')

    misses: list[str] = list(failures)
    late = [r for r in runs if not r.valid]
    for run in late:
        misses.append(f'round {run.round_index + 1} {run.variant}: the viewer subscribed '
                      f'{-run.viewer_lead_s:.2f} s after the run started (not counted)')
    valid = [r for r in runs if r.valid]
    by_variant = {name: [r for r in valid if r.variant == name] for name in names}
    if not by_variant['none'] or any(not by_variant[name] for name in names):
        misses.append('a variant has no valid run')
        print(f'\n{len(misses)} target(s) missed: ' + '; '.join(misses))
        return 1
    reference = statistics.median(r.rate for r in by_variant['none'])
    reference_cpu = median_cpu(by_variant['none'])
    print(f'\n{"variant":8s}  {"runs":>4s}  {"median steps/s":>14s}  {"ratio":>6s}  '
          f'{"paired ratio":>12s}  median CPU per step while the loop ran')
    for name in names:
        group = by_variant[name]
        median = statistics.median(r.rate for r in group)
        ratio = median / reference
        paired = []
        for viewed in group:
            partner = [r for r in by_variant['none'] if r.round_index == viewed.round_index]
            if partner:
                paired.append(viewed.rate / partner[0].rate)
        cpu = median_cpu(group)
        print(f'{name:8s}  {len(group):4d}  {median:14.0f}  {ratio:6.3f}  '
              f'{statistics.median(paired):12.3f}  {format_cpu(cpu)}')
        if name == 'none':
            continue
        if ratio < args.target:
            extra = {n: cpu.get(n, 0.0) - reference_cpu.get(n, 0.0) for n in cpu}
            cause = ', '.join(f'{n} {us:+.0f} us' for n, us in sorted(extra.items()))
            misses.append(
                f'{name} viewer at {ratio:.3f} of the no-viewer rate (target >= '
                f'{args.target:g}; paired {statistics.median(paired):.3f}); CPU per step '
                f'against no viewer: {cause}; load average {load_start[0]:.1f} to '
                f'{load_end[0]:.1f} on 2 cores')
        print(f'   {"met " if ratio >= args.target else "MISS"} {name} viewer at '
              f'{ratio:.3f} of the no-viewer rate (target >= {args.target:g})')

    reference_run = by_variant['none'][0]
    different = [r for r in runs if (r.outcome, r.bag_digest)
                 != (reference_run.outcome, reference_run.bag_digest)]
    print(f'\nresult of every run ({len(runs)}): '
          + '; '.join(reference_run.outcome) + f'; bag digest {reference_run.bag_digest}')
    for run in different:
        print(f'   differs: round {run.round_index + 1} {run.variant}: '
              + '; '.join(run.outcome) + f'; bag digest {run.bag_digest}')
        misses.append(f'round {run.round_index + 1} {run.variant}: result differs')
    print(f'   {"met " if not different else "MISS"} every run the same result, bit for bit')
    print(f'\n{len(misses)} target(s) missed' + (': ' + '; '.join(misses) if misses else ''))
    return 1 if misses else 0


if __name__ == '__main__':
    sys.exit(main())
