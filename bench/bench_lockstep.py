#!/usr/bin/env python3
"""Lockstep steps per second against the raw rclpy ping-pong rate, side by side, on
each executor.

    source env.sh && python bench/bench_lockstep.py [--steps 5000] [--rounds 7]
                                                    [--executors events,single]

Two measurements per executor (``slung_sim.ros_common.executors``: events, the default,
and single, the fallback), alternated ``--rounds`` times in one run on one machine,
each on a private ROS_DOMAIN_ID:

1. **raw ping-pong**: two bare rclpy processes (this file with ``--role ping`` and
   ``--role pong``) on that executor, callback-driven: ``ping`` publishes a
   LoadState, ``pong`` answers each with a WallForce copying its header, ``ping``
   publishes the next one from its callback. Same message types, topics and QoS as
   the graph (stream QoS publishers, control-loop QoS readers), no physics, no /clock.
   Round trips per second.
2. **lockstep**: the real ``simulator`` and ``wall_aero`` executables (found as
   ``ros2 run`` finds them) on that executor, in lockstep on the Case-4 configuration,
   as fast as the loop allows, with its defaults (/clock is published while it has a
   subscriber; here it has none). Steps per second, as the simulator reports it at
   the end of the run (start-up and discovery excluded, like the ping-pong's warm-up).

The ratio lockstep / ping-pong on the same executor is the figure of merit; the target
is >= 0.8, on each executor. On a
shared machine other processes slow either measurement at random (rates here vary by
a factor of two from round to round), so the verdict uses the best rate of each kind
over the rounds, the least disturbed estimate (as ``timeit`` takes the minimum); the
median of the per-round ratios is printed too. Exit status 0 when the best-of ratio
meets ``--target``, 1 otherwise.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT / 'tools'))

_FINISHED = re.compile(r'(\d+) steps in ([0-9.]+) s')
_PINGPONG = re.compile(r'round trips: (\d+) in ([0-9.]+) s')


class _Done(Exception):
    """Raised from the ping callback to leave spin() when the count is reached."""


def _role_main(role: str, count: int) -> int:
    """One side of the raw ping-pong (runs in its own process), on the executor
    ``SLUNG_EXECUTOR`` names."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from slung_interfaces.msg import LoadState, WallForce
    from slung_sim.ros_common import qos
    from slung_sim.ros_common.executor_choice import environment_executor_kind
    from slung_sim.ros_common.executors import make_executor

    rclpy.init()
    node = Node(f'bench_{role}')
    executor = make_executor(environment_executor_kind())
    executor.add_node(node)
    try:
        if role == 'pong':
            publisher = node.create_publisher(WallForce, qos.WALL_FORCE_TOPIC, qos.STREAM_QOS)

            def answer(message: LoadState) -> None:
                reply = WallForce()
                reply.header = message.header
                reply.step_index = message.step_index
                reply.lateral_force_n = message.swing_angle_rad
                publisher.publish(reply)

            node.create_subscription(LoadState, qos.LOAD_STATE_TOPIC, answer, qos.CONTROL_QOS)
            print('pong ready', flush=True)
            while True:
                # As the nodes' runner does (ros_common.executors.Spinner): a bounded
                # wait, which the events executor needs to deliver.
                executor.spin_once(timeout_sec=0.5)
        publisher = node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STREAM_QOS)
        state = {'k': 0, 'start': 0.0}
        warmup = 200

        def send(k: int) -> None:
            message = LoadState()
            message.step_index = k
            message.header.stamp.sec = k // 1000
            message.header.stamp.nanosec = (k % 1000) * 1_000_000
            message.swing_angle_rad = 0.1
            publisher.publish(message)

        def on_reply(reply) -> None:
            if reply.step_index != state['k']:
                return
            state['k'] += 1
            if state['k'] == warmup:
                state['start'] = time.perf_counter()
            if state['k'] >= warmup + count:
                elapsed = time.perf_counter() - state['start']
                print(f'round trips: {count} in {elapsed:.6f} s', flush=True)
                raise _Done
            send(state['k'])

        subscription = node.create_subscription(WallForce, qos.WALL_FORCE_TOPIC, on_reply,
                                                qos.CONTROL_QOS)
        while publisher.get_subscription_count() == 0 \
                or subscription.get_publisher_count() == 0:
            executor.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        send(0)
        # The first message may be lost while discovery settles: re-send it until the
        # loop is going, then spin as the nodes do.
        while state['k'] == 0:
            executor.spin_once(timeout_sec=0.5)
            if state['k'] == 0:
                send(0)
        while True:
            executor.spin_once(timeout_sec=0.5)
    except _Done:
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class _Domain:
    """A private ROS_DOMAIN_ID for one measurement (the test harness' leases), with
    ``executor`` (``events`` or ``single``) passed down as SLUNG_EXECUTOR when given."""

    def __init__(self, executor: str | None = None) -> None:
        sys.path.insert(0, str(REPO_ROOT / 'tests'))
        from ros_harness import DomainLease
        self.lease = DomainLease()
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.lease.domain_id),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
        if executor is not None:
            self.env['SLUNG_EXECUTOR'] = executor

    def close(self) -> None:
        self.lease.release()


