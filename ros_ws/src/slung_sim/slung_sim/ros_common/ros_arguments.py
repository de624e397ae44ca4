"""The parameter overrides of a ROS 2 command line, read as rcl reads them, without rclpy.

rclpy hands a node only the merged result of ``-p`` and ``--params-file``: a name the
node never declares is dropped without a word, and a wrong-typed ``-p`` over a value a
parameter file also sets is dropped too. :func:`parameter_overrides` reads every
occurrence from the command line itself, with where it came from, so that
``parameters.reject_unknown_parameters`` can name each one the node cannot take.

Values are typed the way rcl's YAML parser types them: a quoted scalar is a string; a
plain one is a bool (``true``, ``yes``, ``on``, ... as rcl lists them), else an integer,
else a float (``1e3``, ``.inf``), else a string; ``[a, b]`` is an array. Parameter
files are checked before rcl sees them, so a missing file is "file does not exist"
rather than rcl's parser message.
"""
from __future__ import annotations

import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from slung_sim.errors import SlungSimError

#: rcl's flags that take a value (rcl/arguments.h).
_FLAGS_WITH_VALUE: frozenset[str] = frozenset((
    '-p', '--param', '-r', '--remap', '--params-file', '--log-level', '--log-config-file',
    '-e', '--enclave', '--log-file-name'))
_TRUE = frozenset(('Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'))
_FALSE = frozenset(('N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'))
_SPECIAL_FLOATS = {'.nan': math.nan, '.NaN': math.nan, '.NAN': math.nan,
                   '.inf': math.inf, '.Inf': math.inf, '.INF': math.inf,
                   '+.inf': math.inf, '+.Inf': math.inf, '+.INF': math.inf,
                   '-.inf': -math.inf, '-.Inf': -math.inf, '-.INF': -math.inf}


@dataclass(frozen=True)
class ParameterOverride:
    """One value given for a parameter on the command line.

    Attributes
    ----------
    name : str
        Parameter name (nested YAML keys joined with ``.``).
    value : bool, int, float, str or list
        The value as rcl types it.
    source : str
        Where it was given: ``-p`` or ``<file> [<section>]``.
    shared : bool
        True when it comes from a wildcard section (``/**``), which is meant for
        several nodes; False for ``-p`` and a section naming the node.
    """

    name: str
    value: Any
    source: str
    shared: bool


def ros_argument_sections(argv: Sequence[str]) -> list[str]:
    """The tokens between ``--ros-args`` and ``--`` (or the end), every section joined."""
    tokens: list[str] = []
    inside = False
    for token in argv:
        if token == '--ros-args':
            inside = True
        elif token == '--' and inside:
            inside = False
        elif inside:
            tokens.append(token)
    return tokens


def _flag_values(argv: Sequence[str]) -> Iterator[tuple[str, str]]:
    """``(flag, value)`` of each ROS flag that takes one, in command-line order."""
    tokens = ros_argument_sections(argv)
    index = 0
    while index < len(tokens):
        flag = tokens[index]
        if flag in _FLAGS_WITH_VALUE and index + 1 < len(tokens):
            yield flag, tokens[index + 1]
            index += 2
        else:
            index += 1


def params_files(argv: Sequence[str]) -> list[Path]:
    """Every ``--params-file`` of the command line, in order."""
    return [Path(value) for flag, value in _flag_values(argv) if flag == '--params-file']


def check_params_files(argv: Sequence[str]) -> None:
    """Raise SlungSimError naming the first ``--params-file`` that is missing or not
    YAML, before rcl's parser sees it (its message names neither)."""
    for path in params_files(argv):
        _read_yaml(path)


def _read_yaml(path: Path) -> yaml.Node | None:
    if not path.exists():
        raise SlungSimError(f'--params-file {str(path)!r}: file does not exist')
    if not path.is_file():
        raise SlungSimError(f'--params-file {str(path)!r}: not a file')
    try:
        return yaml.compose(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError) as error:
        raise SlungSimError(f'--params-file {str(path)!r} cannot be read: {error}') from None
    except yaml.YAMLError as error:
        raise SlungSimError(f'--params-file {str(path)!r} is not valid YAML: '
                            f'{" ".join(str(error).split())}') from None


