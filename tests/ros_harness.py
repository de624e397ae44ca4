"""Process test harness: real ROS 2 processes, isolated per test, always torn down.

Each test that uses the ``ros_graph`` fixture (see conftest.py) gets

- a ROS_DOMAIN_ID no other test on this machine holds at the same time (a lock file
  per id, so parallel pytest runs, e.g. two developers' or CI's, do not cross-talk);
- :meth:`RosGraph.start`, which starts a project executable as a separate process,
  found the way ``ros2 run`` finds it (slung_sim.ros_common.processes), in its own process group,
  with its output captured to a file;
- :attr:`RosGraph.probe`, an rclpy node in the test process on the same domain, that
  waits for topics and messages with timeouts (never fixed sleeps) and collects them;
- teardown that stops every process (SIGINT, then SIGKILL of the whole group) and
  shuts the probe down, even when the test fails.
"""
from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import time
from collections import defaultdict
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from slung_sim.ros_common.executor_choice import EXECUTOR_ENVIRONMENT_VARIABLE
from slung_sim.ros_common.processes import (
    die_with_parent,
    find_executable,
    process_alive,
    stop_process,
)

REPO_ROOT = Path(__file__).resolve().parent.parent

# The main job and the harness lease domain ids from one pool of lock files, so a test
# never shares a domain with another test or with a user's slung-closed-loop.
from slung_sim.ros_common.domains import (  # noqa: E402
    DomainLease,
    processes_with_environment,
)

#: Every process the harness ever started in this pytest run, for the final check.
STARTED_PIDS: list[int] = []
#: Environment variable naming the graph every process of a test descends from: a node
#: that a started process started in turn (the main job's) carries it too.
GRAPH_VARIABLE = 'SLUNG_TEST_GRAPH'
#: What outlived its graph's teardown and had to be killed: ``name (pid N)``.
SURVIVORS: list[str] = []


class HarnessTimeout(AssertionError):
    """A wait in the harness ran out of time; the message says what was awaited."""


class RosProcess:
    """One started executable: its Popen, its log file and ways to wait on it."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_path: Path):
        self.name = name
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, 'wb')  # noqa: SIM115 (open for the process's life)
        self.popen = subprocess.Popen(
            argv, env=env, stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True,
            # A killed pytest (a CI timeout, a Ctrl-C twice) takes its processes along.
            preexec_fn=die_with_parent())
        STARTED_PIDS.append(self.popen.pid)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def output(self) -> str:
        """Everything the process has printed so far (stdout and stderr)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def is_running(self) -> bool:
        return self.popen.poll() is None

    def wait_for_output(self, pattern: str, timeout_s: float = 20.0) -> re.Match:
        """Wait until the output matches the regular expression ``pattern``."""
        deadline = time.monotonic() + timeout_s
        regex = re.compile(pattern)
        while time.monotonic() < deadline:
            match = regex.search(self.output())
            if match:
                return match
            if not self.is_running():
                match = regex.search(self.output())
                if match:
                    return match
                raise HarnessTimeout(
                    f'{self.name} exited with {self.popen.returncode} before printing '
                    f'{pattern!r}; its output:\n{self.output()}')
            time.sleep(0.05)
        raise HarnessTimeout(f'{self.name} did not print {pattern!r} within {timeout_s} s; '
                             f'its output:\n{self.output()}')

    def wait_for_exit(self, timeout_s: float = 30.0) -> int:
        """Wait for the process to exit by itself; return its exit code."""
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise HarnessTimeout(f'{self.name} still running after {timeout_s} s; its '
                                 f'output:\n{self.output()}') from None

    def send_signal(self, sig: int) -> None:
        if self.is_running():
            self.popen.send_signal(sig)

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 10.0) -> int | None:
        """Send ``sig``, wait up to ``timeout_s``, then SIGKILL the process group.

        Returns the exit code the process gave for ``sig``, or None if it had to be killed.
        """
        code = stop_process(self.popen, sig, timeout_s)
        self._log.close()
        return code


