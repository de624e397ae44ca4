#!/usr/bin/env python3
"""The whole graph in real time against lockstep truth, on each executor, side by side
in one run.

    source env.sh && python bench/run_all.py hil
    python bench/bench_hil.py [--seconds 30] [--pingpong-steps 5000] [--rounds 2]
                              [--executors events,single] [--no-viewer] [--no-yaw]
                              [--no-fast]

Every measurement runs the main job, ``slung-closed-loop`` (simulator, wall_aero,
monitor and recorder as separate processes, each on a private ROS_DOMAIN_ID), on
Case 4 of the 42-inch preset, once per executor (``--executor``:
``slung_sim.ros_common.executors``; events is the default, single the fallback):

1. **lockstep truth** at dt = 1 ms: its verdict, alert time and growth rate are the
   reference; its steps per second the main job's lockstep speed. Targets: >= 2000
   steps/s, and >= 0.75 of the raw ping-pong (``bench_lockstep``) on the events
   executor, measured in the same run (``--rounds`` alternated rounds);
2. **real time** at dt = 1 ms for S seconds. Targets: ticks >= 990 Hz with no catch-up
   step, force age p99 <= 1 and max <= 2 steps, health ok, growth rate within 2% of
   lockstep, the same verdict with the alert time within one evaluation period, every
   step in the bag, and the four nodes' CPU <= 0.6 ms per step together;
3. the same **with a Foxglove viewer** reading every channel (``--live``;
   ``liveview_viewer.py --mode read``), and **with ``--yaw free``** (Case 2, its own
   lockstep truth): healthy; then **with ``--latency-compensation``** (reported);
4. **real time at dt = 0.5 ms** (2 kHz; the preset with ``dt_s`` halved): reported, a
   healthy run the stretch target;
5. **latency offline**: ``slung_sim.loop.latency.delayed_force_run`` with a constant
   force age of 0, 1, 2, 5 and 20 steps, compensation off and on, through the offline
   detector: what a given age does to the verdict and the growth rate, without noise.

Each node's CPU time per step (user + system, from /proc while the loop runs) is
printed for every run, with the load average. Exit status 0 when every target of the
default executor is met, 1 otherwise; misses are listed with their figures (the
fallback's are reported beside, not targets).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lockstep import REPO_ROOT, _Domain, measure_pingpong

sys.path.insert(0, str(REPO_ROOT / 'tools'))

_CLK_TCK = os.sysconf('SC_CLK_TCK')
#: The main job's exit status for a run whose results cannot be trusted (an overrun):
#: a measurement, not a failure of the benchmark.
EXIT_UNTRUSTED = 3


class JobResult(NamedTuple):
    """What one main-job run printed, and its processes' CPU time: over the whole job
    (``cpu_s``) and while the loop ran (``run_cpu_s``: from the job's ``running:`` line
    to the simulator's log of the run's end, sampled every 0.1 s; start-up and shut-down
    left out). A viewer's (``liveview_viewer``) is ``viewer``."""

    output: str
    cpu_s: dict[str, float]
    run_cpu_s: dict[str, float]
    viewer_output: str = ''
    #: How long before the run the bridge subscribed to the state for the viewer [s]
    #: (``viewer_lead_s``); nan without a viewer.
    viewer_lead_s: float = math.nan

    def find(self, pattern: str, default: str = 'nan') -> str:
        match = re.search(pattern, self.output)
        return match.group(1) if match else default

    def number(self, pattern: str) -> float:
        return float(self.find(pattern))

    @property
    def steps(self) -> int:
        return int(self.find(r'run:\s+\w+ at t=[0-9.]+ s \((\d+) steps', '0'))

    @property
    def wall_s(self) -> float:
        return self.number(r'simulated in ([0-9.]+) s wall time')

    @property
    def verdict(self) -> str:
        return self.find(r'verdict:\s+(\w+)', '?')

    @property
    def alert_s(self) -> float:
        return self.number(r'alert:\s+\w+ at t=([0-9.]+) s')

    @property
    def growth_per_s(self) -> float:
        return self.number(r'growth:\s+(-?[0-9.]+) 1/s')

    @property
    def bag(self) -> Path | None:
        found = self.find(r'bag:\s+(\S+)', '')
        return Path(found) if found else None

    @property
    def run_dir(self) -> Path | None:
        found = self.find(r'run directory: (\S+)', '')
        return Path(found) if found else None