def rcl_scalar(text: str, quoted: bool = False) -> Any:
    """A scalar typed as rcl's YAML parser types it (see the module docstring)."""
    if quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    try:
        return int(text, 0)
    except ValueError:
        pass
    if text in _SPECIAL_FLOATS:
        return _SPECIAL_FLOATS[text]
    try:
        return float(text)
    except ValueError:
        return text


def _node_value(node: yaml.Node) -> Any:
    if isinstance(node, yaml.ScalarNode):
        return rcl_scalar(node.value, quoted=node.style in ("'", '"'))
    if isinstance(node, yaml.SequenceNode):
        return [_node_value(item) for item in node.value]
    return {key.value: _node_value(value) for key, value in node.value}


def command_line_value(text: str) -> Any:
    """The value of ``-p name:=<text>`` as rcl types it."""
    try:
        node = yaml.compose(text)
    except yaml.YAMLError:
        return text
    if node is None:
        return ''
    return _node_value(node)


def _flatten(mapping: yaml.MappingNode, prefix: str = '') -> Iterator[tuple[str, Any]]:
    for key, value in mapping.value:
        name = f'{prefix}{key.value}'
        if isinstance(value, yaml.MappingNode):
            yield from _flatten(value, name + '.')
        else:
            yield name, _node_value(value)


def _sections(mapping: yaml.MappingNode, path: str = ''
              ) -> Iterator[tuple[str, yaml.MappingNode]]:
    """``(node pattern, ros__parameters mapping)`` of a parameter file, namespaces joined."""
    for key, value in mapping.value:
        if not isinstance(value, yaml.MappingNode):
            continue
        name = f'{path}/{str(key.value).strip("/")}'
        for inner_key, inner in value.value:
            if inner_key.value == 'ros__parameters' and isinstance(inner, yaml.MappingNode):
                yield name, inner
        yield from _sections(yaml.MappingNode(
            value.tag, [(k, v) for k, v in value.value if k.value != 'ros__parameters']),
            name)


def node_pattern_matches(pattern: str, fully_qualified_name: str) -> bool:
    """Whether a parameter file's node key applies to a node, with rcl's wildcards:
    ``*`` one name token, ``**`` any number of them (``/**`` every node)."""
    regex = ''
    for part in pattern.strip('/').split('/'):
        if part == '**':
            regex += '(/[^/]+)*'
        else:
            regex += '/' + '[^/]+'.join(re.escape(piece) for piece in part.split('*'))
    return re.fullmatch(regex, fully_qualified_name) is not None


def parameter_overrides(argv: Sequence[str], fully_qualified_name: str
                        ) -> list[ParameterOverride]:
    """Every parameter value the command line gives the node, in command-line order.

    Parameters
    ----------
    argv : sequence of str
        The process' command line (``--ros-args`` sections are read).
    fully_qualified_name : str
        The node's name with namespace (``/wall_aero``), after remapping.

    Raises
    ------
    SlungSimError
        If a parameter file is missing or not YAML.
    """
    node_name = fully_qualified_name.rsplit('/', 1)[-1]
    overrides: list[ParameterOverride] = []
    for flag, value in _flag_values(argv):
        if flag in ('-p', '--param'):
            rule, separator, text = value.partition(':=')
            if not separator:
                continue   # rcl refuses it with its own message
            target, _, name = rule.rpartition(':')
            if target and target.strip('/') not in (node_name, fully_qualified_name.strip('/')):
                continue
            overrides.append(ParameterOverride(name, command_line_value(text), '-p', False))
        elif flag == '--params-file':
            document = _read_yaml(Path(value))
            if not isinstance(document, yaml.MappingNode):
                continue
            for pattern, parameters in _sections(document):
                if not node_pattern_matches(pattern, fully_qualified_name):
                    continue
                for name, item in _flatten(parameters):
                    overrides.append(ParameterOverride(
                        name, item, f'{value} [{pattern}]', shared='*' in pattern))
    return overrides
