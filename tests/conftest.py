"""Shared pytest fixtures: the process harness (tests/ros_harness.py) as ``ros_graph``."""
from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_harness import SURVIVORS, RosGraph, leftover_processes

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    # Let fixtures see whether the test failed, to print the processes' output.
    outcome = yield
    report = outcome.get_result()
    setattr(item, f'report_{report.when}', report)


#: The executors a test marked ``both_executors`` runs its graph on, one run each.
EXECUTOR_KINDS = ('events', 'single')


def pytest_generate_tests(metafunc):
    """A graph test marked ``both_executors`` runs once on each executor (the default
    and the documented fallback, ``slung_sim.ros_common.executors``)."""
    if metafunc.definition.get_closest_marker('both_executors') is not None \
            and 'ros_graph' in metafunc.fixturenames:
        metafunc.fixturenames.append('graph_executor')
        metafunc.parametrize('graph_executor', EXECUTOR_KINDS)


@pytest.fixture(scope='session')
def section_cache(tmp_path_factory) -> Iterator[Path]:
    """A private cache for the section wall tables (XDG_CACHE_HOME, seen by the nodes the
    harness starts after it), seeded with the user's cached tables when there are any,
    so that a table is built at most once a session and the user's cache is never written.
    """
    import shutil

    from slung_sim.physics.walls.section.table import cache_directory, cached_table

    user = cache_directory()
    root = tmp_path_factory.mktemp('xdg-cache')
    before = os.environ.get('XDG_CACHE_HOME')
    os.environ['XDG_CACHE_HOME'] = str(root)
    target = cache_directory()
    target.mkdir(parents=True)
    if user.is_dir():
        for table in user.glob('*.npz'):
            shutil.copy2(table, target / table.name)
    cached_table.cache_clear()
    try:
        yield target
    finally:
        cached_table.cache_clear()
        if before is None:
            os.environ.pop('XDG_CACHE_HOME', None)
        else:
            os.environ['XDG_CACHE_HOME'] = before


@pytest.fixture
def ros_graph(request, tmp_path: Path) -> Iterator[RosGraph]:
    """A private ROS 2 domain with started processes and a probe node; always torn down.

    Its processes spin ``SLUNG_EXECUTOR``'s executor (the default when unset), or, in
    a test marked ``both_executors``, each kind in turn."""
    callspec = getattr(request.node, 'callspec', None)
    executor = callspec.params.get('graph_executor') if callspec is not None else None
    graph = RosGraph(tmp_path / 'process-logs', executor=executor)
    graph.log_dir.mkdir()
    try:
        yield graph
    finally:
        graph.close()
        report = getattr(request.node, 'report_call', None)
        if report is not None and report.failed:
            for process in graph.processes:
                print(f'\n----- output of {process.name} ({" ".join(process.argv)}) -----')
                print(process.output() if process.log_path.exists() else '(no output)')


def pytest_configure(config):
    """With env.sh sourced (as run-tests.sh and CI do), the ROS tests must not skip.

    The process tests skip themselves when the workspace is not sourced, so that the
    pure tests run anywhere; a broken build must fail the run instead of skipping them.
    """
    if os.environ.get('SLUNG_LAB_ROOT'):
        try:
            import rclpy  # noqa: F401

            import slung_interfaces.msg  # noqa: F401
        except ImportError as exc:
            raise pytest.UsageError(
                f'env.sh is sourced but the workspace does not import ({exc}); '
                'run ./setup.sh') from exc


def pytest_sessionfinish(session, exitstatus):
    """Fail the run if any process the harness started is still alive."""
    alive = leftover_processes()
    if alive:
        for pid in alive:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(pid, signal.SIGKILL)
        print(f'\nharness: processes left running after the tests (killed now): {alive}')
        session.exitstatus = 1
    if SURVIVORS:
        print(f'\nharness: processes outlived their test\'s teardown: {", ".join(SURVIVORS)}')
        session.exitstatus = 1