def _spawn(command: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    """Start ``command`` in a session of its own, stdout and stderr into ``log``.

    The child keeps its copy of the log's descriptor; this process closes its own.
    """
    with open(log, 'w') as output:
        return subprocess.Popen(command, env=env, stdout=output, stderr=subprocess.STDOUT,
                                start_new_session=True)


def _stop(processes: list[subprocess.Popen]) -> None:
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def _wait_for(process: subprocess.Popen, log: Path, pattern: re.Pattern, timeout_s: float
              ) -> re.Match:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        match = pattern.search(log.read_text(errors='replace'))
        if match:
            return match
        if process.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f'no {pattern.pattern!r} within {timeout_s} s; output:\n'
                       f'{log.read_text(errors="replace")}')


def measure_pingpong(count: int, work: Path, executor: str | None = None) -> float:
    """Raw rclpy round trips per second between two processes (on ``executor``)."""
    domain = _Domain(executor)
    processes = []
    try:
        logs = {}
        for role in ('pong', 'ping'):
            logs[role] = work / f'{role}.log'
            processes.append(_spawn(
                [sys.executable, __file__, '--role', role, '--steps', str(count)],
                domain.env, logs[role]))
        match = _wait_for(processes[1], logs['ping'], _PINGPONG, 120.0)
        return int(match.group(1)) / float(match.group(2))
    finally:
        _stop(processes)
        domain.close()


def measure_lockstep(count: int, work: Path, executor: str | None = None) -> float:
    """Lockstep steps per second between the simulator and wall_aero processes (on
    ``executor``)."""
    from ros2_run import find_executable
    domain = _Domain(executor)
    processes = []
    try:
        # Case 4: the 42-inch preset (paper walls, the matched gain) with the
        # wall-derivative yaw force.
        case = ['-p', 'preset:=conex_42in', '-p', 'forcing:=wall_derivative']
        dt_s = 0.001
        common = ['--ros-args', *case, '-p', f'dt_s:={dt_s}',
                  '-p', f'duration_s:={count * dt_s}']
        wall_log, sim_log = work / 'wall_aero.log', work / 'simulator.log'
        processes.append(_spawn(
            [str(find_executable('slung_sim', 'wall_aero')), *common], domain.env, wall_log))
        processes.append(_spawn(
            [str(find_executable('slung_sim', 'simulator')), *common], domain.env, sim_log))
        match = _wait_for(processes[1], sim_log, _FINISHED, 300.0)
        return int(match.group(1)) / float(match.group(2))
    finally:
        _stop(processes)
        domain.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--steps', type=int, default=5000,
                        help='round trips / steps per measurement (default 5000)')
    parser.add_argument('--rounds', type=int, default=7,
                        help='alternated measurements of each kind (default 7)')
    parser.add_argument('--target', type=float, default=0.8,
                        help='ratio lockstep / ping-pong to meet (default 0.8)')
    parser.add_argument('--executors', default='events,single',
                        help='comma-separated executors to measure (default events,single)')
    parser.add_argument('--role', choices=('ping', 'pong'), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:
        return _role_main(args.role, args.steps)
    kinds = [kind.strip() for kind in args.executors.split(',') if kind.strip()]
    pingpong: dict[str, list[float]] = {kind: [] for kind in kinds}
    lockstep: dict[str, list[float]] = {kind: [] for kind in kinds}
    print(f'load average at the start: {os.getloadavg()[0]:.2f}', flush=True)
    with tempfile.TemporaryDirectory(prefix='bench-lockstep-') as tmp:
        for round_index in range(args.rounds):
            for kind in kinds:
                work = Path(tmp) / f'round{round_index}-{kind}'
                work.mkdir()
                pingpong[kind].append(measure_pingpong(args.steps, work, kind))
                lockstep[kind].append(measure_lockstep(args.steps, work, kind))
                print(f'round {round_index + 1}, {kind:6s}: ping-pong {pingpong[kind][-1]:8.0f} '
                      f'round trips/s, lockstep {lockstep[kind][-1]:8.0f} steps/s, ratio '
                      f'{lockstep[kind][-1] / pingpong[kind][-1]:.3f} (load '
                      f'{os.getloadavg()[0]:.2f})', flush=True)
    met = True
    for kind in kinds:
        ratios = [s / p for s, p in zip(lockstep[kind], pingpong[kind], strict=True)]
        best_ratio = max(lockstep[kind]) / max(pingpong[kind])
        met = met and best_ratio >= args.target
        print(f'{kind}: median of the rounds: ping-pong {statistics.median(pingpong[kind]):.0f} '
              f'round trips/s, lockstep {statistics.median(lockstep[kind]):.0f} steps/s, '
              f'ratio {statistics.median(ratios):.3f}; best of {args.rounds}: ping-pong '
              f'{max(pingpong[kind]):.0f}, lockstep {max(lockstep[kind]):.0f}, ratio '
              f'{best_ratio:.3f} (target >= {args.target})')
    if len(kinds) > 1:
        first, *others = kinds
        for kind in others:
            print(f'lockstep on {first} against {kind} (best of each): '
                  f'{max(lockstep[first]) / max(lockstep[kind]):.2f}x')
    print(f'load average at the end: {os.getloadavg()[0]:.2f}')
    return 0 if met else 1


if __name__ == '__main__':
    sys.exit(main())