class GraphProbe:
    """An rclpy node in the test process: waits for topics and collects messages."""

    def __init__(self, domain_id: int, name: str = 'test_probe') -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: dict[str, list[Any]] = defaultdict(list)
        self._subscriptions: dict[str, Any] = {}

    def spin_until(self, condition: Callable[[], bool], timeout_s: float,
                   what: str) -> None:
        """Spin the probe until ``condition()`` is true or raise HarnessTimeout."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise HarnessTimeout(f'timed out after {timeout_s} s waiting for {what}')
            self.executor.spin_once(timeout_sec=min(0.05, remaining))

    def spin_for(self, duration_s: float) -> None:
        """Spin for a fixed time (to collect a stream, never to wait for readiness)."""
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.05, deadline - time.monotonic()))

    def subscribe(self, topic: str, msg_type: type, qos: QoSProfile | int = 1000,
                  raw: bool = False) -> list[Any]:
        """Collect every message on ``topic`` into ``self.messages[topic]``."""
        if topic not in self._subscriptions:
            self._subscriptions[topic] = self.node.create_subscription(
                msg_type, topic, self.messages[topic].append, qos, raw=raw)
        return self.messages[topic]

    def wait_for_topic(self, topic: str, timeout_s: float = 20.0) -> list[str]:
        """Wait until some node advertises ``topic``; return its type names."""
        found: list[str] = []

        def advertised() -> bool:
            for name, types in self.node.get_topic_names_and_types():
                if name == topic and self.node.count_publishers(topic) > 0:
                    found[:] = types
                    return True
            return False

        self.spin_until(advertised, timeout_s, f'a publisher on {topic}')
        return found

    def wait_for_subscriber(self, topic: str, timeout_s: float = 20.0) -> None:
        """Wait until some other node subscribes to ``topic``."""
        own = 1 if topic in self._subscriptions else 0
        self.spin_until(lambda: self.node.count_subscribers(topic) > own, timeout_s,
                        f'a subscriber on {topic}')

    def wait_for_match(self, topic: str, timeout_s: float = 30.0) -> None:
        """Wait until the probe's own subscription to ``topic`` has matched a publisher
        (a volatile reader misses every message published before the match)."""
        reader = self._subscriptions[topic]
        self.spin_until(lambda: reader.get_publisher_count() > 0, timeout_s,
                        f"the probe's subscription to {topic} to match a publisher")

    def wait_for_messages(self, topic: str, count: int = 1,
                          timeout_s: float = 20.0,
                          predicate: Callable[[Any], bool] | None = None) -> list[Any]:
        """Wait until ``count`` messages (matching ``predicate``) arrived on ``topic``."""
        if topic not in self._subscriptions:
            raise ValueError(f'subscribe to {topic} before waiting for it')
        box = self.messages[topic]

        def enough() -> bool:
            hits = box if predicate is None else [m for m in box if predicate(m)]
            return len(hits) >= count

        self.spin_until(enough, timeout_s, f'{count} message(s) on {topic}')
        return box if predicate is None else [m for m in box if predicate(m)]

    def call_service(self, srv_type: type, name: str, request: Any,
                     timeout_s: float = 20.0) -> Any:
        """Call a service and return its response, with timeouts on both waits."""
        client = self.node.create_client(srv_type, name)
        try:
            self.spin_until(client.service_is_ready, timeout_s, f'service {name}')
            future = client.call_async(request)
            self.spin_until(future.done, timeout_s, f'a response from {name}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class RosGraph:
    """What a test gets from the ``ros_graph`` fixture."""

    def __init__(self, log_dir: Path, executor: str | None = None) -> None:
        self.lease = DomainLease()
        self.domain_id = self.lease.domain_id
        self.log_dir = log_dir
        self.processes: list[RosProcess] = []
        self.env = dict(os.environ)
        self.env.update({
            'ROS_DOMAIN_ID': str(self.domain_id),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
            'PYTHONUNBUFFERED': '1',
            'RCUTILS_COLORIZED_OUTPUT': '0',
            GRAPH_VARIABLE: f'{os.getpid()}-{self.domain_id}-{time.monotonic_ns()}',
        })
        if executor is not None:
            # Every process of this graph spins it (slung_sim.ros_common.executors).
            self.env[EXECUTOR_ENVIRONMENT_VARIABLE] = executor
        self._probe: GraphProbe | None = None

    @property
    def probe(self) -> GraphProbe:
        """The test's own rclpy node, created on first use."""
        if self._probe is None:
            self._probe = GraphProbe(self.domain_id)
        return self._probe

    def start(self, package: str, executable: str, *args: str,
              ros_args: Iterable[str] = (), params_file: str | Path | None = None,
              parameters: dict[str, Any] | None = None,
              name: str | None = None) -> RosProcess:
        """Start ``ros2 run package executable args --ros-args ...`` as a process.

        Parameters
        ----------
        package, executable : str
            Resolved through the ament index, like ``ros2 run``.
        *args : str
            Arguments before ``--ros-args``.
        ros_args : iterable of str
            Extra arguments after ``--ros-args`` (remappings, log levels).
        params_file : path, optional
            Passed as ``--params-file``.
        parameters : dict, optional
            Each passed as ``-p name:=value`` (value written as YAML).
        """
        path = find_executable(package, executable)
        argv = [str(path), *args]
        extra: list[str] = list(ros_args)
        if params_file is not None:
            extra += ['--params-file', str(params_file)]
        for key, value in (parameters or {}).items():
            extra += ['-p', f'{key}:={_yaml_scalar(value)}']
        if extra:
            argv += ['--ros-args', *extra]
        return self.start_argv(argv, name or executable)

    def start_argv(self, argv: list[str], name: str) -> RosProcess:
        """Start any command (a test helper script, say) on this graph's domain."""
        log_path = self.log_dir / f'{len(self.processes):02d}-{name}.log'
        process = RosProcess(name, argv, self.env, log_path)
        self.processes.append(process)
        return process

    def close(self) -> None:
        """Stop every process and the probe; called by the fixture even on failure.

        Then any process still carrying this graph's marker (a node whose main job was
        killed and that did not die with it, say) is asked to stop (SIGTERM); one that
        does not within ``SURVIVOR_GRACE_S`` gets SIGABRT, so that its faulthandler
        (the events executor enables it) writes every thread's stack to its log, then
        SIGKILL, and is named in ``SURVIVORS`` (the session fails). Either way the next
        test's graph never meets it.
        """
        try:
            for process in reversed(self.processes):
                process.stop(signal.SIGINT, timeout_s=5.0)
            if self._probe is not None:
                self._probe.close()
        finally:
            try:
                kill_survivors(self.env[GRAPH_VARIABLE])
            finally:
                self.lease.release()


