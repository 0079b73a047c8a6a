# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Declare ROS parameters from the configuration schema, and read them back validated.

A node names its sections; every field becomes ``section.key`` with a descriptor (unit,
description, range, read-only) and the default file's value as default, and comes back
through the schema's checks, so a node and the core reject the same values alike
(docs/parameters.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import dataclasses
import math
from typing import Any, TypeVar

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

from quadfloat_ros.params import (
    Config,
    ConfigError,
    ParamSpec,
    build_section,
    check_value,
    default_parameters,
    section_specs,
)
from quadfloat_ros.params.doc import range_text

S = TypeVar('S')

#: ROS type of each kind of schema field (the field annotations of the params sections).
_ROS_TYPES = {
    'str': ParameterType.PARAMETER_STRING,
    'bool': ParameterType.PARAMETER_BOOL,
    'int': ParameterType.PARAMETER_INTEGER,
    'float': ParameterType.PARAMETER_DOUBLE,
    'tuple': ParameterType.PARAMETER_DOUBLE_ARRAY,
}
_INT64 = (-(2**63), 2**63 - 1)


def ros_type(f: dataclasses.Field) -> int:
    """The ``ParameterType`` of a schema field: string, bool, integer, double or doubles.

    :raises TypeError: a field annotation the schema does not use.
    """
    kind = f.type if isinstance(f.type, str) else getattr(f.type, '__name__', str(f.type))
    kind = kind.removesuffix(' | None')  # optional: the same ROS type
    try:
        return _ROS_TYPES[kind.split('[')[0]]
    except KeyError:
        raise TypeError(f'{f.name}: no ROS parameter type for the annotation {kind!r}') from None


def _descriptor(spec: ParamSpec, kind: int) -> ParameterDescriptor:
    """Description, type, range and read-only flag of one schema parameter."""
    rules = [r for r in (range_text(spec), f'{spec.length} elements' if spec.length else '') if r]
    descriptor = ParameterDescriptor(
        description=f'{spec.doc} [{spec.unit}]',
        type=kind,
        read_only=spec.read_only,
        dynamic_typing=False,
        additional_constraints='; '.join(rules),
    )
    bounded = spec.min is not None or spec.max is not None
    if bounded and kind in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE_ARRAY):
        # ROS ranges are inclusive: an exclusive bound is the next double past it.
        low = (
            -math.inf
            if spec.min is None
            else (math.nextafter(spec.min, math.inf) if spec.min_exclusive else float(spec.min))
        )
        high = math.inf if spec.max is None else float(spec.max)
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=low, to_value=high, step=0.0)
        ]
    elif bounded and kind == ParameterType.PARAMETER_INTEGER:
        low = (
            _INT64[0]
            if spec.min is None
            else math.floor(spec.min) + 1
            if spec.min_exclusive
            else math.ceil(spec.min)
        )
        high = _INT64[1] if spec.max is None else math.floor(spec.max)
        descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
    return descriptor


def as_ros_type(value: Any, kind: int) -> Any:
    """``value`` as ``kind`` takes it where YAML wrote it otherwise, else unchanged.

    YAML (and ``-p``) write ``1`` for the double 1.0 and ``[0, 0, 0]`` for a list of
    doubles; a string array may be given as one string.  Nothing else is converted: a
    value of another type stays as it is, for the schema to reject by name.
    """
    number = (int, float)
    if (
        kind == ParameterType.PARAMETER_DOUBLE
        and isinstance(value, int)
        and not isinstance(value, bool)
    ):
        return float(value)
    if (
        kind == ParameterType.PARAMETER_DOUBLE_ARRAY
        and isinstance(value, (list, tuple))
        and all(isinstance(v, number) and not isinstance(v, bool) for v in value)
    ):
        return [float(v) for v in value]
    if kind == ParameterType.PARAMETER_STRING_ARRAY:
        if isinstance(value, str):
            return [value] if value else []
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return list(value)
    if isinstance(value, tuple):
        return list(value)
    return value


def declare_typed(
    node: Node,
    name: str,
    default: Any,
    descriptor: ParameterDescriptor,
    check: Callable[[Any], Any] | None = None,
) -> Any:
    """Declare a statically typed parameter (``descriptor.type``); return its value.

    An override (parameters file, ``-p``, ``parameter_overrides``) that YAML wrote as
    another type of the same value (``1`` for a double, see :func:`as_ros_type`) is
    taken as the declared type.  One that is of a wrong type or out of the descriptor's
    range is given to ``check``, whose ConfigError names the rule; without ``check``
    (or if it passes it) the message is rclpy's.

    :param default: the value without an override, or ``None`` (the parameter is then
        declared with its type and no value).
    :param descriptor: its ``type`` is the parameter's; when not set, the default's.
    :raises ConfigError: naming the parameter and its value.
    :raises ValueError: no type given and none to infer (no default, an empty list).
    """
    kind = descriptor.type
    if kind == ParameterType.PARAMETER_NOT_SET:
        if default is None or (isinstance(default, (list, tuple)) and not default):
            raise ValueError(f'{name}: give the type of a parameter without a default')
        kind = Parameter.Type.from_parameter_value(as_ros_type(default, kind)).value
        descriptor = _copy(descriptor)
        descriptor.type = kind
    elif isinstance(default, (list, tuple)) and not default:
        default = None  # rclpy would take [] for a byte array: declare the type alone
    initial = as_ros_type(default, kind) if default is not None else Parameter.Type(kind)
    try:
        return node.declare_parameter(name, initial, _copy(descriptor)).value
    except (InvalidParameterTypeException, InvalidParameterValueException):
        pass
    # Read the override as it was written (a probe declaration of any type, taken back
    # at once), convert what YAML wrote otherwise, check, declare it with its real type.
    raw = node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True)).value
    node.undeclare_parameter(name)
    value = as_ros_type(raw, kind)
    if check is not None:
        value = as_ros_type(check(value), kind)
    try:
        return node.declare_parameter(name, value, _copy(descriptor), ignore_override=True).value
    except (InvalidParameterTypeException, InvalidParameterValueException, TypeError) as exc:
        raise ConfigError(f'{name} = {raw!r}: {exc}') from None


