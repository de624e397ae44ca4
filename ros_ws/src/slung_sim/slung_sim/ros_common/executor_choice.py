"""Which rclpy executor a process asks for: the option, the variable and their parsing.

Kept apart from :mod:`slung_sim.ros_common.executors` so that a tool which only passes
the choice down to the nodes it starts (the main job) never imports rclpy. Why the
events executor is the default, with the figures, is in that module's docstring.
"""
from __future__ import annotations

import enum
import os
from collections.abc import Sequence

from slung_sim.errors import SlungSimError

#: The command-line option (before ``--ros-args``) that chooses the executor.
EXECUTOR_OPTION: str = '--executor'
#: The environment variable that chooses it when the option is not given.
EXECUTOR_ENVIRONMENT_VARIABLE: str = 'SLUNG_EXECUTOR'
class ExecutorKind(enum.Enum):
    """The executors a node process can spin."""

    EVENTS = 'events'
    SINGLE = 'single'


#: The executor a process spins unless told otherwise.
DEFAULT_EXECUTOR_KIND: ExecutorKind = ExecutorKind.EVENTS


def parse_executor_kind(value: str, where: str) -> ExecutorKind:
    """``value`` as an ExecutorKind; ``where`` names its origin in the error.

    Raises
    ------
    SlungSimError
        When ``value`` is not a known executor.
    """
    try:
        return ExecutorKind(value.strip().lower())
    except ValueError:
        choices = ', '.join(kind.value for kind in ExecutorKind)
        raise SlungSimError(f'{where}: {value!r} is not an executor (choose {choices})') \
            from None


def take_executor_option(argv: Sequence[str],
                         environment: dict[str, str] | None = None,
                         ) -> tuple[ExecutorKind, list[str]]:
    """The executor this process asks for, and ``argv`` without the option.

    ``--executor KIND`` or ``--executor=KIND`` is looked for before ``--ros-args``
    only (what follows belongs to rcl); without it, ``SLUNG_EXECUTOR``; without that,
    :data:`DEFAULT_EXECUTOR_KIND`.

    Raises
    ------
    SlungSimError
        An unknown executor, or the option without a value.
    """
    env = os.environ if environment is None else environment
    arguments = list(argv)
    end = arguments.index('--ros-args') if '--ros-args' in arguments else len(arguments)
    chosen: ExecutorKind | None = None
    kept: list[str] = []
    k = 0
    while k < len(arguments):
        argument = arguments[k]
        if k < end and argument == EXECUTOR_OPTION:
            if k + 1 >= end:
                raise SlungSimError(f'{EXECUTOR_OPTION} needs a value (events or single)')
            chosen = parse_executor_kind(arguments[k + 1], EXECUTOR_OPTION)
            k += 2
            continue
        if k < end and argument.startswith(EXECUTOR_OPTION + '='):
            chosen = parse_executor_kind(argument.split('=', 1)[1], EXECUTOR_OPTION)
            k += 1
            continue
        kept.append(argument)
        k += 1
    if chosen is None:
        from_environment = env.get(EXECUTOR_ENVIRONMENT_VARIABLE, '')
        chosen = (parse_executor_kind(from_environment, EXECUTOR_ENVIRONMENT_VARIABLE)
                  if from_environment.strip() else DEFAULT_EXECUTOR_KIND)
    return chosen, kept


def environment_executor_kind() -> ExecutorKind:
    """The executor ``SLUNG_EXECUTOR`` asks for (the default when unset).

    Raises
    ------
    SlungSimError
        When it names no executor.
    """
    return take_executor_option([])[0]
