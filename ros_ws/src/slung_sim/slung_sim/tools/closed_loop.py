"""``slung-closed-loop``: the main job. Case 4 in lockstep, as a real ROS 2 graph.

    ros2 run slung_sim slung-closed-loop [--case 4] [--preset conex_42in]
                                         [--duration-s 50] [--no-record]
                                         [--mode lockstep|realtime]
                                         [--overrun-policy warn|pause|stop]
                                         [--latency-compensation]
                                         [--live [PORT] [--wait-for-viewer]]
                                         [--yaw free [--sling-yaw-stiffness K]
                                          [--initial-yaw-deg D] [--airload-map CSV]]

It builds the case's configuration from the preset with ``physics.cases.case_config``
(Case 4: the preset's walls plus the wall-derivative yaw force at the preset's gain),
(with ``--yaw free``: the same case with the box free to yaw in place of its yaw
stand-in, and a second monitor watching the yaw), writes it as a ROS 2 parameter file
into the run's directory ``./out/closed_loop_<time>/``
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
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_sim.ros_common.processes import ExecutableNotFound, find_executable, stop_process
from slung_sim.tools.closed_loop_summary import (
    RunReport,
    alert_estimates,
    plot_report,
    print_summary,
    stamp_seconds,
    state_name,
)

#: Domain ids used when the user has not set ROS_DOMAIN_ID (the test harness' range).
PRIVATE_DOMAIN_IDS = range(101, 232)
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / 'slung-lab-domain-locks'

PACKAGE = 'slung_sim'
#: Set by Ctrl-C or SIGTERM: every wait of the graph ends with KeyboardInterrupt.
TERMINATION = threading.Event()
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

    def start(self, executable: str, ros_args: list[str], name: str = '') -> NodeProcess:
        """Start ``executable`` with ``ros_args``; ``name`` (default: the executable)
        names its log and its lines."""
        path = executable_path(PACKAGE, executable)
        name = name or executable
        log_path = self.run_dir / 'logs' / f'{name}.log'
        log_path.parent.mkdir(parents=True, exist_ok=True)
        argv = [str(path), '--ros-args', *ros_args]
        with open(log_path, 'wb') as log:
            popen = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        process = NodeProcess(name, popen, log_path)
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
            # A Ctrl-C or SIGTERM whose KeyboardInterrupt was raised (and lost) inside
            # rclpy's executor still ends the wait here (once seen under load in CI).
            if TERMINATION.is_set():
                raise KeyboardInterrupt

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


def case_parameter_file(args: argparse.Namespace, run_dir: Path) -> tuple[Path, object, object]:
    """Write the case's configuration (and yaw) as one ROS 2 parameter file, which the
    simulator and wall_aero both read; return it, the config and the YawConfig.

    With ``--yaw free`` the yaw is the physics the stand-ins of Cases 3 and 4 stand in
    for, so ``forcing`` is none, and walls are the exact image series (the paper's face
    formula has no yaw).
    """
    from slung_sim.physics import presets
    from slung_sim.physics.cases import CASE_TITLES, case_config
    from slung_sim.physics.yaw_dynamics import YawConfig
    from slung_sim.physics.yaw_parameters import yaw_config_from_parameters, yaw_parameters
    base = presets.load_preset(args.preset)
    if args.duration_s is not None:
        base = base.replace(duration_s=float(args.duration_s))
    # Case 4 keeps the preset's gain (the matched one the presets store).
    config = case_config(args.case, base,
                         gain_s=base.forcing_gain_s if args.case == 4 else None)
    yaw = YawConfig(locked=True)
    map_file = ''
    if args.yaw == 'free':
        config = config.replace(forcing='none', wall_model=config.wall_model if config.wall_model
                                in ('none', 'section') else 'images')
        map_file = str(Path(args.airload_map).resolve()) if args.airload_map else ''
        yaw = yaw_config_from_parameters({
            'yaw_mode': 'free', 'sling_yaw_stiffness_n_m_per_rad': args.sling_yaw_stiffness,
            'yaw_damping_n_m_s_per_rad': args.yaw_damping,
            'initial_yaw_rad': math.radians(args.initial_yaw_deg),
            'airload_map_file': map_file})
    path = run_dir / f'case{args.case}.yaml'
    title = f'Case {args.case} ({CASE_TITLES[args.case]})' + (
        ' with free yaw in place of its stand-in' if not yaw.locked else '')
    path.write_text(presets.format_parameter_file(
        {**config.to_parameters(), **yaw_parameters(yaw, map_file)},
        header=f'{title} on preset {args.preset}, written by slung-closed-loop'))
    return path, config, yaw


def run(args: argparse.Namespace, say: Callable[[str], None]) -> RunReport:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import SetBool

    from slung_interfaces.msg import DivergenceStatus
    from slung_sim.ros_common import qos
    from slung_sim.ros_common.conversions import diagnostic_values

    stamp = time.strftime('%Y%m%d-%H%M%S')
    run_dir = Path(args.out_dir).resolve() / f'closed_loop_{stamp}'
    run_dir.mkdir(parents=True, exist_ok=False)
    params_file, config, yaw = case_parameter_file(args, run_dir)
    yaw_text = ('yaw locked' if yaw.locked else
                f'yaw free (start {args.initial_yaw_deg:g} deg, sling '
                f'{yaw.sling_yaw_stiffness_n_m_per_rad:g} N m/rad'
                + (f', airload map {args.airload_map}' if args.airload_map else
                   ', potential flow') + ')')
    say(f'Case {args.case} on {args.preset}: wall_model={config.wall_model}, '
        f'forcing={config.forcing} (gain {config.forcing_gain_s:.6g} s), {yaw_text}, start '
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
            yaw = message.watched_angle == DivergenceStatus.WATCHED_YAW
            previous = report.yaw_last_status if yaw else report.last_status
            if yaw:
                report.yaw_last_status = message
            else:
                report.last_status = message
            alerting = message.state >= DivergenceStatus.STATE_GROWING
            if alerting and (previous is None or previous.state != message.state):
                (report.yaw_alerts if yaw else report.alerts).append(message)
                say(f'{"YAW " if yaw else ""}ALERT t={stamp_seconds(message.header.stamp):.3f}'
                    f' s (sim time): {state_name(message.state)} '
                    f'(trigger {"amplitude" if message.trigger == 1 else "growth rate"}): '
                    + alert_estimates(message))

        def on_diagnostics(array) -> None:
            for status in array.status:
                if status.name.startswith('simulator'):
                    report.simulator = diagnostic_values(status)
                elif status.name.startswith('recorder'):
                    report.recorder = diagnostic_values(status)

        node.create_subscription(DivergenceStatus, qos.DIVERGENCE_TOPIC, on_status,
                                 qos.STATUS_QOS)
        if not yaw.locked:
            node.create_subscription(DivergenceStatus, qos.YAW_DIVERGENCE_TOPIC, on_status,
                                     qos.STATUS_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics,
                                 qos.STATUS_QOS)
        # The recorder's count of what it wrote (on its own topic: it records /diagnostics).
        node.create_subscription(DiagnosticArray, '/recorder/diagnostics', on_diagnostics,
                                 qos.STATUS_QOS)

        common = ['--params-file', str(params_file)]
        graph.start('wall_aero', common)
        graph.start('monitor', [])
        if not yaw.locked:
            # A second monitor on the same states, judging the yaw.
            graph.start('monitor', ['-r', '__node:=yaw_monitor', '-p', 'watched_angle:=yaw'],
                        name='yaw_monitor')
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
        if args.live is not None and args.wait_for_viewer:
            # After the simulator is up (not stepping): its topic is advertised by then.
            say('waiting for a viewer to subscribe before the run starts (Ctrl-C to give up)')
            graph.spin_until(lambda: 'a viewer subscribed to' in live_view.tail(200),
                             args.run_timeout_s, 'a viewer to connect to the live view')

        # Everything listens before the first state: the monitor and the bag see the
        # whole run.
        # wall_aero, monitor(, yaw monitor)(, recorder)
        listeners = 2 + (0 if yaw.locked else 1) + (1 if record else 0)

        def graph_readers() -> tuple[int, int]:
            """(the graph's LoadState readers, those of them that are a live view's: a
            viewer that subscribed before the simulator's thinned copy existed)."""
            infos = node.get_subscriptions_info_by_topic(qos.LOAD_STATE_TOPIC)
            return len(infos), sum(info.node_name.startswith('live_view') for info in infos)

        graph.spin_until(lambda: graph_readers()[0] - graph_readers()[1] >= listeners,
                         args.ready_timeout_s,
                         f'{listeners} subscribers on {qos.LOAD_STATE_TOPIC}')
        # Matched from the simulator's side (the graph can list a subscriber before
        # the simulator's publisher has matched it, and its first states would be lost);
        # a live view's reader counts there too, so it is waited for as well.
        graph.spin_until(lambda: report.simulator.get('run_state') == 'ready'
                         and int(report.simulator.get('load_state_subscribers', 0))
                         >= listeners + graph_readers()[1], args.ready_timeout_s,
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
            statuses = [report.last_status] + ([] if yaw.locked else [report.yaw_last_status])
            return min(stamp_seconds(status.header.stamp) if status is not None else -1.0
                       for status in statuses)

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
    parser.add_argument('--wait-for-viewer', action='store_true',
                        help='with --live: start the run only once a viewer subscribes, so '
                             'it sees the run from its first state')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                        help='lockstep (exact; as fast as the processes allow) or realtime '
                             '(a 1/dt wall-clock loop holding the newest force)')
    parser.add_argument('--overrun-policy', choices=('warn', 'pause', 'stop'),
                        default='warn',
                        help='realtime: what an overrun does (default warn: go on, marked)')
    parser.add_argument('--latency-compensation', action='store_true',
                        help='realtime: correct the held force with dF/dy for the state '
                             'it came from')
    parser.add_argument('--yaw', choices=('locked', 'free'), default='locked',
                        help='free: the box yaws about the sling (potential flow, or '
                             '--airload-map), in place of the case\'s yaw stand-in; '
                             'default locked (the paper\'s cases)')
    parser.add_argument('--sling-yaw-stiffness', type=float, default=0.0,
                        metavar='N_M_PER_RAD',
                        help='--yaw free: the sling\'s yaw spring (default 0: a swivel)')
    parser.add_argument('--yaw-damping', type=float, default=0.0, metavar='N_M_S_PER_RAD',
                        help='--yaw free: a linear yaw damper (default 0)')
    parser.add_argument('--initial-yaw-deg', type=float, default=5.0,
                        help='--yaw free: the yaw at t = 0 [deg] (default 5: psi = 0 '
                             'exactly is an equilibrium)')
    parser.add_argument('--airload-map', default=None, metavar='CSV',
                        help='--yaw free: a quasi-steady airload map (docs/physics.md)')
    parser.add_argument('--ready-timeout-s', type=float, default=30.0,
                        help='longest wait for a node to be ready [s] (default 30)')
    parser.add_argument('--run-timeout-s', type=float, default=600.0,
                        help='longest wait for the run to end [s] (default 600)')
    return parser


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.wait_for_viewer and args.live is None:
        parser.error('--wait-for-viewer needs --live')
    if args.yaw == 'locked':
        given = [flag for flag, value, default in (
            ('--sling-yaw-stiffness', args.sling_yaw_stiffness, 0.0),
            ('--yaw-damping', args.yaw_damping, 0.0),
            ('--initial-yaw-deg', args.initial_yaw_deg, 5.0),
            ('--airload-map', args.airload_map, None)) if value != default]
        if given:
            parser.error(f'{", ".join(given)} need --yaw free (the yaw is locked by default)')

    def say(line: str) -> None:
        print(f'[slung-closed-loop] {line}', flush=True)

    def on_terminate(signum: int, frame: object) -> None:
        TERMINATION.set()
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_terminate)
    signal.signal(signal.SIGINT, on_terminate)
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