def _copy(descriptor: ParameterDescriptor) -> ParameterDescriptor:
    # rclpy writes the name (and the inferred type) into the descriptor it is given.
    return ParameterDescriptor(
        name=descriptor.name,
        type=descriptor.type,
        description=descriptor.description,
        additional_constraints=descriptor.additional_constraints,
        read_only=descriptor.read_only,
        dynamic_typing=descriptor.dynamic_typing,
        floating_point_range=list(descriptor.floating_point_range),
        integer_range=list(descriptor.integer_range),
    )


def declare_section(
    node: Node, section_cls: type[S], section: str, defaults: Mapping[str, Any] | None = None
) -> S:
    """Declare every field of a section as ``section.key`` and return the validated values.

    Each parameter is declared with its real type, its range and read-only flag from the
    schema (:func:`_descriptor`).

    :param defaults: ``{key: value}`` of the section in the default configuration file;
        a key it lacks takes the schema's default (none for a required key, which must
        then come from a parameters file).
    :raises ConfigError: naming the parameter, its value and the rule.
    """
    schema = {
        f.name: f.default
        if f.default is not dataclasses.MISSING
        else (f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        for f in dataclasses.fields(section_cls)  # type: ignore[arg-type]
    }
    given = defaults if isinstance(defaults, Mapping) else {}
    raw: dict[str, Any] = {}
    for name, (f, spec) in section_specs(section_cls).items():
        full = f'{section}.{name}'
        kind = ros_type(f)
        default = given[name] if given.get(name) is not None else schema[name]
        if default is not None:
            # The default file's own value must be of the schema's type, or nothing could
            # be declared with that type.
            default = check_value(section_cls, section, name, as_ros_type(default, kind))

        def check(v: Any, n: str = name) -> Any:
            return check_value(section_cls, section, n, v)

        value = declare_typed(node, full, default, _descriptor(spec, kind), check=check)
        if value is None:
            continue  # reported as missing by build_section
        raw[name] = (
            list(value)
            if isinstance(value, (list, tuple)) or type(value).__name__ == 'array'
            else value
        )
    return build_section(section_cls, raw, section)


def declare_config(node: Node, sections: list[str]) -> dict[str, Any]:
    """Declare several sections; return ``{section: validated dataclass}``.

    The defaults come from the package's default configuration file, which the node's
    log names, with the parameters that differ from it (set by a parameters file or
    ``-p``).  A run-time change written as an integer for a double (``ros2 param set
    /controller controller.kp_y 1``) is taken as the double.
    """
    path, defaults = default_parameters()
    classes = Config.sections()
    built = {
        name: declare_section(node, classes[name], name, defaults.get(name)) for name in sections
    }
    kinds = {
        f'{name}.{f.name}': ros_type(f)
        for name in sections
        for f in dataclasses.fields(classes[name])
    }
    node.add_pre_set_parameters_callback(lambda params: _as_declared(params, kinds))
    changed = [
        f'{name}.{key}'
        for name in sections
        for key, value in dataclasses.asdict(built[name]).items()
        if _differs(value, (defaults.get(name) or {}).get(key, value))
    ]
    node.get_logger().info(
        f'default parameters: {path}'
        + (f'; set otherwise: {", ".join(changed)}' if changed else '')
    )
    return built


def _as_declared(params: Sequence[Parameter], kinds: Mapping[str, int]) -> list[Parameter]:
    out = []
    for p in params:
        kind = kinds.get(p.name)
        value = as_ros_type(p.value, kind) if kind is not None else p.value
        out.append(Parameter(p.name, value=value) if value is not p.value else p)
    return out


def _differs(value: Any, default: Any) -> bool:
    if isinstance(value, (list, tuple)) and isinstance(default, (list, tuple)):
        return len(value) != len(default) or any(_differs(a, b) for a, b in zip(value, default))
    return bool(value != default)


def on_section_change(
    node: Node, section: str, current: Callable[[], Any], apply: Callable[[Any], None]
) -> None:
    """Let run-time changes of ``section.*`` through only when the schema accepts them.

    :param current: returns the section's dataclass now in use.
    :param apply: called with the new, validated dataclass once accepted.
    """
    prefix = section + '.'

    def _callback(params: list[Parameter]) -> SetParametersResult:
        changes = {p.name[len(prefix) :]: p.value for p in params if p.name.startswith(prefix)}
        if not changes:
            return SetParametersResult(successful=True)
        merged = dataclasses.asdict(current())
        merged.update(
            {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in changes.items()}
        )
        try:
            new = build_section(type(current()), merged, section)
        except ConfigError as exc:
            node.get_logger().warning(f'rejected parameter change: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        apply(new)
        node.get_logger().info(
            'parameters changed: ' + ', '.join(f'{prefix}{k}={v}' for k, v in changes.items())
        )
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_callback)


def as_mapping(section_obj: Any) -> Mapping[str, Any]:
    """Return a section dataclass as a plain mapping (for logging and tests)."""
    return dataclasses.asdict(section_obj)


__all__ = [
    'declare_section',
    'declare_config',
    'declare_typed',
    'on_section_change',
    'as_mapping',
    'as_ros_type',
    'ros_type',
]