def _cpu_seconds(pid: int) -> float | None:
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / _CLK_TCK   # utime + stime


#: A viewer for ``run_job``: ``read`` (every channel, keeping up) or ``stall`` (the state
#: and the verdict, never read); see ``liveview_viewer.py``.
VIEWER_SCRIPT = Path(__file__).resolve().parent / 'liveview_viewer.py'


def run_job(arguments: list[str], work: Path, timeout_s: float,
            viewer: str | None = None) -> JobResult:
    """Run ``slung-closed-loop`` to its end, sampling its children's CPU time.

    With ``viewer`` (``read`` or ``stall``) the job gets ``--live 0`` and a
    ``liveview_viewer`` process connects to the address it prints as soon as it prints
    it; the viewer's CPU time is sampled as ``viewer`` and it is stopped after the job.
    """
    from ros2_run import find_executable
    domain = _Domain()
    index = len(list(work.glob('job*.log')))
    log = work / f'job{index}.log'
    cpu: dict[str, float] = {}
    at_start: dict[str, float] = {}
    at_end: dict[str, float] = {}
    run_ended = False
    viewer_process: subprocess.Popen | None = None
    viewer_log = work / f'job{index}.viewer.log'
    if viewer is not None:
        arguments = [*arguments, '--live', '0']
    try:
        with open(log, 'w') as handle:
            process = subprocess.Popen(
                [str(find_executable('slung_sim', 'slung-closed-loop')), *arguments,
                 '--out-dir', str(work)], env=domain.env, stdout=handle,
                stderr=subprocess.STDOUT, start_new_session=True)
        if viewer is not None:
            with open(viewer_log, 'w') as handle:
                viewer_process = subprocess.Popen(
                    [sys.executable, str(VIEWER_SCRIPT), '--address-from', str(log),
                     '--mode', viewer], stdout=handle, stderr=subprocess.STDOUT,
                    start_new_session=True)
        deadline = time.monotonic() + timeout_s
        while process.poll() is None:
            if time.monotonic() > deadline:
                process.kill()
                raise RuntimeError(f'slung-closed-loop {arguments} did not end within '
                                   f'{timeout_s} s:\n{log.read_text()}')
            text = log.read_text(errors='replace')
            pids = [(name, int(pid)) for name, pid
                    in re.findall(r'started (\w+) \(pid (\d+)\)', text)]
            if viewer_process is not None:
                pids.append(('viewer', viewer_process.pid))
            running = 'running:' in text
            if running and not run_ended:
                run_ended = _simulator_stopped(text)
            for name, pid in pids:
                seconds = _cpu_seconds(pid)
                if seconds is None:   # stopped (the nodes are, before the summary)
                    continue
                cpu[name] = seconds
                if not running:
                    at_start[name] = seconds
                elif not run_ended:
                    at_end[name] = seconds
            time.sleep(0.1)
        output = log.read_text(errors='replace')
        if process.returncode not in (0, EXIT_UNTRUSTED):
            raise RuntimeError(f'slung-closed-loop {arguments} exited with '
                               f'{process.returncode}:\n{output}')
        run_cpu = {name: seconds - at_start.get(name, 0.0) for name, seconds in at_end.items()}
        result = JobResult(output, cpu, run_cpu, _stop_viewer(viewer_process, viewer_log))
        return result._replace(viewer_lead_s=viewer_lead_s(result)) if viewer else result
    finally:
        if viewer_process is not None and viewer_process.poll() is None:
            viewer_process.kill()
        domain.close()


def run_viewed_job(arguments: list[str], work: Path, timeout_s: float, viewer: str,
                   attempts: int = 3, failures: list[str] | None = None) -> JobResult:
    """``run_job`` with ``viewer``, run again (up to ``attempts`` runs) while the viewer
    joined the run late: the main job does not wait for viewers, and a viewer that
    joins during the run is not the measurement (nor is the DDS matching it costs).
    With ``failures``, a main job that fails is recorded there (its last line) and run
    again too; without, its RuntimeError propagates."""
    for attempt in range(1, attempts + 1):
        try:
            result = run_job(arguments, work, timeout_s, viewer=viewer)
        except RuntimeError as exc:
            if failures is None or attempt == attempts:
                raise
            failures.append(str(exc).splitlines()[-1])
            print(f'   (the main job failed with a viewer: {failures[-1]}; run again)',
                  flush=True)
            continue
        if result.viewer_lead_s > 0.0 or attempt == attempts:
            return result
        print(f'   (the viewer subscribed {-result.viewer_lead_s:.2f} s after the run '
              f'started: run again)', flush=True)
    raise AssertionError('unreachable')


