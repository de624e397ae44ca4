"""The main job's graph: the node processes it starts (each dies with it) and its own
rclpy node, torn down together; the one error type of ``slung-closed-loop``."""
from __future__ import annotations

import signal
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.executor_choice import ExecutorKind
from slung_sim.ros_common.processes import (
    ExecutableNotFound,
    die_with_parent,
    find_executable,
    stop_process,
)

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node

PACKAGE = 'slung_sim'
#: Set by Ctrl-C or SIGTERM: every wait of the graph ends with KeyboardInterrupt.
TERMINATION = threading.Event()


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


@dataclass
class NodeProcess:
    """One started node: its process and its log file."""

    name: str
    popen: subprocess.Popen[bytes]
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

    def __init__(self, run_dir: Path, env: dict[str, str], executor_kind: ExecutorKind,
                 ) -> None:
        self.run_dir = run_dir
        self.env = env
        self.executor_kind = executor_kind
        #: The exit codes of the processes, once closed.
        self.exit_codes: dict[str, int | None] = {}
        self.processes: list[NodeProcess] = []
        #: Names of processes whose exit does not end a wait (a recorder that reported
        #: why it stopped: the run goes on, and the summary says the bag is incomplete).
        self.may_exit: set[str] = set()
        self.on_start: Callable[[NodeProcess], None] | None = None
        self.context: Context | None = None
        self.node: Node | None = None
        self.executor: Executor | None = None

    def start(self, executable: str, ros_args: list[str], name: str = '') -> NodeProcess:
        """Start ``executable`` with ``ros_args``; ``name`` (default: the executable)
        names its log and its lines."""
        path = executable_path(PACKAGE, executable)
        name = name or executable
        log_path = self.run_dir / 'logs' / f'{name}.log'
        log_path.parent.mkdir(parents=True, exist_ok=True)
        argv = [str(path), '--ros-args', *ros_args]
        with open(log_path, 'wb') as log:
            # The node dies with the main job, SIGKILL included (no orphan joins the next
            # run on the domain).
            popen = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=die_with_parent())
        process = NodeProcess(name, popen, log_path)
        self.processes.append(process)
        if self.on_start is not None:
            self.on_start(process)
        return process

    def open_node(self, domain_id: int) -> Node:
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        from slung_sim.ros_common.executors import make_executor
        self.context = Context()
        # Python's own SIGINT (KeyboardInterrupt) tears the graph down.
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('closed_loop', context=self.context)
        self.executor = make_executor(self.executor_kind, self.context)
        self.executor.add_node(self.node)
        return self.node

    def spin_until(self, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            for process in self.processes:
                if not process.running() and process.name not in self.may_exit:
                    raise ClosedLoopError(
                        f'{process.name} exited with {process.popen.returncode} while '
                        f'waiting for {what} (its log: {process.log_path})',
                        details=f'the end of the log of {process.name}:\n{process.tail()}')
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise ClosedLoopError(f'timed out after {timeout_s} s waiting for {what}')
            assert self.executor is not None, 'open_node() comes first'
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
        self.exit_codes = codes
        if self.node is not None:
            from rclpy.utilities import try_shutdown
            if self.executor is not None:   # None: make_executor failed after the node
                self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            try_shutdown(context=self.context)
        return codes


def recorder_available() -> bool:
    """Whether the bag engineer's ``recorder`` executable is installed."""
    try:
        executable_path(PACKAGE, 'recorder')
    except ClosedLoopError:
        return False
    import importlib.util
    return importlib.util.find_spec('slung_sim.nodes.recorder_node') is not None
