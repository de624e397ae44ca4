"""Node parameters declared from one table, with descriptors, ranges and validation.

Every node parameter is a :class:`ParameterSpec`: its name (with the unit), default,
description, range and whether it is structural (read-only). :func:`declare_parameters`
declares a table of them with ``ParameterDescriptor`` s (FloatingPointRange /
IntegerRange with step 0, so values are never snapped to a grid) and returns the
values in force; :func:`install_validation` rejects a runtime change with a reason,
checking the spec's range and choices first, then the node's own consistency check
(for the physics parameters that is ``ExperimentConfig.from_parameters``, so a node
never re-implements the physics validation).

The physics parameters themselves (``box_length_m`` ... ``duration_s``) are the flat
preset names of ``slung_sim.physics.presets``; :func:`physics_parameter_specs` builds
their specs from the preset values, so the simulator and wall_aero declare exactly those.
"""
from __future__ import annotations

import difflib
import math
import weakref
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.ros_arguments import parameter_overrides


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter.

    Attributes
    ----------
    name : str
        Parameter name, carrying its unit (``timeout_s``).
    default : bool, int, float or str
        Default value; its Python type is the parameter's type.
    description : str
        What it is, with its unit.
    read_only : bool
        Structural: set at start (from a params file or ``-p``), never changed.
    minimum, maximum : float, optional
        Range for int and float parameters (inclusive, but see ``exclusive_minimum``).
    exclusive_minimum : bool
        The value must be above ``minimum`` (``mass_kg > 0``), not merely at least it.
    choices : tuple of str
        Allowed values of a string parameter (empty: any).
    """

    name: str
    default: Any
    description: str
    read_only: bool = False
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    exclusive_minimum: bool = False

    def descriptor(self) -> ParameterDescriptor:
        """The ``ParameterDescriptor`` rclpy declares this parameter with."""
        descriptor = ParameterDescriptor(
            name=self.name, description=self.description, read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if isinstance(self.default, bool):
            return descriptor
        if isinstance(self.default, int) and (self.minimum is not None
                                              or self.maximum is not None):
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.minimum if self.minimum is not None else -2 ** 63),
                to_value=int(self.maximum if self.maximum is not None else 2 ** 63 - 1),
                step=0)]
        elif isinstance(self.default, float) and (self.minimum is not None
                                                  or self.maximum is not None):
            # step=0.0: a non-zero step snaps values to a grid.
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.minimum if self.minimum is not None else -math.inf),
                to_value=float(self.maximum if self.maximum is not None else math.inf),
                step=0.0)]
        return descriptor

    def coerce(self, value: Any) -> Any:
        """``value``, with an int given for a float parameter (YAML ``dt_s: 1``) made
        the float it means."""
        if isinstance(self.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            return float(value)
        return value

    def type_problem(self, value: Any) -> str | None:
        """Why ``value`` is not of this parameter's type, or None if it is."""
        return value_type_problem(self.name, self.default, value)

    def check(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable for this parameter, or None if it is.

        A range message is worded from the real bound: ``must be >= 0`` for an
        inclusive minimum, ``must be > 0`` for an exclusive one, whichever side of it
        the value lies.
        """
        problem = self.type_problem(value)
        if problem is not None:
            return problem
        value = self.coerce(value)
        if isinstance(value, float) and math.isnan(value):
            return f'{self.name}={value!r} must be a number, not NaN'
        if self.minimum is not None and not isinstance(value, (bool, str)):
            if self.exclusive_minimum and value <= self.minimum:
                return f'{self.name}={value!r} must be > {self.minimum:g}'
            if value < self.minimum:
                return f'{self.name}={value!r} must be >= {self.minimum:g}'
        if self.maximum is not None and not isinstance(value, (bool, str)) \
                and value > self.maximum:
            return f'{self.name}={value!r} must be <= {self.maximum:g}'
        if self.choices and value not in self.choices:
            return f'{self.name}={value!r} must be one of {", ".join(self.choices)}'
        return None


def _kind(value: Any) -> str:
    """A value's type as a user reads it."""
    if isinstance(value, bool):
        return 'a bool'
    if isinstance(value, int):
        return 'an integer'
    if isinstance(value, float):
        return 'a float'
    if isinstance(value, str):
        return 'a string'
    if isinstance(value, (list, tuple)):
        return 'an array'
    return f'a {type(value).__name__}'


def _scalar_fits(default: Any, value: Any) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        # An integer stands for the float it means (YAML ``dt_s: 1``).
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    return True


def value_type_problem(name: str, default: Any, value: Any) -> str | None:
    """Why ``value`` cannot be the value of parameter ``name``, whose type is that of
    ``default`` (a list's elements that of its first element), or None if it can."""
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            return f'{name}={value!r}: expected an array, got {_kind(value)}'
        if default and not all(_scalar_fits(default[0], item) for item in value):
            return (f'{name}={value!r}: expected an array of '
                    f'{_kind(default[0]).split(" ", 1)[1]}s')
        return None
    if not _scalar_fits(default, value):
        return f'{name}={value!r}: expected {_kind(default)}, got {_kind(value)}'
    return None


def declare_parameters(node: Node, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Declare every spec on ``node``; return the values in force, by name.

    Values given on the command line or in a params file override the defaults. An int
    given for a float parameter (``-p dt_s:=1``) is accepted as that float.

    Raises
    ------
    SlungSimError
        If a value in force is out of its range or of the wrong type, naming it.
    """
    values: dict[str, Any] = {}
    problems: list[str] = []
    registered = _DECLARED_SPECS.setdefault(node, {})
    for spec in specs:
        registered[spec.name] = spec
        override = node._parameter_overrides.get(spec.name)
        if override is not None:
            # Checked here rather than by rclpy, whose message ("Min: 0.0") contradicts
            # the physics' own ("must be > 0").
            problem = spec.check(override.value)
            if problem is not None:
                problems.append(problem)
                continue
        descriptor = spec.descriptor()
        if isinstance(spec.default, float):
            # Let a YAML integer (``dt_s: 1``) stand for the float it means.
            descriptor.dynamic_typing = True
        try:
            parameter = node.declare_parameter(spec.name, spec.default, descriptor)
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            # rclpy checked the override against the descriptor's range or type.
            problems.append(f'{spec.name}: {exc}')
            continue
        value = spec.coerce(parameter.value)
        problem = spec.check(value)
        if problem is not None:
            problems.append(problem)
        values[spec.name] = value
    if problems:
        raise SlungSimError(f'{node.get_name()}: rejected parameters: ' + '; '.join(problems))
    return values


#: The specs each node declared through :func:`declare_parameters`, for the type check
#: of :func:`reject_unknown_parameters`.
_DECLARED_SPECS: weakref.WeakKeyDictionary[Node, dict[str, ParameterSpec]] = \
    weakref.WeakKeyDictionary()

#: The defaults standing for each rclpy ParameterType, for the parameters declared
#: without a ParameterSpec (``use_sim_time``, string arrays).
_TYPE_EXAMPLES: dict[int, Any] = {
    ParameterType.PARAMETER_BOOL: False, ParameterType.PARAMETER_INTEGER: 0,
    ParameterType.PARAMETER_DOUBLE: 0.0, ParameterType.PARAMETER_STRING: '',
    ParameterType.PARAMETER_BOOL_ARRAY: [False], ParameterType.PARAMETER_INTEGER_ARRAY: [0],
    ParameterType.PARAMETER_DOUBLE_ARRAY: [0.0], ParameterType.PARAMETER_STRING_ARRAY: [''],
    ParameterType.PARAMETER_BYTE_ARRAY: []}


def shared_parameter_names() -> frozenset[str]:
    """Names a node accepts from a wildcard (``/**``) section without declaring them:
    the presets' physics set, the yaw and pitch sets and ``preset``, which a case file
    shares between the simulator and wall_aero (and which, say, the monitor has no use for)."""
    from slung_sim.physics import presets
    from slung_sim.physics.spatial.parameters import PITCH_PARAMETERS
    from slung_sim.physics.yaw.parameters import YAW_PARAMETER_NAMES

    return frozenset(presets.PARAMETER_NAMES) | frozenset(YAW_PARAMETER_NAMES) \
        | frozenset(PITCH_PARAMETERS) | {PRESET_SPEC.name}


def reject_unknown_parameters(node: Node, argv: Sequence[str]) -> list[str]:
    """Refuse every command-line value the node cannot take; the one check of all nodes.

    rclpy drops a value for a name the node never declares, and a wrong-typed ``-p``
    over a value a parameter file also sets, without a word. This reads each value
    given by ``-p`` and ``--params-file`` (``ros_arguments.parameter_overrides``) and
    refuses

    - a name the node has not declared (``use_sim_time`` and the rest of rclpy's are
      declared), naming the nearest declared one; from a wildcard section (``/**``) the
      shared physics set (:func:`shared_parameter_names`) is accepted too;
    - a value whose type is not the parameter's (an integer for a float is accepted).

    Sections for other nodes (``/monitor:`` given to wall_aero) do not apply, as in rcl.

    Parameters
    ----------
    node : Node
        The node, after its constructor declared its parameters.
    argv : sequence of str
        The process' command line.

    Returns
    -------
    list of str
        The shared names from wildcard sections the node does not use (not an error).

    Raises
    ------
    SlungSimError
        One line naming every refused value, its source and the nearest known name.
    """
    declared = set(node.list_parameters([], 0).names)
    shared = shared_parameter_names()
    problems: list[str] = []
    unused: list[str] = []
    registered = _DECLARED_SPECS.get(node, {})
    for override in parameter_overrides(argv, node.get_fully_qualified_name()):
        name = override.name
        if name not in declared:
            if override.shared and name in shared:
                unused.append(name)
                continue
            nearest = difflib.get_close_matches(name, sorted(declared), n=1, cutoff=0.6)
            hint = f"; did you mean '{nearest[0]}'?" if nearest else ''
            problem: str | None = f"unknown parameter '{name}' (from {override.source}{hint})"
        else:
            spec = registered.get(name)
            if spec is not None:
                problem = spec.type_problem(override.value)
            else:
                kind = node.describe_parameter(name).type
                example = _TYPE_EXAMPLES.get(kind)
                problem = (None if example is None
                           else value_type_problem(name, example, override.value))
            if problem is not None:
                problem = f'{problem} (from {override.source})'
        if problem is not None and problem not in problems:
            problems.append(problem)
    if problems:
        raise SlungSimError(f'{node.get_name()}: rejected parameters: ' + '; '.join(problems))
    return sorted(set(unused))


#: The process' command line, set by the runner before the node is built.
_COMMAND_LINE: list[str] = []
#: Nodes whose command-line values were already checked.
_CHECKED: weakref.WeakSet[Node] = weakref.WeakSet()


def use_command_line(argv: Sequence[str]) -> None:
    """Tell :func:`refuse_undeclared` the process' command line (the runner does)."""
    _COMMAND_LINE[:] = list(argv)


def refuse_undeclared(node: Node) -> None:
    """Run :func:`reject_unknown_parameters` once per node, on the runner's command line.

    The runner calls it after the constructor. A node that acts on its parameters inside
    the constructor (opens a port, a video or a bag) calls it itself once it has declared
    everything, so a misspelt name is refused before the default is acted on. The shared
    names of a wildcard section that the node does not use are logged, not refused.
    """
    if node in _CHECKED:
        return
    _CHECKED.add(node)
    unused = reject_unknown_parameters(node, _COMMAND_LINE)
    if unused:
        node.get_logger().info(
            f'not used by {node.get_name()}: {len(unused)} shared physics parameter(s) '
            f'of a wildcard (/**) section ({", ".join(unused)})')


def install_validation(node: Node, specs: Sequence[ParameterSpec],
                       current: Callable[[], Mapping[str, Any]],
                       check_consistency: Callable[[dict[str, Any]], str | None],
                       apply: Callable[[dict[str, Any]], None]) -> None:
    """Validate runtime parameter changes and apply the accepted ones.

    Parameters
    ----------
    node : Node
    specs : sequence of ParameterSpec
        The node's table; parameters not in it are left to rclpy.
    current : callable
        Returns the values in force, by name.
    check_consistency : callable
        Given the full set of values after the change, returns why it is inconsistent
        (e.g. the physics' own validation message) or None.
    apply : callable
        Called with the full set of accepted values (the changed ones merged in).
    """
    by_name = {spec.name: spec for spec in specs}

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        changed: dict[str, Any] = {}
        reasons: list[str] = []
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            if spec is None:
                continue
            value = spec.coerce(parameter.value)
            problem = spec.check(value)
            if problem is not None:
                reasons.append(problem)
            changed[parameter.name] = value
        if not reasons and changed:
            merged = {**current(), **changed}
            problem = check_consistency(merged)
            if problem is not None:
                reasons.append(problem)
            else:
                apply(merged)
        if reasons:
            reason = '; '.join(reasons)
            node.get_logger().warning(f'rejected parameter change: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def rejection_reason(build: Callable[[Mapping[str, Any]], Any],
                     values: Mapping[str, Any]) -> str | None:
    """Why ``build(values)`` (a pure module's validating constructor, such as
    ``ExperimentConfig.from_parameters``) refuses ``values``, or None if it accepts them."""
    try:
        build(values)
    except SlungSimError as exc:
        return str(exc)
    return None


def parameter_values(node: Node, names: Iterable[str]) -> dict[str, Any]:
    """The current values of ``names`` on ``node``, by name."""
    return {name: node.get_parameter(name).value for name in names}


#: Physics parameters a node may change while running (the rest are structural and
#: read-only): the yaw stand-in's settings, the damper and the run length. They only
#: change what the stepper does from the next step on, never the geometry wall_aero
#: shares with the simulator.
RUNTIME_PHYSICS_PARAMETERS: tuple[str, ...] = (
    'forcing_amplitude_n', 'forcing_frequency_rad_s', 'forcing_phase_rad',
    'forcing_gain_s', 'damping_n_m_s_per_rad', 'duration_s')

def physics_parameter_descriptions() -> dict[str, str]:
    """Each physics parameter's description with its unit, from the presets' table.

    ``slung_sim.physics.presets`` documents every parameter once, in the table of its
    module docstring; this reads that table rather than keeping a second copy.
    """
    from slung_sim.physics import presets
    descriptions: dict[str, str] = {}
    current: str | None = None
    for line in (presets.__doc__ or '').splitlines():
        stripped = line.strip()
        if stripped.startswith('``') and '``' in stripped[2:]:
            name, _, text = stripped[2:].partition('``')
            if name in presets.PARAMETER_NAMES and name not in descriptions:
                current = name
                descriptions[name] = text.strip()
                continue
        if current is not None and line.startswith(' ') and stripped \
                and not stripped.startswith('='):
            descriptions[current] += ' ' + stripped
        else:
            current = None
    return descriptions


def physics_parameter_specs(defaults: Mapping[str, Any]) -> list[ParameterSpec]:
    """Specs of every physics parameter (``presets.PARAMETER_NAMES``), in file order.

    Parameters
    ----------
    defaults : mapping
        Default value of each parameter (a preset's values); a params file or ``-p``
        overrides them.
    """
    from slung_sim.physics import presets
    descriptions = physics_parameter_descriptions()
    choices = {'forcing': tuple(presets.FORCING_NAMES)}
    bounded = set(presets.POSITIVE_PARAMETERS) | set(presets.NON_NEGATIVE_PARAMETERS)
    specs = []
    for name in presets.PARAMETER_NAMES:
        default = defaults[name]
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            default = float(default)
        specs.append(ParameterSpec(
            name=name, default=default,
            description=descriptions.get(name, f'{name} (see slung_sim.physics.presets)'),
            read_only=name not in RUNTIME_PHYSICS_PARAMETERS,
            # ExperimentConfig's own bounds, so the range message is its message.
            minimum=0.0 if name in bounded else None,
            exclusive_minimum=name in presets.POSITIVE_PARAMETERS,
            choices=choices.get(name, ())))
    return specs


#: The parameter naming the preset whose values are the physics defaults.
PRESET_SPEC = ParameterSpec(
    name='preset', default='conex_42in', read_only=True,
    description=('Preset (config/<preset>.yaml) whose values are the defaults of the '
                 'physics parameters, or "none" for the built-in defaults '
                 '(ExperimentConfig()); a --params-file or -p overrides any of them.'))

#: The ``preset`` value that means the built-in defaults.
NO_PRESET: str = 'none'


def declare_physics_parameters(node: Node) -> dict[str, Any]:
    """Declare ``preset`` and every physics parameter; return the physics values.

    The defaults come from the preset named by the ``preset`` parameter, so
    ``--ros-args -p preset:=conex_harper_7x9`` alone selects a configuration and
    ``--params-file case4.yaml`` on top changes only what that file names.

    Raises
    ------
    SlungSimError
        If the preset is missing, a value is out of range, or the set is inconsistent
        (``ExperimentConfig.from_parameters``' reason).
    """
    from slung_sim.physics import presets
    preset = declare_parameters(node, [PRESET_SPEC])['preset']
    defaults = dict(presets.ExperimentConfig().to_parameters())
    if preset and preset != NO_PRESET:
        defaults.update(presets.load_parameter_file(presets.preset_path(preset)))
    values = declare_parameters(node, physics_parameter_specs(defaults))
    return values


def numpydoc_attribute_descriptions(cls: type) -> dict[str, str]:
    """``{name: description}`` from the ``Attributes`` section of a numpydoc docstring.

    Lets a node declare a pure module's dataclass fields as parameters with the
    descriptions (and units) that module documents, without a second copy.
    """
    descriptions: dict[str, str] = {}
    lines = (cls.__doc__ or '').splitlines()
    in_section = False
    names: list[str] = []
    for index, line in enumerate(lines):
        stripped = line.strip()
        if stripped == 'Attributes' and index + 1 < len(lines) \
                and lines[index + 1].strip().startswith('---'):
            in_section = True
            continue
        if not in_section or stripped.startswith('---'):
            continue
        if stripped and not line.startswith(' ' * 8) and ' : ' in stripped:
            names = [name.strip() for name in stripped.split(' : ')[0].split(',')]
            for name in names:
                descriptions[name] = ''
        elif stripped and names and line.startswith(' ' * 8):
            for name in names:
                descriptions[name] = (descriptions[name] + ' ' + stripped).strip()
        elif stripped and not line.startswith(' ' * 4):
            break
    return descriptions


def dataclass_parameter_specs(cls: type, defaults: Any, read_only: bool = False,
                              minimums: Mapping[str, float] | None = None,
                              exclusive_minimums: Collection[str] = (),
                              ) -> list[ParameterSpec]:
    """Specs for every field of a (frozen) dataclass of flat, unit-named settings.

    Parameters
    ----------
    cls : dataclass type
        E.g. ``monitor.divergence.DetectorConfig``; its numpydoc ``Attributes`` give
        the descriptions.
    defaults : instance of cls
        Default values.
    read_only : bool
        Whether the parameters are structural.
    minimums : mapping, optional
        Descriptor minimum of some fields (the dataclass' own validation decides).
    exclusive_minimums : collection of str
        The fields whose value must be above their minimum, not merely at it (so the
        refusal says ``must be > 0`` for -1 and for 0 alike, as the dataclass does).
    """
    from dataclasses import fields

    descriptions = numpydoc_attribute_descriptions(cls)
    return [ParameterSpec(name=f.name, default=getattr(defaults, f.name),
                          description=descriptions.get(f.name, f.name),
                          read_only=read_only,
                          minimum=(minimums or {}).get(f.name),
                          exclusive_minimum=f.name in exclusive_minimums)
            for f in fields(cls)]
