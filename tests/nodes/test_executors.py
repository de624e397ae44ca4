"""The executor choice (slung_sim.ros_common.executors): the option, the environment
variable, the default, and what stands in for the guard conditions the events executor
lacks."""
from __future__ import annotations

import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.executor_choice import (
    DEFAULT_EXECUTOR_KIND,
    EXECUTOR_ENVIRONMENT_VARIABLE,
    ExecutorKind,
    take_executor_option,
)
from slung_sim.ros_common.executors import CrossThreadCall, Spinner


def test_events_is_the_default_and_the_environment_or_the_option_choose() -> None:
    assert DEFAULT_EXECUTOR_KIND is ExecutorKind.EVENTS
    assert take_executor_option(['node'], {}) == (ExecutorKind.EVENTS, ['node'])
    single = {EXECUTOR_ENVIRONMENT_VARIABLE: 'single'}
    assert take_executor_option(['node'], single) == (ExecutorKind.SINGLE, ['node'])
    # The option wins over the environment, in both spellings, and is removed.
    assert take_executor_option(['node', '--executor', 'events', '--ros-args', '-p', 'a:=1'],
                                single) == (ExecutorKind.EVENTS,
                                            ['node', '--ros-args', '-p', 'a:=1'])
    assert take_executor_option(['node', '--executor=single'], {}) == (ExecutorKind.SINGLE,
                                                                       ['node'])


def test_an_option_after_ros_args_belongs_to_rcl() -> None:
    argv = ['node', '--ros-args', '-r', '--executor:=x']
    assert take_executor_option(argv, {}) == (ExecutorKind.EVENTS, argv)


@pytest.mark.parametrize('argv, environment, match', [
    (['node', '--executor', 'multi'], {}, r"--executor: 'multi' is not an executor "
                                          r"\(choose events, single\)"),
    (['node', '--executor'], {}, '--executor needs a value'),
    (['node', '--executor', '--ros-args'], {}, '--executor needs a value'),
    (['node'], {EXECUTOR_ENVIRONMENT_VARIABLE: 'event'},
     "SLUNG_EXECUTOR: 'event' is not an executor"),
])
def test_an_unknown_executor_is_one_clear_error(argv, environment, match) -> None:
    with pytest.raises(SlungSimError, match=match):
        take_executor_option(argv, environment)


@pytest.fixture
def context():
    context = Context()
    rclpy.init(context=context, domain_id=0)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('kind', list(ExecutorKind))
def test_a_cross_thread_call_runs_on_the_spinning_thread_and_coalesces(context, kind) -> None:
    node = Node('cross_thread_call', context=context, start_parameter_services=False)
    spinner = Spinner(kind, context)
    runs: list[str] = []
    call = CrossThreadCall(node, lambda: runs.append(threading.current_thread().name))
    # Before the node has an executor: kept, and run by the fallback timer once it has.
    call.request()
    node.executor = spinner.executor

    def spin_until(condition, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            assert time.monotonic() < deadline, f'{kind.value}: runs {runs}'
            spinner.spin_once_for(0.05)

    spin_until(lambda: len(runs) == 1)
    # Many requests from another thread while nothing spins: one run, on this thread.
    requester = threading.Thread(target=lambda: [call.request() for _ in range(100)],
                                 name='requester')
    requester.start()
    requester.join()
    spin_until(lambda: len(runs) == 2)
    for _ in range(5):
        spinner.spin_once_for(0.02)
    assert runs == [threading.current_thread().name] * 2
    call.close()
    call.request()
    for _ in range(5):
        spinner.spin_once_for(0.02)
    assert len(runs) == 2
    spinner.executor.shutdown(timeout_sec=1.0)
    node.destroy_node()


@pytest.mark.parametrize('kind', list(ExecutorKind))
def test_a_wake_from_another_thread_ends_a_wait_at_once(context, kind) -> None:
    node = Node('woken', context=context, start_parameter_services=False)
    spinner = Spinner(kind, context)
    node.executor = spinner.executor
    threading.Timer(0.2, spinner.wake).start()
    started = time.monotonic()
    spinner.spin_once()
    # The events executor's own limit is EVENTS_WAIT_S (0.5 s); the single one has none.
    assert time.monotonic() - started < 0.45
    spinner.executor.shutdown(timeout_sec=1.0)
    node.destroy_node()


@pytest.mark.ros
def test_a_node_with_an_unknown_executor_is_one_line_and_status_2(ros_graph) -> None:
    node = ros_graph.start('slung_sim', 'wall_aero', '--executor', 'multi')
    assert node.wait_for_exit(30) == 2, node.output()
    assert "[ERROR] --executor: 'multi' is not an executor (choose events, single)" \
        in node.output()
    assert 'Traceback' not in node.output()
