"""``slung-closed-loop``: the main job. Case 4 in lockstep, as a real ROS 2 graph.

    ros2 run slung_sim slung-closed-loop [--case 4] [--preset conex_42in]
                                         [--duration-s 50] [--no-record]
                                         [--mode lockstep|realtime]
                                         [--overrun-policy warn|pause|stop]
                                         [--latency-compensation]
                                         [--live [PORT] [--wait-for-viewer]]
                                         [--yaw free [--sling-yaw-stiffness K]
                                          [--initial-yaw-deg D] [--airload-map CSV]]
                                         [--pitch free [--drag-coefficient C_D]
                                          [--initial-pitch-deg D|trailing]]
                                         [--executor events|single] [--allow-overrun]
                                         [--realtime-priority N]
                                         [--speed-schedule A:B:N [--dwell-s D]]

It builds the case's configuration from the preset with ``physics.cases.case_config``
(Case 4: the preset's walls plus the wall-derivative yaw force at the preset's gain),
(with ``--yaw free``: the same case with the box free to yaw in place of its yaw
stand-in, and a second monitor watching the yaw; ``--pitch free``: the pitch free too,
a pitch monitor, the conical amplitude in the summary and the orbit in the plot),
writes it as a ROS 2 parameter file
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
(SIGINT, then SIGKILL of its process group).

Exit status: 0 when the run's results can be trusted; ``EXIT_UNTRUSTED`` (3) when they
cannot: the loop overran (real time) or held steps (lockstep), so the verdicts are
marked, or a node did not exit cleanly at the end (``--allow-overrun``: 0 after an
overrun, as a rehearsal wants). Ctrl-C or SIGTERM tear everything down too (status
130). A node that dies or a wait that runs out is one ``error:`` line and status 2,
after the tail of that node's log.

Every node spins the executor ``--executor`` names (default: ``SLUNG_EXECUTOR``, else
events; ``slung_sim.ros_common.executors``), passed down as ``SLUNG_EXECUTOR``; the
tool's own observer node spins the same kind.
With a bag, ``<run>/run.png`` shows the swing angle with the monitor's envelope, the
wall force and the verdict over time, each alert marked (``--no-plot``: none).

``--speed-schedule`` steps the tunnel speed on graph time (``closed_loop.speed``).

ROS_DOMAIN_ID: the user's if set; otherwise a free one from 101-231, held with a lock
file (the same lock directory as the test harness', so they never share a domain).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_sim.ros_common.domains import DomainLease
from slung_sim.ros_common.executor_choice import (
    EXECUTOR_ENVIRONMENT_VARIABLE,
    environment_executor_kind,
)
from slung_sim.run_id import RUN_ID_VARIABLE, new_run_id
from slung_sim.tools.closed_loop import speed
from slung_sim.tools.closed_loop.case import (
    add_degree_of_freedom_arguments,
    case_parameter_file,
    check_degree_of_freedom_arguments,
    degrees_of_freedom_text,
    executor_kind,
    priority,
)
from slung_sim.tools.closed_loop.graph import (
    TERMINATION,
    ClosedLoopError,
    Graph,
    recorder_available,
)
from slung_sim.tools.closed_loop.summary import (
    DivergenceMessage,
    RunReport,
    alert_estimates,
    plot_report,
    print_summary,
    stamp_seconds,
    state_name,
)
from slung_sim.tools.closed_loop.watch import (
    take_conical_verdict,
    take_pitch_verdict,
    take_status,
    wait_for_live_copies,
)

if TYPE_CHECKING:

    from slung_sim.physics.spatial.parameters import PitchConfig

_SIMULATOR_STOP_STATES = ('finished', 'wall_contact', 'blew_up', 'overrun')
#: The simulator's and wall_aero's SCHED_FIFO priority in real time (slung_sim.loop.
#: scheduling): above ordinary work, far below the kernel's own threads.
DEFAULT_REALTIME_PRIORITY: int = 20
#: Exit status of a run whose results cannot be trusted (an overrun, held steps, a node
#: that did not exit cleanly).
EXIT_UNTRUSTED: int = 3


def run(args: argparse.Namespace, say: Callable[[str], None]) -> RunReport:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import SetBool

    from slung_interfaces.msg import DivergenceStatus
    from slung_sim.ros_common import qos
    from slung_sim.ros_common.conversions import diagnostic_values
    from slung_sim.topics import (
        DIVERGENCE_TOPIC,
        LOAD_STATE_TOPIC,
        PITCH_DIVERGENCE_TOPIC,
        YAW_DIVERGENCE_TOPIC,
    )

    stamp = time.strftime('%Y%m%d-%H%M%S')
    run_dir = Path(args.out_dir).resolve() / f'closed_loop_{stamp}'
    params_file, config, yaw = case_parameter_file(args, run_dir)
    pitch: PitchConfig = args.pitch_config
    say(f'Case {args.case} on {args.preset}: wall_model={config.wall_model}, '
        f'forcing={config.forcing} (gain {config.forcing_gain_s:.6g} s), '
        f'{degrees_of_freedom_text(args, yaw, pitch)}, start '
        f'{math.degrees(config.initial_angle_rad):.3g} deg, {config.duration_s:g} s at '
        f'dt={config.dt_s:g} s, {args.mode}')
    say(f'run directory: {run_dir}')

    lease = None
    report = RunReport(run_id=new_run_id())
    # Every node stamps it in its /diagnostics: a status with another is another run's.
    env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0',
               **{RUN_ID_VARIABLE: report.run_id})
    env[EXECUTOR_ENVIRONMENT_VARIABLE] = args.executor.value
    if 'ROS_DOMAIN_ID' in os.environ and os.environ['ROS_DOMAIN_ID'].strip():
        domain_id = int(os.environ['ROS_DOMAIN_ID'])
    else:
        lease = DomainLease()
        domain_id = lease.domain_id
        env['ROS_DOMAIN_ID'] = str(domain_id)
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    say(f'ROS_DOMAIN_ID={domain_id}' + (' (private)' if lease else ' (yours)'))

    graph = Graph(run_dir, env, args.executor)
    graph.on_start = lambda p: say(f'started {p.name} (pid {p.popen.pid}), log {p.log_path}')
    say(f'run id: {report.run_id}')
    try:
        node = graph.open_node(domain_id)
        # The speed topic's writer, before any node starts; the schedule is published
        # once every reader is matched (each node also starts at the first speed).
        stepper = args.schedule and speed.SpeedStepper(node, args.schedule, say)
        follow = list(speed.FOLLOW_ARGUMENTS) if stepper else []
        record = args.record and recorder_available()
        if args.record and not record:
            say('recording skipped: the recorder node is not installed')

        def on_status(message: DivergenceMessage) -> None:
            if message.watched_angle == DivergenceStatus.WATCHED_PITCH:
                take_pitch_verdict(report, message, say)
                return
            yaw = message.watched_angle == DivergenceStatus.WATCHED_YAW
            previous = report.yaw_last_status if yaw else report.last_status
            if yaw:
                report.yaw_last_status = message
            else:
                report.last_status = message
                take_conical_verdict(report, previous, message, say)
            if not yaw and message.trigger == DivergenceStatus.TRIGGER_MARGIN != (
                    previous.trigger if previous is not None else 0):
                say(f'MARGIN WARNING t={stamp_seconds(message.header.stamp):.3f} s: '
                    + speed.margin_line(message))
            alerting = message.state >= DivergenceStatus.STATE_GROWING
            if alerting and (previous is None or previous.state != message.state):
                (report.yaw_alerts if yaw else report.alerts).append(message)
                say(f'{"YAW " if yaw else ""}ALERT t={stamp_seconds(message.header.stamp):.3f}'
                    f' s (sim time): {state_name(message.state)} '
                    f'(trigger {"amplitude" if message.trigger == 1 else "growth rate"}): '
                    + alert_estimates(message))

        def on_diagnostics(array: DiagnosticArray) -> None:
            for status in array.status:
                take_status(report, status.name, diagnostic_values(status), graph.may_exit,
                            say)

        node.create_subscription(DivergenceStatus, DIVERGENCE_TOPIC, on_status,
                                 qos.STATUS_QOS)
        if not yaw.locked:
            node.create_subscription(DivergenceStatus, YAW_DIVERGENCE_TOPIC, on_status,
                                     qos.STATUS_QOS)
        if not pitch.locked:
            node.create_subscription(DivergenceStatus, PITCH_DIVERGENCE_TOPIC, on_status,
                                     qos.STATUS_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics,
                                 qos.STATUS_QOS)
        # The recorder's count of what it wrote (on its own topic: it records /diagnostics).
        node.create_subscription(DiagnosticArray, '/recorder/diagnostics', on_diagnostics,
                                 qos.STATUS_QOS)

        common = ['--params-file', str(params_file)]
        # The loop's two processes ahead of ordinary work, in real time only (lockstep
        # has no deadline).
        priority = (['-p', f'realtime_priority:={args.realtime_priority}']
                    if args.mode == 'realtime' else [])
        graph.start('wall_aero', [*common, *priority, *follow])
        graph.start('monitor', [])
        if not yaw.locked:
            # A second monitor on the same states, judging the yaw.
            graph.start('monitor', ['-r', '__node:=yaw_monitor', '-p', 'watched_angle:=yaw'],
                        name='yaw_monitor')
        if not pitch.locked:
            # A third, judging the pitch about its trailing angle.
            graph.start('monitor', ['-r', '__node:=pitch_monitor', '-p',
                                    'watched_angle:=pitch'], name='pitch_monitor')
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
            served = re.search(r' on (ws://\S+) .* layout: (\S+)', live_view.tail())
            if served is None:   # its log says ' layout: ' without the address before it
                raise ClosedLoopError(f'the live view logged no address (its log: '
                                      f'{live_view.log_path})',
                                      details=f'the end of the log of live_view:\n'
                                              f'{live_view.tail()}')
            address, layout = served.groups()
            say(f'live view: connect Foxglove to {address} (Open connection > Foxglove '
                f'WebSocket), then import the layout {layout}')

        loop_args = ['-p', f'mode:={args.mode}', '-p', 'autostart:=false', *priority]
        if args.mode == 'realtime':
            loop_args += ['-p', f'overrun_policy:={args.overrun_policy}', '-p',
                          f'latency_compensation:={str(args.latency_compensation).lower()}']
        graph.start('simulator', [*common, *loop_args, *follow])
        if args.live is not None and args.wait_for_viewer:
            # After the simulator is up (not stepping): its topic is advertised by then.
            say('waiting for a viewer to subscribe before the run starts (Ctrl-C to give up)')
            graph.spin_until(lambda: 'a viewer subscribed to' in live_view.tail(200),
                             args.run_timeout_s, 'a viewer to connect to the live view')
            wait_for_live_copies(graph, live_view, report, args.ready_timeout_s)

        # Everything listens before the first state: the monitor and the bag see the
        # whole run.
        # wall_aero, monitor(, yaw monitor)(, pitch monitor)(, recorder)
        listeners = 2 + (0 if yaw.locked else 1) + (0 if pitch.locked else 1) \
            + (1 if record else 0)

        def graph_readers() -> tuple[int, int]:
            """(the graph's LoadState readers, those of them that are a live view's: a
            viewer that subscribed before the simulator's thinned copy existed)."""
            infos = node.get_subscriptions_info_by_topic(LOAD_STATE_TOPIC)
            return len(infos), sum(info.node_name.startswith('live_view') for info in infos)

        graph.spin_until(lambda: graph_readers()[0] - graph_readers()[1] >= listeners,
                         args.ready_timeout_s,
                         f'{listeners} subscribers on {LOAD_STATE_TOPIC}')
        # Matched from the simulator's side (the graph can list a subscriber before
        # the simulator's publisher has matched it, and its first states would be lost);
        # a live view's reader counts there too, so it is waited for as well.
        graph.spin_until(lambda: report.simulator.get('run_state') == 'ready'
                         and int(report.simulator.get('load_state_subscribers', 0))
                         >= listeners + graph_readers()[1], args.ready_timeout_s,
                         f'the simulator to be connected to {listeners} listeners')
        if stepper:   # every listener of the graph's states also has the whole schedule
            speed.publish_to_speed_readers(graph, stepper, listeners + 1,
                                           args.ready_timeout_s)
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
            statuses = [report.last_status] + ([] if yaw.locked else [report.yaw_last_status]) \
                + ([] if pitch.locked else [report.pitch_last_status])
            return min(stamp_seconds(status.header.stamp) if status is not None else -1.0
                       for status in statuses)

        while monitor_time_s() < end_s - 0.5:
            reached_s = monitor_time_s()

            def monitor_on(reached_s: float = reached_s) -> bool:
                return monitor_time_s() >= min(reached_s + 1.0, end_s - 0.5)

            graph.spin_until(monitor_on, args.ready_timeout_s,
                             f'the monitor to get on from t={reached_s:.3f} s to the end '
                             f'of the run ({end_s:.3f} s)')
        if record:
            # The recorder is lossless, not real time: let it write the whole run first.
            states = int(report.simulator.get('step_index', 0)) + 1

            def recorded() -> int:
                return int(report.recorder.get(f'messages {LOAD_STATE_TOPIC}', 0))

            while recorded() < states and 'error' not in report.recorder:
                reached = recorded()

                def recorder_on(reached: int = reached) -> bool:
                    return (recorded() >= min(reached + 1000, states)
                            or 'error' in report.recorder)

                graph.spin_until(recorder_on, args.ready_timeout_s,
                                 f'the recorder to get on from {reached} of {states} '
                                 f'states')
        if stepper:
            speed.wait_for_last_dwell(graph, report, args.schedule, say)
        report.simulator['wall_time_s'] = f'{wall_s:.3f}'
        return report
    finally:
        codes = graph.close()
        if lease is not None:
            lease.release()
        report.unclean_exits = {name: code for name, code in codes.items() if code != 0}
        if report.unclean_exits:
            say(f'warning: processes that did not exit cleanly: {report.unclean_exits}')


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
    parser.add_argument('--wall-model', default=None,
                        help='the walls instead of the case\'s (none, paper, images, '
                             'images-N, section, closed: the 3-D box between side walls, '
                             'floor and ceiling)')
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
    parser.add_argument('--realtime-priority', type=priority, default=DEFAULT_REALTIME_PRIORITY,
                        metavar='N',
                        help=f'realtime: run the simulator and wall_aero on SCHED_FIFO at '
                             f'this priority, ahead of other work on the machine (needs '
                             f'CAP_SYS_NICE, else a warning); 0 = the ordinary scheduler '
                             f'(default {DEFAULT_REALTIME_PRIORITY})')
    parser.add_argument('--latency-compensation', action='store_true',
                        help='realtime: correct the held force with dF/dy for the state '
                             'it came from')
    add_degree_of_freedom_arguments(parser)
    parser.add_argument('--executor', type=executor_kind, default=None,
                        metavar='events|single',
                        help='the rclpy executor every node spins (default: $SLUNG_EXECUTOR, '
                             'else events; single is the SingleThreadedExecutor fallback)')
    parser.add_argument('--allow-overrun', action='store_true',
                        help=f'exit 0 after a loop overrun too (default: status '
                             f'{EXIT_UNTRUSTED}, the results cannot be trusted)')
    parser.add_argument('--ready-timeout-s', type=float, default=30.0,
                        help='longest wait for a node to be ready [s] (default 30)')
    parser.add_argument('--run-timeout-s', type=float, default=600.0,
                        help='longest wait for the run to end [s] (default 600)')
    speed.add_speed_arguments(parser)
    return parser


def trust_problems(report: RunReport, allow_overrun: bool) -> list[str]:
    """Why the run's results cannot be trusted (empty: they can)."""
    problems = []
    if report.simulator.get('loop_health') != 'ok' and not allow_overrun:
        problems.append('the loop overran (its verdicts are marked)'
                        if report.simulator.get('mode') == 'realtime' else
                        'the loop held steps (not the exact run)')
    if report.unclean_exits:
        problems.append(f'processes did not exit cleanly: {report.unclean_exits}')
    return problems


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.executor is None:
        args.executor = environment_executor_kind()
    args.schedule = speed.checked_schedule(args)
    if args.wait_for_viewer and args.live is None:
        parser.error('--wait-for-viewer needs --live')
    check_degree_of_freedom_arguments(parser, args)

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
    if args.schedule and report.last_status is not None:
        say(f'margin trend (monitor): {speed.margin_line(report.last_status)}')
    plot_report(report, args, say)
    problems = trust_problems(report, args.allow_overrun)
    if problems:
        say(f'exit status {EXIT_UNTRUSTED}: the results cannot be trusted: '
            + '; '.join(problems))
        return EXIT_UNTRUSTED
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-closed-loop``: 0 done and trustworthy, 3 when the results
    cannot be trusted (an overrun without --allow-overrun, held steps, a node that did
    not exit cleanly), 2 on an error (one line), 130 on Ctrl-C or SIGTERM (every process
    stopped either way)."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
