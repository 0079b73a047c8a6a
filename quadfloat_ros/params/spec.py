# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""How a configuration section is declared and checked: :func:`param`, :func:`build_section`.

A field is declared with its unit, one-line meaning and range; :func:`build_section`
checks raw values against them and raises :class:`ConfigError` naming the key, value and
rule.  The sections are in the modules beside it; :mod:`quadfloat_ros.params` is the face.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any, TypeVar

from quadfloat_ros.params.errors import ConfigError, MissingKeyError


@dataclass(frozen=True)
class ParamSpec:
    """Schema of one parameter: unit, description and the rules its value obeys."""

    unit: str
    doc: str
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    optional: bool = False
    read_only: bool = True


def param(
    default: Any = dataclasses.MISSING,
    *,
    unit: str,
    doc: str,
    min: float | None = None,
    max: float | None = None,
    min_exclusive: bool = False,
    choices: Sequence[str] | None = None,
    length: int | None = None,
    optional: bool = False,
    read_only: bool = True,
) -> Any:
    """Declare a configuration field with its unit, description and range.

    :param default: default value; omit it to make the key required in the YAML file.
    :param unit: SI unit, or ``'-'`` for dimensionless values and choices.
    :param doc: one line: what the value is and where it comes from.
    :param min: lower bound (inclusive unless ``min_exclusive``).
    :param max: upper bound (inclusive).
    :param choices: allowed strings for a string parameter.
    :param length: required length of a list parameter.
    :param optional: ``None`` is allowed (the value is then derived).
    :param read_only: ``False`` for parameters a node lets you change at run time.
    """
    spec = ParamSpec(
        unit=unit,
        doc=doc,
        min=min,
        max=max,
        min_exclusive=min_exclusive,
        choices=tuple(choices) if choices is not None else None,
        length=length,
        optional=optional,
        read_only=read_only,
    )
    if isinstance(default, list):
        tup = tuple(default)
        return field(default_factory=lambda: tup, metadata={'spec': spec})
    return field(default=default, metadata={'spec': spec})


S = TypeVar('S')


def section_specs(cls: type[Any]) -> Mapping[str, tuple[dataclasses.Field, ParamSpec]]:
    """Return ``{name: (field, spec)}`` of a section dataclass, in declaration order."""
    return {f.name: (f, f.metadata['spec']) for f in dataclasses.fields(cls)}


def _check_number(key: str, value: Any, spec: ParamSpec) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{key} = {value!r}: must be a number in {spec.unit}')
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f'{key} = {value!r}: must be finite')
    if spec.min is not None:
        if spec.min_exclusive and not v > spec.min:
            raise ConfigError(f'{key} = {value!r}: must be > {spec.min} {spec.unit}')
        if not spec.min_exclusive and not v >= spec.min:
            raise ConfigError(f'{key} = {value!r}: must be >= {spec.min} {spec.unit}')
    if spec.max is not None and not v <= spec.max:
        raise ConfigError(f'{key} = {value!r}: must be <= {spec.max} {spec.unit}')
    return v


def _coerce(key: str, value: Any, f: dataclasses.Field, spec: ParamSpec) -> Any:
    if value is None:
        if spec.optional:
            return None
        raise ConfigError(f'{key} = None: a value is required')
    kind = f.type if isinstance(f.type, str) else getattr(f.type, '__name__', str(f.type))
    if 'str' in kind:
        if not isinstance(value, str):
            raise ConfigError(f'{key} = {value!r}: must be a string')
        if spec.choices is not None and value not in spec.choices:
            raise ConfigError(f'{key} = {value!r}: must be one of {", ".join(spec.choices)}')
        return value
    if 'bool' in kind:
        if not isinstance(value, bool):
            raise ConfigError(f'{key} = {value!r}: must be true or false')
        return value
    if 'tuple' in kind:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f'{key} = {value!r}: must be a list of numbers')
        if spec.length is not None and len(value) != spec.length:
            raise ConfigError(f'{key} = {value!r}: must have {spec.length} elements')
        kinds = {type(v) for v in value}
        if kinds == {int, float}:
            # rcl's parameters-file parser refuses a sequence of mixed types.
            raise ConfigError(
                f'{key} = {value!r}: mixes integers and decimals, which ROS 2 refuses in a '
                'parameters file; write every element with a decimal point (6.0, not 6)'
            )
        return tuple(_check_number(f'{key}[{i}]', v, spec) for i, v in enumerate(value))
    if 'int' in kind and 'float' not in kind:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{key} = {value!r}: must be an integer')
        _check_number(key, value, spec)
        return int(value)
    return _check_number(key, value, spec)


def build_section(cls: type[S], raw: Mapping[str, Any], section: str) -> S:
    """Validate ``raw`` against the schema of ``cls`` and return the frozen section.

    :param cls: a section dataclass declared with :func:`param` fields.
    :param raw: key/value mapping, e.g. one section of the YAML file.
    :param section: the section's name, used in error messages.
    :raises ConfigError: on a missing, unknown or invalid key.
    """
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{section}: must be a mapping of key: value, got {raw!r}')
    specs = section_specs(cls)
    unknown = sorted(set(raw) - set(specs))
    if unknown:
        raise ConfigError(f'{section}.{unknown[0]}: unknown key (known keys: {", ".join(specs)})')
    values = {}
    for name, (f, spec) in specs.items():
        key = f'{section}.{name}'
        if name in raw:
            values[name] = _coerce(key, raw[name], f, spec)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise MissingKeyError(f'{key}: missing (required, {spec.unit}: {spec.doc})')
    return cls(**values)


def check_value(cls: type[Any], section: str, name: str, value: Any) -> Any:
    """Validate one key of a section against its schema and return the value as typed.

    The rules that span keys (``__post_init__``) are :func:`build_section`'s.

    :raises ConfigError: an unknown key, or a value of the wrong type or out of range,
        with the message :func:`build_section` gives.
    """
    specs = section_specs(cls)
    if name not in specs:
        raise ConfigError(f'{section}.{name}: unknown key (known keys: {", ".join(specs)})')
    f, spec = specs[name]
    return _coerce(f'{section}.{name}', value, f, spec)


def require(ok: bool, key: str, value: Any, rule: str) -> None:
    """Raise :class:`ConfigError` naming ``key``, ``value`` and ``rule`` unless ``ok``."""
    if not ok:
        raise ConfigError(f'{key} = {value!r}: {rule}')


# --------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------
