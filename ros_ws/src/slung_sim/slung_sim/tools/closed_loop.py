"""``slung-closed-loop``: the main job. Case 4 in lockstep, as a real ROS 2 graph.

    ros2 run slung_sim slung-closed-loop [--case 4] [--preset conex_42in]
                                         [--duration-s 50] [--no-record]
                                         [--mode lockstep|realtime]
                                         [--overrun-policy warn|pause|stop]
                                         [--latency-compensation]
                                         [--live [PORT]]

It builds the case's configuration from the preset with ``physics.cases.case_config``
(Case 4: the preset's walls plus the wall-derivative yaw force at the preset's gain),
writes it as a ROS 2 parameter file into the run's directory ``./out/closed_loop_<time>/``
and starts, each as a separate process found the way ``ros2 run`` finds it
(``<prefix of the package>/lib/slung_sim/<exe>`` from the ament index):

- ``wall_aero`` and ``simulator`` (lockstep by default, ``--mode realtime`` for the
  1/dt wall-clock loop; not started until everything listens),
  both with ``--params-file <the case file>``;
- ``monitor`` on /slung/load_state;
- ``recorder`` into ``<run>/bag`` (unless ``--no-record``);
- ``live_view`` with ``--live [PORT]``: the Foxglove WebSocket bridge, whose address
  (and layout file) it prints.

It waits for each to be ready (with timeouts), starts the run through the simulator's
``~/pause`` service, prints the monitor's alert when it fires and a summary at the
end (frequency, growth rate, time of the alert, the loop's health: force age, tick
rate, overruns, wall time against simulated time; the bag), then stops every process
(SIGINT, then SIGKILL of its process group) and exits 0.
Ctrl-C or SIGTERM tear everything down too (status 130). A node that dies or a wait
that runs out is one ``error:`` line and status 2, after the tail of that node's log.
With a bag, ``<run>/run.png`` shows the swing angle with the monitor's envelope, the
wall force and the verdict over time, each alert marked (``--no-plot``: none).

ROS_DOMAIN_ID: the user's if set; otherwise a free one from 101-231, held with a lock
file (the same lock directory as the test harness', so they never share a domain).
"""
from __future__ import annotations

import argparse
import fcntl
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_sim.ros_common.processes import ExecutableNotFound, find_executable, stop_process

#: Domain ids used when the user has not set ROS_DOMAIN_ID (the test harness' range).
PRIVATE_DOMAIN_IDS = range(101, 232)
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / 'slung-lab-domain-locks'

PACKAGE = 'slung_sim'
_SIMULATOR_STOP_STATES = ('finished', 'wall_contact', 'blew_up', 'overrun')


class ClosedLoopError(SlungSimError):
    """The graph could not be brought up or did not finish (reported by ``run_cli``
    as one ``error:`` line, exit status 2); ``details`` (a node's log tail) is printed
    before it."""

    def __init__(self, message: str, details: str = '') -> None:
        super().__init__(message)
        self.details = details


