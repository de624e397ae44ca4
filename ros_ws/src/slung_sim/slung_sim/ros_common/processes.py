"""Start-side plumbing for project executables: find one as ``ros2 run`` does, stop one.

``ros2 run <pkg> <exe>`` (ros2cli's ``ros2run``) asks the ament index for the prefix
that registered ``<pkg>`` as a ``packages`` resource, then runs
``<prefix>/lib/<pkg>/<exe>``, which must be an executable file. There are no ros2cli
wheels, so :func:`find_executable` does the same lookup for ``slung-closed-loop``, the
``ros2`` shim in ``tools/bin`` and the test harness; on a full ROS 2 install the real
``ros2 run`` finds the same file. :func:`stop_process` is the one teardown of a
started process (SIGINT, a bounded wait, then SIGKILL of its process group), shared by
``slung-closed-loop`` and the test harness. No rclpy here.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ament_index_python.packages import PackageNotFoundError, get_package_prefix


class ExecutableNotFound(LookupError):
    """The package is not in the ament index, or has no such executable."""


def package_executables(package: str) -> list[str]:
    """The executables ``ros2 run`` would offer for ``package``, sorted.

    Raises
    ------
    ExecutableNotFound
        If the package is not in the ament index.
    """
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise ExecutableNotFound(
            f"package '{package}' is not in the ament index "
            f"(AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r}); "
            "run ./setup.sh and source env.sh") from exc
    lib_dir = prefix / 'lib' / package
    if not lib_dir.is_dir():
        return []
    return sorted(p.name for p in lib_dir.iterdir()
                  if p.is_file() and os.access(p, os.X_OK))


def find_executable(package: str, executable: str) -> Path:
    """The path ``ros2 run package executable`` would execute.

    Raises
    ------
    ExecutableNotFound
        If the package is not indexed or ``lib/<package>/<executable>`` is missing.
    """
    available = package_executables(package)
    if executable not in available:
        raise ExecutableNotFound(
            f"no executable '{executable}' in package '{package}'; "
            f"it has: {', '.join(available) or 'none'}")
    return Path(get_package_prefix(package)) / 'lib' / package / executable


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[-1].split()[0]
    except OSError:
        return False
    return state != 'Z'


#: prctl(2) option: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG: int = 1


def die_with_parent(sig: int = signal.SIGTERM) -> Callable[[], None]:
    """A ``preexec_fn`` for ``subprocess.Popen``: the child gets ``sig`` when this
    process dies, even by SIGKILL (Linux ``PR_SET_PDEATHSIG``), so a killed main job
    leaves no orphaned node to mix its messages into the next run.

    SIGTERM lets the node stop as on Ctrl-C (a recorder closes its bag). Call it in the
    thread that starts the child and that lives as long as the child should (the
    signal follows the death of that thread). If this process is already gone when the
    child runs it, the child signals itself.
    """
    parent = os.getpid()
    libc = ctypes.CDLL(None, use_errno=True)   # loaded before the fork, not in the child
    prctl = libc.prctl

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        if os.getppid() != parent:
            os.kill(os.getpid(), sig)

    return preexec


def stop_process(popen: subprocess.Popen[Any], sig: int = signal.SIGINT,
                 timeout_s: float = 10.0) -> int | None:
    """Stop a process started with ``start_new_session=True``; return its exit status.

    Sends ``sig`` if it still runs, waits up to ``timeout_s``, then SIGKILLs its whole
    process group (whatever it started goes too) and reaps it.

    Returns
    -------
    int or None
        The exit status the process gave (for ``sig``, or earlier by itself), or None
        if it had to be killed.
    """
    code: int | None = popen.poll()
    if code is None:
        popen.send_signal(sig)
        try:
            code = popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            code = None
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(popen.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        popen.wait(timeout=5.0)
    return code
