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

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                ParameterDescriptor, SetParametersResult)
from rclpy.exceptions import (InvalidParameterTypeException,
                               InvalidParameterValueException)
from rclpy.node import Node
from rclpy.parameter import Parameter

from slung_sim.errors import SlungSimError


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
        Inclusive range for int and float parameters.
    choices : tuple of str
        Allowed values of a string parameter (empty: any).
    """

    name: str
    default: Any
    description: str
    read_only: bool = False
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    choices: tuple[str, ...] = ()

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

    def check(self, value: Any) -> Optional[str]:
        """Why ``value`` is not acceptable for this parameter, or None if it is."""
        expected = type(self.default)
        value = self.coerce(value)
        if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
            return (f'{self.name}={value!r}: expected a {expected.__name__}, '
                    f'got a {type(value).__name__}')
        if expected is float and math.isnan(value):
            return f'{self.name}={value!r}: must be a number, not NaN'
        if self.minimum is not None and value < self.minimum:
            return f'{self.name}={value!r}: below the minimum {self.minimum!r}'
        if self.maximum is not None and value > self.maximum:
            return f'{self.name}={value!r}: above the maximum {self.maximum!r}'
        if self.choices and value not in self.choices:
            return f'{self.name}={value!r}: must be one of {", ".join(self.choices)}'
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
    for spec in specs:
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


def install_validation(node: Node, specs: Sequence[ParameterSpec],
                       current: Callable[[], Mapping[str, Any]],
                       check_consistency: Callable[[dict[str, Any]], Optional[str]],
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
                     values: Mapping[str, Any]) -> Optional[str]:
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

#: Physics parameters that are never negative (the descriptor's range; the exact rules,
#: strict or not, are ExperimentConfig.from_parameters').
_NON_NEGATIVE_PHYSICS_PARAMETERS: frozenset[str] = frozenset((
    'box_length_m', 'box_width_m', 'box_height_m', 'mass_kg', 'sling_length_m',
    'inertia_about_pivot_kg_m2', 'damping_n_m_s_per_rad', 'gravity_m_s2', 'tunnel_width_m',
    'tunnel_height_m', 'freestream_speed_m_s', 'air_density_kg_m3', 'equivalent_radius_m',
    'forcing_frequency_rad_s', 'dt_s', 'duration_s'))


def physics_parameter_descriptions() -> dict[str, str]:
    """Each physics parameter's description with its unit, from the presets' table.

    ``slung_sim.physics.presets`` documents every parameter once, in the table of its
    module docstring; this reads that table rather than keeping a second copy.
    """
    from slung_sim.physics import presets

    descriptions: dict[str, str] = {}
    current: Optional[str] = None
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
    specs = []
    for name in presets.PARAMETER_NAMES:
        default = defaults[name]
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            default = float(default)
        specs.append(ParameterSpec(
            name=name, default=default,
            description=descriptions.get(name, f'{name} (see slung_sim.physics.presets)'),
            read_only=name not in RUNTIME_PHYSICS_PARAMETERS,
            minimum=0.0 if name in _NON_NEGATIVE_PHYSICS_PARAMETERS else None,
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
                              minimums: Optional[Mapping[str, float]] = None,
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
    """
    from dataclasses import fields

    descriptions = numpydoc_attribute_descriptions(cls)
    return [ParameterSpec(name=f.name, default=getattr(defaults, f.name),
                          description=descriptions.get(f.name, f.name),
                          read_only=read_only,
                          minimum=(minimums or {}).get(f.name))
            for f in fields(cls)]