def executable_path(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>``, as ``ros2 run`` resolves it.

    Raises
    ------
    ClosedLoopError
        If the package is not in the ament index or has no such executable.
    """
    try:
        return find_executable(package, executable)
    except ExecutableNotFound as exc:
        raise ClosedLoopError(str(exc)) from None


class DomainLease:
    """A ROS_DOMAIN_ID held exclusively (a lock file) until released."""

    def __init__(self) -> None:
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        start = os.getpid() % len(PRIVATE_DOMAIN_IDS)
        for k in range(len(PRIVATE_DOMAIN_IDS)):
            domain_id = PRIVATE_DOMAIN_IDS[(start + k) % len(PRIVATE_DOMAIN_IDS)]
            # Held open until release(): the lock lives as long as the handle.
            handle = open(DOMAIN_LOCK_DIR / f'{domain_id}.lock', 'w')  # noqa: SIM115
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            self.domain_id = domain_id
            self._handle: IO[str] | None = handle
            return
        raise ClosedLoopError(f'every ROS domain id in {PRIVATE_DOMAIN_IDS} is in use; '
                              f'set ROS_DOMAIN_ID')

    def release(self) -> None:
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None


@dataclass
class NodeProcess:
    """One started node: its process and its log file."""

    name: str
    popen: subprocess.Popen
    log_path: Path

    def running(self) -> bool:
        return self.popen.poll() is None

    def tail(self, lines: int = 20) -> str:
        text = self.log_path.read_text(errors='replace') if self.log_path.exists() else ''
        return '\n'.join(text.splitlines()[-lines:])

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """SIGINT, wait, then SIGKILL the process group; the exit code (None if killed)."""
        return stop_process(self.popen, signal.SIGINT, timeout_s)


@dataclass
class RunReport:
    """What the main job saw."""

    alerts: list = field(default_factory=list)        # DivergenceStatus at each alert
    last_status: object = None                        # the latest DivergenceStatus
    simulator: dict = field(default_factory=dict)     # the simulator's last diagnostics
    recorder: dict = field(default_factory=dict)      # the recorder's last diagnostics
    bag_path: Path | None = None


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _state_name(state: int) -> str:
    from slung_sim.monitor.divergence import STATE_NAMES
    return STATE_NAMES.get(state, str(state))


class Graph:
    """The started processes and the tool's own rclpy node, torn down together."""

    def __init__(self, run_dir: Path, env: dict[str, str]) -> None:
        self.run_dir = run_dir
        self.env = env
        self.processes: list[NodeProcess] = []
        self.on_start: Callable[[NodeProcess], None] | None = None
        self.context = None
        self.node = None
        self.executor = None

    def start(self, executable: str, ros_args: list[str]) -> NodeProcess:
        path = executable_path(PACKAGE, executable)
        log_path = self.run_dir / 'logs' / f'{executable}.log'
        log_path.parent.mkdir(parents=True, exist_ok=True)
        argv = [str(path), '--ros-args', *ros_args]
        with open(log_path, 'wb') as log:
            popen = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        process = NodeProcess(executable, popen, log_path)
        self.processes.append(process)
        if self.on_start is not None:
            self.on_start(process)
        return process

    def open_node(self, domain_id: int):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        self.context = Context()
        # Python's own SIGINT (KeyboardInterrupt) tears the graph down.
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('closed_loop', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self.node

    def spin_until(self, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            for process in self.processes:
                if not process.running():
                    raise ClosedLoopError(
                        f'{process.name} exited with {process.popen.returncode} while '
                        f'waiting for {what} (its log: {process.log_path})',
                        details=f'the end of the log of {process.name}:\n{process.tail()}')
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise ClosedLoopError(f'timed out after {timeout_s} s waiting for {what}')
            self.executor.spin_once(timeout_sec=min(0.05, remaining))

    def close(self) -> dict[str, int | None]:
        codes = {}
        # The recorder last, so that it sees the end of the run.
        for process in sorted(self.processes, key=lambda p: p.name == 'recorder'):
            codes[process.name] = process.stop()
        if self.node is not None:
            import rclpy
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
        return codes


def recorder_available() -> bool:
    """Whether the bag engineer's ``recorder`` executable is installed."""
    try:
        executable_path(PACKAGE, 'recorder')
    except ClosedLoopError:
        return False
    import importlib.util
    return importlib.util.find_spec('slung_sim.nodes.recorder_node') is not None


def case_parameter_file(case: int, preset: str, duration_s: float | None,
                        run_dir: Path) -> tuple[Path, object]:
    """Write the case's configuration as a ROS 2 parameter file; return it and the config."""
    from slung_sim.physics import presets
    from slung_sim.physics.cases import CASE_TITLES, case_config
    base = presets.load_preset(preset)
    if duration_s is not None:
        base = base.replace(duration_s=float(duration_s))
    # Case 4 keeps the preset's gain (the matched one the presets store).
    config = case_config(case, base, gain_s=base.forcing_gain_s if case == 4 else None)
    path = run_dir / f'case{case}.yaml'
    path.write_text(presets.format_parameter_file(
        config.to_parameters(), header=f'Case {case} ({CASE_TITLES[case]}) on preset '
                                       f'{preset}, written by slung-closed-loop'))
    return path, config


def run(args: argparse.Namespace, say: Callable[[str], None]) -> RunReport:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import SetBool

    from slung_interfaces.msg import DivergenceStatus
    from slung_sim.ros_common import qos
    from slung_sim.ros_common.conversions import diagnostic_values

    stamp = time.strftime('%Y%m%d-%H%M%S')
    run_dir = Path(args.out_dir).resolve() / f'closed_loop_{stamp}'
    run_dir.mkdir(parents=True, exist_ok=False)
    params_file, config = case_parameter_file(args.case, args.preset, args.duration_s,
                                              run_dir)
    say(f'Case {args.case} on {args.preset}: wall_model={config.wall_model}, '
        f'forcing={config.forcing} (gain {config.forcing_gain_s:.6g} s), start '
        f'{math.degrees(config.initial_angle_rad):.3g} deg, {config.duration_s:g} s at '
        f'dt={config.dt_s:g} s, {args.mode}')
    say(f'run directory: {run_dir}')

    lease = None
    env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    if 'ROS_DOMAIN_ID' in os.environ and os.environ['ROS_DOMAIN_ID'].strip():
        domain_id = int(os.environ['ROS_DOMAIN_ID'])
    else:
        lease = DomainLease()
        domain_id = lease.domain_id
        env['ROS_DOMAIN_ID'] = str(domain_id)
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    say(f'ROS_DOMAIN_ID={domain_id}' + (' (private)' if lease else ' (yours)'))

    graph = Graph(run_dir, env)
    graph.on_start = lambda p: say(f'started {p.name} (pid {p.popen.pid}), log {p.log_path}')
    report = RunReport()
    try:
        node = graph.open_node(domain_id)
        record = args.record and recorder_available()
        if args.record and not record:
            say('recording skipped: the recorder node is not installed')

        def on_status(message) -> None:
            previous = report.last_status
            report.last_status = message
            alerting = message.state >= DivergenceStatus.STATE_GROWING
            if alerting and (previous is None or previous.state != message.state):
                report.alerts.append(message)
                say(f'ALERT t={_stamp_s(message.header.stamp):.3f} s (sim time): '
                    f'{_state_name(message.state)} '
                    f'(trigger {"amplitude" if message.trigger == 1 else "growth rate"}): '
                    f'amplitude {message.amplitude_rad:.4f} rad '
                    f'({math.degrees(message.amplitude_rad):.1f} deg), growth '
                    f'{message.growth_rate_per_s:.5f} 1/s, frequency '
                    f'{message.frequency_rad_s:.4f} rad/s, time to threshold '
                    f'{message.time_to_threshold_s:.3g} s')

        def on_diagnostics(array) -> None:
            for status in array.status:
                if status.name.startswith('simulator'):
                    report.simulator = diagnostic_values(status)
                elif status.name.startswith('recorder'):
                    report.recorder = diagnostic_values(status)

        node.create_subscription(DivergenceStatus, qos.DIVERGENCE_TOPIC, on_status,
                                 qos.STATUS_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics,
                                 qos.STATUS_QOS)
        # The recorder's count of what it wrote (on its own topic: it records /diagnostics).
        node.create_subscription(DiagnosticArray, '/recorder/diagnostics', on_diagnostics,
                                 qos.STATUS_QOS)

        common = ['--params-file', str(params_file)]
        graph.start('wall_aero', common)
        graph.start('monitor', [])
        if record:
            report.bag_path = run_dir / 'bag'
            # Not /clock: the states carry their sim time, and a /clock nobody else
            # reads is a publish per step the simulator then skips.
            graph.start('recorder', ['-p', f'output:={report.bag_path}',
                                     '-p', 'exclude_topics:=[/clock]'])
        if args.live is not None:
            live_view = graph.start('live_view', ['-p', f'port:={args.live}'])
            graph.spin_until(lambda: ' layout: ' in live_view.tail(), args.ready_timeout_s,
                             'the live view to serve')
            address, layout = re.search(r' on (ws://\S+) .* layout: (\S+)',
                                        live_view.tail()).groups()
            say(f'live view: connect Foxglove to {address} (Open connection > Foxglove '
                f'WebSocket), then import the layout {layout}')
        loop_args = ['-p', f'mode:={args.mode}', '-p', 'autostart:=false']
        if args.mode == 'realtime':
            loop_args += ['-p', f'overrun_policy:={args.overrun_policy}', '-p',
                          f'latency_compensation:={str(args.latency_compensation).lower()}']
        graph.start('simulator', [*common, *loop_args])

        # Everything listens before the first state: the monitor and the bag see the
        # whole run.
        listeners = 2 + (1 if record else 0)   # wall_aero, monitor(, recorder)
        graph.spin_until(lambda: node.count_subscribers(qos.LOAD_STATE_TOPIC) >= listeners,
                         args.ready_timeout_s,
                         f'{listeners} subscribers on {qos.LOAD_STATE_TOPIC}')
        # Matched from the simulator's side (the graph can list a subscriber before
        # the simulator's publisher has matched it, and its first states would be lost).
        graph.spin_until(lambda: report.simulator.get('run_state') == 'ready'
                         and int(report.simulator.get('load_state_subscribers', 0))
                         >= listeners, args.ready_timeout_s,
                         f'the simulator to be connected to {listeners} listeners')
        client = node.create_client(SetBool, '/simulator/pause')
        graph.spin_until(client.service_is_ready, args.ready_timeout_s,
                         'the simulator\'s pause service')
        future = client.call_async(SetBool.Request(data=False))
        graph.spin_until(future.done, args.ready_timeout_s, 'the simulator to start')
        started = time.monotonic()
        say(f'running: simulator <-> wall_aero in {args.mode}, monitor watching')
        graph.spin_until(lambda: report.simulator.get('run_state') in _SIMULATOR_STOP_STATES,
                         args.run_timeout_s, 'the run to end')
        wall_s = time.monotonic() - started
        end_s = float(report.simulator.get('time_s', 'nan'))
        # The monitor may trail the simulator (it is lossless, not real time): wait
        # while it makes progress.
        def monitor_time_s() -> float:
            status = report.last_status
            return _stamp_s(status.header.stamp) if status is not None else -1.0

        while monitor_time_s() < end_s - 0.5:
            reached_s = monitor_time_s()
            graph.spin_until(lambda reached_s=reached_s: monitor_time_s()
                             >= min(reached_s + 1.0, end_s - 0.5),
                             args.ready_timeout_s,
                             f'the monitor to get on from t={reached_s:.3f} s to the end '
                             f'of the run ({end_s:.3f} s)')
        if record:
            # The recorder is lossless, not real time: let it write the whole run first.
            states = int(report.simulator.get('step_index', 0)) + 1

            def recorded() -> int:
                return int(report.recorder.get(f'messages {qos.LOAD_STATE_TOPIC}', 0))

            while recorded() < states:
                reached = recorded()
                graph.spin_until(lambda reached=reached: recorded() >= min(reached + 1000, states),
                                 args.ready_timeout_s,
                                 f'the recorder to get on from {reached} of {states} '
                                 f'states')
        report.simulator['wall_time_s'] = f'{wall_s:.3f}'
        return report
    finally:
        codes = graph.close()
        if lease is not None:
            lease.release()
        unclean = {name: code for name, code in codes.items() if code not in (0,)}
        if unclean:
            say(f'warning: processes that did not exit cleanly: {unclean}')


def print_summary(report: RunReport, say: Callable[[str], None]) -> None:
    simulator = report.simulator
    status = report.last_status
    say('summary')
    end_time_s = float(simulator.get("time_s", "nan"))
    say(f'  run:        {simulator.get("run_state")} at t={end_time_s:.3f} s '
        f'({simulator.get("step_index")} steps; {simulator.get("stop_reason", "")}) in '
        f'{simulator.get("wall_time_s")} s wall time'
        + (f'; timeouts {simulator.get("timeouts")}, held steps {simulator.get("held_steps")}'
           if simulator.get('mode') == 'lockstep' else ''))
    if status is not None:
        say(f'  frequency:  {status.frequency_rad_s:.4f} rad/s')
        say(f'  growth:     {status.growth_rate_per_s:.5f} 1/s '
            f'({status.growth_factor_per_cycle:.4f} per cycle, damping ratio '
            f'{status.damping_ratio:.5f})')
        say(f'  amplitude:  {status.amplitude_rad:.4f} rad '
            f'({math.degrees(status.amplitude_rad):.1f} deg) at the end (threshold '
            f'{status.amplitude_threshold_rad:g} rad, '
            f'{math.degrees(status.amplitude_threshold_rad):.1f} deg)')
        say(f'  verdict:    {_state_name(status.state)}')
        if status.loop_health == status.LOOP_HEALTH_OVERRUN:
            say('              (from a loop that OVERRAN: not the model\'s physics)')
    for line in loop_health_lines(simulator):
        say(line)
    if report.alerts:
        first = report.alerts[0]
        say(f'  alert:      {_state_name(first.state)} at t={_stamp_s(first.header.stamp):.3f} s'
            + ''.join(f'; {_state_name(a.state)} at t={_stamp_s(a.header.stamp):.3f} s'
                      for a in report.alerts[1:]))
    else:
        say('  alert:      none (the monitor saw no divergence)')
    if report.bag_path is not None:
        say(f'  bag:        {report.bag_path}')


def _number(values: dict, key: str) -> float:
    try:
        return float(values.get(key, 'nan'))
    except ValueError:
        return math.nan


def loop_health_lines(simulator: dict) -> list[str]:
    """The summary's loop-health lines from the simulator's last diagnostics."""
    wall_s = _number(simulator, 'wall_time_s')
    sim_s = _number(simulator, 'time_s')
    pace = (f'{sim_s:.3f} s simulated in {wall_s:.3f} s wall time '
            f'({sim_s / wall_s:.3f}x real time)' if wall_s > 0 else 'no wall time')
    healthy = simulator.get('loop_health') == 'ok'
    if simulator.get('mode') == 'realtime':
        lines = [
            f'  loop:       realtime, {pace}',
            f'  ticks:      {simulator.get("ticks")} at {_number(simulator, "tick_rate_hz"):.2f}'
            f' Hz (asked {1.0 / _number(simulator, "dt_s"):.0f} Hz, least '
            f'{_number(simulator, "min_tick_rate_hz"):.0f} Hz); catch-up steps '
            f'{simulator.get("catch_up_steps")}',
            f'  force age:  p50 {_number(simulator, "force_age_steps_p50"):.0f}, p99 '
            f'{_number(simulator, "force_age_steps_p99"):.0f}, max '
            f'{_number(simulator, "force_age_steps_max"):.0f} steps (limit '
            f'{simulator.get("max_force_age_steps")}); forces superseded '
            f'{simulator.get("forces_superseded")}',
            f'  overruns:   {simulator.get("overruns")} (policy '
            f'{simulator.get("overrun_policy")})'
            + (f'; last: {simulator.get("last_overrun")}' if not healthy else ''),
        ]
    else:
        lines = [f'  loop:       lockstep, {pace}',
                 '  force age:  0 steps at every step (each step waits for its own force)'
                 if healthy else
                 f'  force age:  {simulator.get("held_steps")} steps held on an old force'
                 f' (timeout_policy hold): not the exact run']
    lines.append(f'  health:     {"ok" if healthy else "NOT HEALTHY: verdicts are marked"}')
    return lines


def build_parser() -> OneLineParser:
    """The argument parser of slung-closed-loop."""
    parser = OneLineParser(
        prog='slung-closed-loop',
        description='Run a case in lockstep or real time as a ROS 2 graph (simulator, wall_aero, '
                    'monitor, recorder as separate processes) and summarise it.')
    parser.add_argument('--case', type=int, default=4, choices=(1, 2, 3, 4),
                        help='the paper\'s case (default 4: walls + the wall-derivative '
                             'yaw force)')
    parser.add_argument('--preset', default='conex_42in',
                        help='base preset: a name in config/ or a parameter file '
                             '(default conex_42in)')
    parser.add_argument('--duration-s', type=float, default=None,
                        help='run length [s] (default: the preset\'s)')
    parser.add_argument('--out-dir', default='out',
                        help='where the run directory is made (default ./out)')
    parser.add_argument('--no-record', dest='record', action='store_false',
                        help='do not record a bag (and so draw no plot)')
    parser.add_argument('--no-plot', dest='plot', action='store_false',
                        help='do not draw <run>/run.png from the bag')
    parser.add_argument('--live', nargs='?', type=int, const=8765, default=None,
                        metavar='PORT',
                        help='serve the run to Foxglove (live_view) on ws://127.0.0.1:PORT '
                             '(default port 8765) and print the address')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                        help='lockstep (exact; as fast as the processes allow) or realtime '
                             '(a 1/dt wall-clock loop holding the newest force)')
    parser.add_argument('--overrun-policy', choices=('warn', 'pause', 'stop'),
                        default='warn',
                        help='realtime: what an overrun does (default warn: go on, marked)')
    parser.add_argument('--latency-compensation', action='store_true',
                        help='realtime: correct the held force with dF/dy for the state '
                             'it came from')
    parser.add_argument('--ready-timeout-s', type=float, default=30.0,
                        help='longest wait for a node to be ready [s] (default 30)')
    parser.add_argument('--run-timeout-s', type=float, default=600.0,
                        help='longest wait for the run to end [s] (default 600)')
    return parser


def plot_report(report: RunReport, args: argparse.Namespace,
                say: Callable[[str], None]) -> None:
    """Draw ``<run>/run.png`` from the run's bag (``slung_sim.plots.run_plot``)."""
    if not args.plot:
        return
    if report.bag_path is None:
        say('  plot:       none (no bag recorded)')
        return
    from slung_sim.plots.run_plot import plot_run, run_series_from_bag
    title = (f'slung-closed-loop: Case {args.case} on {args.preset}, verdict '
             f'{_state_name(report.last_status.state) if report.last_status else "none"}')
    path = plot_run(run_series_from_bag(report.bag_path),
                    report.bag_path.parent / 'run.png', title)
    say(f'  plot:       {path}')


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)

    def say(line: str) -> None:
        print(f'[slung-closed-loop] {line}', flush=True)

    def on_terminate(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_terminate)
    try:
        report = run(args, say)
    except KeyboardInterrupt:
        say('interrupted: every process stopped')
        return 130
    except ClosedLoopError as exc:
        if exc.details:
            say(exc.details)
        raise
    print_summary(report, say)
    plot_report(report, args, say)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-closed-loop``: 0 done, 2 on an error (one line), 130 on
    Ctrl-C or SIGTERM (every process stopped either way)."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