def _simulator_stopped(job_output: str) -> bool:
    """Whether the simulator's log says the run has stopped (finished or otherwise)."""
    found = re.search(r'run directory: (\S+)', job_output)
    log = Path(found.group(1)) / 'logs' / 'simulator.log' if found else None
    if log is None or not log.exists():
        return False
    return re.search(r'\]: run_state (finished|wall_contact|blew_up|overrun) ',
                     log.read_text(errors='replace')) is not None


def _stop_viewer(process: subprocess.Popen | None, log: Path) -> str:
    """SIGTERM the viewer (it prints what it read and exits 0); its output."""
    if process is None:
        return ''
    process.terminate()
    try:
        code = process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        code = process.wait()
    output = log.read_text(errors='replace')
    if code != 0:
        raise RuntimeError(f'the viewer exited with {code}:\n{output}')
    return output


_LOG_STAMP = r'\[(\d+\.\d+)\] \[{node}\]: {text}'


def viewer_lead_s(result: JobResult) -> float:
    """How long before the run started the bridge subscribed to the state for a viewer
    [s] (from the stamps of the live_view and simulator logs); negative: the viewer
    joined the run late; nan: it never subscribed."""
    logs = result.run_dir / 'logs' if result.run_dir is not None else None
    if logs is None or not (logs / 'live_view.log').exists():
        return math.nan
    subscribed = re.search(_LOG_STAMP.format(node='live_view',
                                             text='a viewer subscribed to /slung/load_state'),
                           (logs / 'live_view.log').read_text(errors='replace'))
    started = re.search(_LOG_STAMP.format(node='simulator', text='run_state running'),
                        (logs / 'simulator.log').read_text(errors='replace'))
    if subscribed is None or started is None:
        return math.nan
    return float(started.group(1)) - float(subscribed.group(1))


def bag_step_count(bag: Path | None) -> tuple[int, int]:
    """(distinct LoadState steps in the bag, their highest step_index + 1)."""
    if bag is None:
        return 0, 0
    from slung_sim.bag.reader import read_topic_arrays
    arrays = read_topic_arrays(bag, '/slung/load_state')
    steps = arrays['step_index']
    return len(set(steps.tolist())), int(steps.max()) + 1 if steps.size else 0


def cpu_line(result: JobResult) -> str:
    steps = max(result.steps, 1)
    return ', '.join(f'{name} {seconds / steps * 1e6:.0f} us'
                     for name, seconds in sorted(result.run_cpu_s.items()))


def realtime_figures(result: JobResult) -> tuple[float, int, float]:
    """A real-time run's tick rate [Hz], catch-up steps and force age p99 [steps]."""
    return (result.number(r'ticks:\s+\d+ at ([0-9.]+) Hz'),
            int(result.find(r'catch-up steps (\d+)', '-1')),
            result.number(r'force age:\s+p50 \d+, p99 (\d+)'))


def offline_latency(seconds: float) -> list[str]:
    """Verdict and growth rate with a constant force age, compensation off and on."""
    from slung_sim.loop.latency import delayed_force_run
    from slung_sim.monitor.divergence import STATE_NAMES, detect_over_trace
    from slung_sim.physics.cases import case_config
    from slung_sim.physics.presets import load_preset
    base = load_preset('conex_42in').replace(duration_s=float(seconds), dt_s=0.001)
    config = case_config(4, base, gain_s=base.forcing_gain_s)
    truth = delayed_force_run(config, 0)
    lines = []
    for delay in (0, 1, 2, 5, 20):
        for compensate in ((False,) if delay == 0 else (False, True)):
            run = delayed_force_run(config, delay, compensate)
            trace = detect_over_trace(run.time_s, run.swing_angle_rad)
            final = trace.transitions[-1] if trace.transitions else None
            error = float(abs(run.swing_angle_rad - truth.swing_angle_rad[:run.time_s.size]
                              ).max())
            lines.append(
                f'  age {delay:2d} steps, compensation {"on " if compensate else "off"}: '
                f'verdict {STATE_NAMES.get(int(trace.state[-1]), "?")}, alert at '
                f'{trace.alert_time_s:.3f} s, growth {trace.growth_rate_per_s[-1]:.5f} 1/s'
                f', max angle error {error:.2e} rad'
                + (f' (last change {final.state_name})' if final is not None else ''))
    return lines


