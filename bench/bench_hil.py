#!/usr/bin/env python3
"""The whole graph in real time at 1 kHz against lockstep truth, side by side in one run.

    source env.sh && python bench/run_all.py hil
    python bench/bench_hil.py [--seconds 30] [--pingpong-steps 5000] [--rounds 2]
                              [--no-viewer] [--viewer-rounds 1]

Every measurement runs the main job, ``slung-closed-loop`` (simulator, wall_aero,
monitor and recorder as separate processes, each on a private ROS_DOMAIN_ID), on
Case 4 of the 42-inch preset at dt = 1 ms:

1. **lockstep truth**: ``--duration-s S``; its verdict, alert time and growth rate are
   the reference, its steps per second the main job's lockstep speed;
2. **raw ping-pong**: two bare rclpy processes (``bench_lockstep``), measured in the
   same run; target: the main job in lockstep at least 0.75 of it;
3. **real time**: ``--mode realtime`` for S seconds, then again with
   ``--latency-compensation``. Targets: real tick rate >= 0.95 kHz with no catch-up
   step, force age p99 <= 2 steps, growth rate within 5% of lockstep, the same verdict
   with the alert time within one evaluation period, every step in the bag. Between
   the two, the plain real-time run again with ``--live`` and a Foxglove viewer that
   reads every channel (``liveview_viewer.py --mode read``; ``--no-viewer`` leaves it
   out; ``--viewer-rounds N``: N alternated pairs): tick rate, catch-up steps and
   force age p99 printed beside the run without; target: each viewer joined before its
   run and the median tick rate ratio with / without is at least 0.95 (issue 13);
4. **latency offline**: ``slung_sim.loop.latency.delayed_force_run`` with a constant
   force age of 0, 1, 2, 5 and 20 steps, compensation off and on, through the offline
   detector: what a given age does to the verdict and the growth rate, without noise.

Each node's CPU time per step (user + system, from /proc while it runs) is printed for
the real-time and lockstep runs. Exit status 0 when every target is met, 1 otherwise;
misses are listed with their figures.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lockstep import REPO_ROOT, _Domain, measure_pingpong

sys.path.insert(0, str(REPO_ROOT / 'tools'))

_CLK_TCK = os.sysconf('SC_CLK_TCK')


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
        if process.returncode != 0:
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


#: Least tick rate with a viewer connected, as a share of the one without (issue 13).
VIEWER_TICK_RATIO = 0.95


def viewer_checks(pairs: list[tuple[JobResult, JobResult]]) -> list[tuple[bool, str]]:
    """The viewer-connected runs against those without, pair by pair: each viewer joined
    before its run and read states, and the median ratio of tick rates is at least
    ``VIEWER_TICK_RATIO``."""
    checks = []
    ratios = []
    for alone, viewed in pairs:
        read = re.search(r"'/slung/load_state': (\d+)", viewed.viewer_output)
        checks += [(viewed.viewer_lead_s > 0.0,
                    f'the viewer subscribed {viewed.viewer_lead_s:.2f} s before the run'),
                   (read is not None and int(read.group(1)) > 0,
                    f'the viewer read {read.group(1) if read else 0} of '
                    f'{viewed.steps + 1} states')]
        ratios.append(realtime_figures(viewed)[0] / realtime_figures(alone)[0])
    ratio = statistics.median(ratios)
    checks.append((ratio >= VIEWER_TICK_RATIO,
                   f'tick rate with the viewer {ratio:.3f} of without (median of '
                   f'{", ".join(f"{r:.3f}" for r in ratios)}; target >= '
                   f'{VIEWER_TICK_RATIO:g})'))
    return checks


def print_side_by_side(alone: JobResult, viewed: JobResult) -> None:
    """Real time without and with a viewer, one column each."""
    rows = [('tick rate [Hz]', *(f'{realtime_figures(r)[0]:.1f}' for r in (alone, viewed))),
            ('catch-up steps', *(str(realtime_figures(r)[1]) for r in (alone, viewed))),
            ('force age p99 [steps]', *(f'{realtime_figures(r)[2]:.0f}'
                                        for r in (alone, viewed))),
            ('verdict, alert [s]', *(f'{r.verdict} {r.alert_s:.3f}' for r in (alone, viewed)))]
    for result in (alone, viewed):
        steps = max(result.steps, 1)
        result_cpu = {name: seconds / steps * 1e6 for name, seconds in result.run_cpu_s.items()}
        rows.append(('CPU per step [us]', ', '.join(f'{name} {us:.0f}' for name, us
                                                    in sorted(result_cpu.items()))))
    print('\nreal time without and with a viewer reading every channel:')
    for label, *values in rows[:4]:
        print(f'   {label:24s} {values[0]:>18s}   {values[1]:>18s}')
    print(f'   CPU per step without: {rows[4][1]}')
    print(f'   CPU per step with:    {rows[5][1]}')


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=30.0,
                        help='simulated seconds of each main-job run (default 30)')
    parser.add_argument('--pingpong-steps', type=int, default=5000)
    parser.add_argument('--rounds', type=int, default=2,
                        help='alternated ping-pong / lockstep rounds (default 2)')
    parser.add_argument('--no-viewer', dest='viewer', action='store_false',
                        help='leave out the real-time runs with a Foxglove viewer connected')
    parser.add_argument('--viewer-rounds', type=int, default=1,
                        help='alternated real-time pairs without / with a viewer (default 1)')
    args = parser.parse_args(argv)
    from slung_sim.monitor.divergence import DetectorConfig
    evaluation_period_s = DetectorConfig().evaluation_period_s
    misses: list[str] = []
    failures: list[str] = []     # main jobs with a viewer that failed (and were rerun)
    print(f'load average at start: {os.getloadavg()[0]:.2f} (2 cores)', flush=True)
    timeout_s = 20.0 * args.seconds + 120.0
    with tempfile.TemporaryDirectory(prefix='bench-hil-') as tmp:
        work = Path(tmp)
        pingpong: list[float] = []
        lockstep: list[JobResult] = []
        for round_index in range(args.rounds):
            round_dir = work / f'round{round_index}'
            round_dir.mkdir()
            pingpong.append(measure_pingpong(args.pingpong_steps, round_dir))
            lockstep.append(run_job(['--duration-s', str(args.seconds)], round_dir,
                                    timeout_s))
            rate = lockstep[-1].steps / lockstep[-1].wall_s
            print(f'round {round_index + 1}: ping-pong {pingpong[-1]:.0f} round trips/s; '
                  f'main job in lockstep {rate:.0f} steps/s (ratio {rate / pingpong[-1]:.3f}'
                  f'); CPU per step: {cpu_line(lockstep[-1])}', flush=True)
        truth = lockstep[-1]
        realtime = run_job(['--duration-s', str(args.seconds), '--mode', 'realtime'], work,
                           timeout_s)
        # The same run with a Foxglove viewer reading every channel (issue 13).
        pairs: list[tuple[JobResult, JobResult]] = []
        for pair in range(args.viewer_rounds if args.viewer else 0):
            # Alternated (without, with; with, without; ...): a drift in load cancels.
            plain = ['--duration-s', str(args.seconds), '--mode', 'realtime']
            alone = realtime if pair == 0 else None
            if alone is None and pair % 2 == 0:
                alone = run_job(plain, work, timeout_s)
            viewed = run_viewed_job(plain, work, timeout_s, 'read', attempts=5,
                                    failures=failures)
            pairs.append((alone or run_job(plain, work, timeout_s), viewed))
        viewed = pairs[0][1] if pairs else None
        compensated = run_job(['--duration-s', str(args.seconds), '--mode', 'realtime',
                               '--latency-compensation'], work, timeout_s)
        bag_steps = {id(result): bag_step_count(result.bag)
                     for result in (truth, realtime, viewed) if result is not None}
        print(f'load average at end: {os.getloadavg()[0]:.2f}', flush=True)

    best_ratio = max(r.steps / r.wall_s for r in lockstep) / max(pingpong)
    print('\nmain job in lockstep against raw ping-pong (best of each): '
          f'{max(r.steps / r.wall_s for r in lockstep):.0f} steps/s against '
          f'{max(pingpong):.0f} round trips/s, ratio {best_ratio:.3f} (target >= 0.75); '
          f'{args.seconds:g} s simulated in {truth.wall_s:.1f} s')
    if best_ratio < 0.75:
        misses.append(f'lockstep main job at {best_ratio:.3f} of the ping-pong')
    print(f'\nlockstep truth: verdict {truth.verdict}, alert {truth.alert_s:.3f} s, growth '
          f'{truth.growth_per_s:.5f} 1/s; bag {bag_steps[id(truth)][0]} of {truth.steps + 1} steps')
    runs = [('real time', realtime), ('real time + viewer', viewed),
            ('real time + compensation', compensated)]
    for label, result in [(label, result) for label, result in runs if result is not None]:
        tick_rate, catch_up, p99 = realtime_figures(result)
        growth = result.growth_per_s
        growth_error = abs(growth - truth.growth_per_s) / abs(truth.growth_per_s) \
            if truth.growth_per_s else math.inf
        alert_shift = abs(result.alert_s - truth.alert_s)
        print(f'\n{label}: verdict {result.verdict}, alert {result.alert_s:.3f} s '
              f'(lockstep {truth.alert_s:.3f} s, shift {alert_shift:.3f} s, one evaluation '
              f'period {evaluation_period_s:g} s), growth {growth:.5f} 1/s '
              f'({growth_error * 100:.1f}% from lockstep)')
        for line in result.output.splitlines():
            if re.search(r'\] +(loop|ticks|force age|overruns|health):', line):
                print('   ' + line.split('] ', 1)[1])
        print(f'   CPU per step: {cpu_line(result)}')
        checks = [
            (tick_rate >= 950.0, f'tick rate {tick_rate:.1f} Hz (target >= 950)'),
            (catch_up == 0, f'{catch_up} catch-up steps (target 0)'),
            (p99 <= 2.0, f'force age p99 {p99:.0f} steps (target <= 2)'),
            (growth_error <= 0.05, f'growth {growth_error * 100:.1f}% from lockstep '
                                   f'(target <= 5%)'),
            (result.verdict == truth.verdict, f'verdict {result.verdict} against '
                                              f'{truth.verdict}'),
            (alert_shift <= evaluation_period_s or (math.isnan(result.alert_s)
                                                    and math.isnan(truth.alert_s)),
             f'alert shifted {alert_shift:.3f} s (target <= {evaluation_period_s:g} s)'),
        ]
        if id(result) in bag_steps:
            recorded = bag_steps[id(result)][0]
            checks.append((recorded == result.steps + 1,
                           f'bag holds {recorded} of {result.steps + 1} steps'))
        if result is viewed:
            checks += viewer_checks(pairs)
        for ok, what in checks:
            print(f'   {"met " if ok else "MISS"} {what}')
            if not ok:
                misses.append(f'{label}: {what}')
    for alone, with_viewer in pairs:
        print_side_by_side(alone, with_viewer)
    for failure in failures:
        print(f'   MISS a main job with a viewer failed: {failure}')
        misses.append(f'real time + viewer: a main job failed: {failure}')
    print('\nconstant force age, offline (no noise; the same detector as the monitor):')
    for line in offline_latency(args.seconds):
        print(line)
    print(f'\n{len(misses)} target(s) missed' + (': ' + '; '.join(misses) if misses else ''))
    return 1 if misses else 0


if __name__ == '__main__':
    sys.exit(main())