#: How long a process that outlived its graph's teardown is given to stop on SIGTERM
#: before it is aborted [s]: a node's stop ends within runner.STOP_DEADLINE_S (30 s).
SURVIVOR_GRACE_S: float = 35.0


def kill_survivors(graph: str, grace_s: float = SURVIVOR_GRACE_S) -> list[str]:
    """Stop every process whose environment carries ``graph``: SIGTERM, up to
    ``grace_s`` to exit, then SIGABRT (its faulthandler writes its stacks) and SIGKILL.
    Return those that had to be killed, as ``name (pid N)``, and record them in
    ``SURVIVORS``."""
    pids = processes_with_environment(GRAPH_VARIABLE, graph)
    if not pids:
        return []
    names = {}
    for pid in pids:
        try:
            command = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
            names[pid] = f'{Path(command[0].decode(errors="replace")).name} (pid {pid})'
        except OSError:
            names[pid] = f'? (pid {pid})'
    print(f'\nharness: outlived the graph\'s teardown: {", ".join(names.values())}; '
          f'asked to stop')
    killed: list[str] = []
    for signal_number, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGABRT, 2.0)):
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal_number)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and any(process_alive(pid) for pid in pids):
            time.sleep(0.05)
        pids = [pid for pid in pids if process_alive(pid)]
        if signal_number == signal.SIGTERM:
            killed = [names[pid] for pid in pids]
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    if killed:
        print(f'harness: did not stop when asked (aborted, then killed): {", ".join(killed)}')
    SURVIVORS.extend(killed)
    return killed


def _yaml_scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_yaml_scalar(v) for v in value) + ']'
    if isinstance(value, str):
        return value
    return repr(value)


def leftover_processes() -> list[int]:
    """PIDs the harness started that are still alive (zombies excluded)."""
    return [pid for pid in STARTED_PIDS if process_alive(pid)]