def fast_preset(work: Path, dt_s: float) -> Path:
    """The 42-inch preset with ``dt_s`` in place of its step, as a parameter file."""
    from slung_sim.physics import presets
    config = presets.load_preset('conex_42in').replace(dt_s=dt_s)
    path = work / f'conex_42in_dt{dt_s:g}.yaml'
    path.write_text(presets.format_parameter_file(
        config.to_parameters(), header=f'conex_42in with dt_s {dt_s:g} (bench_hil)'))
    return path


#: Real-time targets (issue 19).
TICK_RATE_HZ = 990.0
FORCE_AGE_P99_STEPS = 1.0
FORCE_AGE_MAX_STEPS = 2.0
GROWTH_TOLERANCE = 0.02
GRAPH_CPU_PER_STEP_S = 0.6e-3
LOCKSTEP_STEPS_PER_S = 2000.0
LOCKSTEP_PINGPONG_RATIO = 0.75


def graph_cpu_per_step_s(result: JobResult) -> float:
    """The four loop nodes' CPU per step together [s] (the bridge and viewer aside)."""
    nodes = ('simulator', 'wall_aero', 'monitor', 'recorder', 'yaw_monitor')
    return sum(seconds for name, seconds in result.run_cpu_s.items()
               if name in nodes) / max(result.steps, 1)


def realtime_checks(result: JobResult, truth: JobResult | None, evaluation_period_s: float,
                    bag_steps: dict[int, tuple[int, int]], healthy_only: bool = False,
                    ) -> list[tuple[bool, str]]:
    """The real-time targets for ``result`` against the lockstep ``truth``."""
    tick_rate, catch_up, p99 = realtime_figures(result)
    age_max = result.number(r'force age:\s+p50 \d+, p99 \d+, max (\d+)')
    healthy = 'health:     ok' in result.output
    checks = [(healthy, 'health ok' if healthy else 'health NOT HEALTHY')]
    if healthy_only:
        return checks
    checks += [
        (tick_rate >= TICK_RATE_HZ, f'tick rate {tick_rate:.1f} Hz (target >= {TICK_RATE_HZ:g})'),
        (catch_up == 0, f'{catch_up} catch-up steps (target 0)'),
        (p99 <= FORCE_AGE_P99_STEPS, f'force age p99 {p99:.0f} steps (target <= '
                                     f'{FORCE_AGE_P99_STEPS:g})'),
        (age_max <= FORCE_AGE_MAX_STEPS, f'force age max {age_max:.0f} steps (target <= '
                                         f'{FORCE_AGE_MAX_STEPS:g})'),
        (graph_cpu_per_step_s(result) <= GRAPH_CPU_PER_STEP_S,
         f'graph CPU {graph_cpu_per_step_s(result) * 1e3:.3f} ms per step (target <= '
         f'{GRAPH_CPU_PER_STEP_S * 1e3:g})'),
    ]
    if truth is not None:
        growth_error = (abs(result.growth_per_s - truth.growth_per_s) / abs(truth.growth_per_s)
                        if truth.growth_per_s else math.inf)
        alert_shift = abs(result.alert_s - truth.alert_s)
        checks += [
            (growth_error <= GROWTH_TOLERANCE, f'growth {result.growth_per_s:.5f} 1/s, '
                                               f'{growth_error * 100:.1f}% from lockstep '
                                               f'(target <= {GROWTH_TOLERANCE * 100:g}%)'),
            (result.verdict == truth.verdict, f'verdict {result.verdict} against '
                                              f'{truth.verdict}'),
            (alert_shift <= evaluation_period_s or (math.isnan(result.alert_s)
                                                    and math.isnan(truth.alert_s)),
             f'alert at {result.alert_s:.3f} s, shifted {alert_shift:.3f} s (target <= '
             f'{evaluation_period_s:g} s)'),
        ]
    if id(result) in bag_steps:
        recorded = bag_steps[id(result)][0]
        checks.append((recorded == result.steps + 1,
                       f'bag holds {recorded} of {result.steps + 1} steps'))
    return checks


def print_run(label: str, result: JobResult, checks: list[tuple[bool, str]],
              misses: list[str] | None) -> None:
    """One run's lines, its CPU per step and its checks; misses are added to ``misses``
    (None: reported only)."""
    print(f'\n{label}:')
    for line in result.output.splitlines():
        if re.search(r'\] +(loop|ticks|force age|overruns|health|verdict|alert|growth):',
                     line):
            print('   ' + line.split('] ', 1)[1])
    print(f'   CPU per step: {cpu_line(result)}; graph {graph_cpu_per_step_s(result) * 1e6:.0f}'
          f' us')
    for ok, what in checks:
        print(f'   {"met " if ok else ("MISS" if misses is not None else "miss")} {what}')
        if not ok and misses is not None:
            misses.append(f'{label}: {what}')


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=30.0,
                        help='simulated seconds of each main-job run (default 30)')
    parser.add_argument('--pingpong-steps', type=int, default=5000)
    parser.add_argument('--rounds', type=int, default=2,
                        help='alternated ping-pong / lockstep rounds (default 2)')
    parser.add_argument('--executors', default='events,single',
                        help='executors to measure, the first one\'s targets count '
                             '(default events,single)')
    parser.add_argument('--no-viewer', dest='viewer', action='store_false',
                        help='leave out the real-time runs with a Foxglove viewer connected')
    parser.add_argument('--no-yaw', dest='yaw', action='store_false',
                        help='leave out the real-time run with --yaw free')
    parser.add_argument('--no-fast', dest='fast', action='store_false',
                        help='leave out the real-time run at dt = 0.5 ms')
    args = parser.parse_args(argv)
    from slung_sim.monitor.divergence import DetectorConfig
    evaluation_period_s = DetectorConfig().evaluation_period_s
    kinds = [kind.strip() for kind in args.executors.split(',') if kind.strip()]
    misses: list[str] = []
    print(f'load average at start: {os.getloadavg()[0]:.2f} (2 cores)', flush=True)
    timeout_s = 20.0 * args.seconds + 120.0
    seconds = ['--duration-s', str(args.seconds)]
    with tempfile.TemporaryDirectory(prefix='bench-hil-') as tmp:
        work = Path(tmp)
        fast = fast_preset(work, 0.0005)
        pingpong: dict[str, list[float]] = {kind: [] for kind in kinds}
        lockstep: dict[str, list[JobResult]] = {kind: [] for kind in kinds}
        for round_index in range(args.rounds):
            for kind in kinds:
                round_dir = work / f'round{round_index}-{kind}'
                round_dir.mkdir()
                pingpong[kind].append(measure_pingpong(args.pingpong_steps, round_dir, kind))
                lockstep[kind].append(run_job([*seconds, '--executor', kind], round_dir,
                                              timeout_s))
                rate = lockstep[kind][-1].steps / lockstep[kind][-1].wall_s
                print(f'round {round_index + 1}, {kind:6s}: ping-pong {pingpong[kind][-1]:.0f} '
                      f'round trips/s; main job in lockstep {rate:.0f} steps/s (ratio '
                      f'{rate / pingpong[kind][-1]:.3f}); CPU per step: '
                      f'{cpu_line(lockstep[kind][-1])} (load {os.getloadavg()[0]:.2f})',
                      flush=True)
        runs: dict[str, list[tuple[str, JobResult, JobResult | None, bool]]] = {}
        failed: list[str] = []

        def attempt(kind: str, label: str, job: Callable[[], JobResult],
                    reference: JobResult | None, healthy_only: bool) -> None:
            """One run, kept in ``runs``; a main job that fails is a miss with its last
            line, and the others go on."""
            try:
                result = job()
            except RuntimeError as exc:
                last = str(exc).strip().splitlines()[-1]
                failed.append(f'{kind} {label}: the main job failed: {last}')
                print(f'{kind} {label}: FAILED ({last})', flush=True)
                return
            runs[kind].append((label, result, reference, healthy_only))
            tick_rate, catch_up, p99 = realtime_figures(result)
            print(f'{kind} {label}: ticks {tick_rate:.1f} Hz, catch-up {catch_up}, force age '
                  f'p99 {p99:.0f}; {cpu_line(result)} (load {os.getloadavg()[0]:.2f})',
                  flush=True)

        for kind in kinds:
            runs[kind] = []
            realtime = [*seconds, '--mode', 'realtime', '--executor', kind, '--allow-overrun']
            truth = lockstep[kind][-1]
            attempt(kind, 'real time', partial(run_job, realtime, work, timeout_s), truth, False)
            if args.viewer:
                attempt(kind, 'real time + viewer', partial(
                    run_viewed_job, realtime, work, timeout_s, 'read', attempts=5), truth, True)
            if args.yaw:
                yaw = ['--case', '2', '--yaw', 'free']
                try:
                    yaw_truth: JobResult | None = run_job([*seconds, '--executor', kind, *yaw],
                                                          work, timeout_s)
                except RuntimeError as exc:
                    failed.append(f'{kind} lockstep --yaw free: {str(exc).splitlines()[-1]}')
                    yaw_truth = None
                attempt(kind, 'real time, --yaw free (Case 2)',
                        partial(run_job, [*realtime, *yaw], work, timeout_s), yaw_truth, True)
            attempt(kind, 'real time + --latency-compensation',
                    partial(run_job, [*realtime, '--latency-compensation'], work,
                            timeout_s),
                    truth, True)
            if args.fast:
                attempt(kind, 'real time at dt = 0.5 ms',
                        partial(run_job, [*realtime, '--preset', str(fast)], work,
                                timeout_s),
                        None, True)
            print(f'{kind}: real-time runs done (load {os.getloadavg()[0]:.2f})', flush=True)
        bag_steps = {id(result): bag_step_count(result.bag)
                     for kind in kinds for result in [lockstep[kind][-1]]
                     + [entry[1] for entry in runs[kind]]}
        print(f'load average at end: {os.getloadavg()[0]:.2f}', flush=True)

    for index, kind in enumerate(kinds):
        counted = misses if index == 0 else None
        print(f'\n===== executor {kind}' + (' (targets)' if index == 0 else ' (reported)'))
        best_rate = max(r.steps / r.wall_s for r in lockstep[kind])
        best_ratio = best_rate / max(pingpong[kinds[0]])
        truth = lockstep[kind][-1]
        print(f'main job in lockstep: best {best_rate:.0f} steps/s; against the {kinds[0]} '
              f'ping-pong (best {max(pingpong[kinds[0]]):.0f} round trips/s) {best_ratio:.3f}; '
              f'its own ping-pong {max(pingpong[kind]):.0f}; CPU per step {cpu_line(truth)}; '
              f'graph {graph_cpu_per_step_s(truth) * 1e6:.0f} us')
        print(f'lockstep truth: verdict {truth.verdict}, alert {truth.alert_s:.3f} s, growth '
              f'{truth.growth_per_s:.5f} 1/s; bag {bag_steps[id(truth)][0]} of '
              f'{truth.steps + 1} steps')
        for ok, what in [(best_rate >= LOCKSTEP_STEPS_PER_S,
                          f'lockstep {best_rate:.0f} steps/s (target >= '
                          f'{LOCKSTEP_STEPS_PER_S:g})'),
                         (best_ratio >= LOCKSTEP_PINGPONG_RATIO,
                          f'lockstep at {best_ratio:.3f} of the {kinds[0]} ping-pong (target >= '
                          f'{LOCKSTEP_PINGPONG_RATIO:g})'),
                         (bag_steps[id(truth)][0] == truth.steps + 1,
                          f'lockstep bag holds {bag_steps[id(truth)][0]} of {truth.steps + 1}')]:
            print(f'   {"met " if ok else ("MISS" if counted is not None else "miss")} {what}')
            if not ok and counted is not None:
                counted.append(f'{kind} lockstep: {what}')
        for label, result, reference, healthy_only in runs[kind]:
            checks = realtime_checks(result, reference, evaluation_period_s, bag_steps,
                                     healthy_only=healthy_only)
            # Only the health of the viewer, yaw and dt runs is a target; compensation
            # and 2 kHz are reported.
            reported = 'compensation' in label or '0.5 ms' in label
            print_run(f'{kind} {label}', result, checks, None if reported else counted)
    for failure in failed:
        print(f'   MISS {failure}')
        if failure.startswith(kinds[0] + ' '):
            misses.append(failure)
    print('\nconstant force age, offline (no noise; the same detector as the monitor):')
    for line in offline_latency(args.seconds):
        print(line)
    print(f'\n{len(misses)} target(s) missed' + (': ' + '; '.join(misses) if misses else ''))
    return 1 if misses else 0


if __name__ == '__main__':
    sys.exit(main())
