# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a node offers, read from its code: topics, message types, parameters.

Read, never run, so that ``--help`` cannot drift from the node
(:mod:`quadfloat_ros.nodes.node_help` prints it).  Not the parameters' schema
(:mod:`quadfloat_ros.params`).
"""

from __future__ import annotations

import ast
import builtins
from collections.abc import Iterator, Mapping, Sequence
import dataclasses
from dataclasses import dataclass
import importlib
import inspect
import sys
from typing import Any

from quadfloat_ros.params import Config, ConfigError, default_parameters, section_specs
from quadfloat_ros.params.doc import range_text

__all__ = [
    'Topic',
    'NodeParameter',
    'NodeInterface',
    'describe_node',
    'node_class',
]


@dataclass(frozen=True)
class Topic:
    """One publisher or subscription of a node.

    :ivar direction: ``'publishes'`` or ``'subscribes'``.
    :ivar name: the topic as the node names it (relative names follow the namespace);
        ``None`` when chosen at run time.
    :ivar msg_type: e.g. ``sensor_msgs/msg/Imu``; ``None`` when chosen at run time.
    :ivar conditional: created only in some configurations (under an ``if``).
    """

    direction: str
    name: str | None
    msg_type: str | None
    conditional: bool = False


@dataclass(frozen=True)
class NodeParameter:
    """One ROS parameter a node declares.

    :ivar name: e.g. ``controller.kp_y`` or ``stats_path``.
    :ivar default: the value without a parameters file, as text (``None``: required).
    :ivar unit: SI unit, ``''`` when none is known or it is dimensionless.
    :ivar range: allowed values, as text (``''``: any).
    :ivar run_time: may be changed while the node runs.
    :ivar meaning: one line.
    """

    name: str
    default: str | None
    unit: str
    range: str
    run_time: bool
    meaning: str


@dataclass(frozen=True)
class NodeInterface:
    """Topics and parameters of one node executable."""

    name: str
    summary: str
    topics: tuple[Topic, ...]
    parameters: tuple[NodeParameter, ...]


def _value_text(v: Any) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f'{v:g}'
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_value_text(x) for x in v) + ']'
    return str(v)


def _msg_type_name(cls: Any) -> str | None:
    module = getattr(cls, '__module__', '')
    if not isinstance(cls, type) or '.msg' not in module:
        return None
    return f'{module.split(".")[0]}/msg/{cls.__name__}'


# ----------------------------------------------------------------------------- source
class _Unknown(Exception):
    """An expression that depends on run-time values."""


_SAFE_CALLS = {'list', 'tuple', 'float', 'int', 'str', 'sorted'}


def _evaluate(expr: ast.expr, names: Mapping[str, Any]) -> Any:
    """Evaluate an expression built of constants and the module's names only.

    :raises _Unknown: it needs anything else (``self``, a local, a call with effects).
    """
    for sub in ast.walk(expr):
        if isinstance(sub, ast.Name) and sub.id not in names and sub.id not in _SAFE_CALLS:
            raise _Unknown(sub.id)
        if isinstance(sub, ast.Call):
            func = sub.func
            if not (
                (isinstance(func, ast.Name) and func.id in _SAFE_CALLS)
                or (isinstance(func, ast.Attribute) and func.attr == 'join')
            ):
                raise _Unknown(ast.unparse(func))
        if isinstance(sub, (ast.Lambda, ast.NamedExpr, ast.Await, ast.Yield)):
            raise _Unknown(type(sub).__name__)
    try:
        return eval(
            compile(ast.Expression(expr), '<node source>', 'eval'),
            {'__builtins__': builtins},
            dict(names),
        )
    except Exception as exc:
        raise _Unknown(str(exc)) from None


def _argument(call: ast.Call, index: int, keyword: str) -> ast.expr | None:
    if len(call.args) > index:
        return call.args[index]
    return next((k.value for k in call.keywords if k.arg == keyword), None)


#: The policies ``quadfloat_ros.ros.qos.OVERRIDABLE`` lets a parameters file change.
_OVERRIDABLE_POLICIES = ('history', 'depth', 'reliability', 'durability')


def _qos_override_parameters(direction: str, topic: str) -> list[NodeParameter]:
    """The ``qos_overrides.*`` parameters rclpy declares for ``qos_overriding_options``."""
    entity = 'publisher' if direction == 'publishes' else 'subscription'
    name = topic if topic.startswith('/') else f'/{topic}'
    return [
        NodeParameter(
            f'qos_overrides.{name}.{entity}.{policy}',
            "(the mode's profile)",
            '',
            '',
            False,
            f'{policy} of the {topic} {entity} (its full name: /NS/{topic.lstrip("/")} in '
            'a namespace); read at start',
        )
        for policy in _OVERRIDABLE_POLICIES
    ]


def _on_self(func: ast.expr) -> bool:
    """``self.x(...)`` or ``self._io.x(...)``: a call on the node or a node it owns."""
    value = func.value if isinstance(func, ast.Attribute) else None
    while isinstance(value, ast.Attribute):
        value = value.value
    return isinstance(value, ast.Name) and value.id == 'self'


def _calls(function: ast.FunctionDef) -> Iterator[tuple[ast.Call, bool]]:
    """Every call in a method, with whether it sits under an ``if``."""

    def walk(node: ast.AST, conditional: bool) -> Iterator[tuple[ast.Call, bool]]:
        for child in ast.iter_child_nodes(node):
            under = conditional or (
                isinstance(node, (ast.If, ast.IfExp)) and child is not getattr(node, 'test', None)
            )
            if isinstance(child, ast.Call):
                yield child, under
            yield from walk(child, under)

    yield from walk(function, False)


def _locals(function: ast.FunctionDef) -> dict[str, ast.expr]:
    """Plain ``name = expression`` assignments of a method (the last one wins)."""
    out: dict[str, ast.expr] = {}
    for sub in ast.walk(function):
        if (
            isinstance(sub, ast.Assign)
            and len(sub.targets) == 1
            and isinstance(sub.targets[0], ast.Name)
        ):
            out[sub.targets[0].id] = sub.value
    return out


def _declaration(call: ast.Call) -> int:
    """Where the name argument of a parameter declaration is, or -1 for another call.

    ``self.declare_parameter(name, value, descriptor)`` (0) or
    ``declare_typed(self, name, default, descriptor)`` of ``quadfloat_ros.params.ros`` (1).
    """
    f = call.func
    if isinstance(f, ast.Attribute) and f.attr == 'declare_parameter' and _on_self(f):
        return 0
    if (
        isinstance(f, ast.Name)
        and f.id == 'declare_typed'
        and call.args
        and isinstance(call.args[0], ast.Name)
        and call.args[0].id == 'self'
    ):
        return 1
    return -1


class _NodeSource:
    """The class definition of a node and the names of its module."""

    def __init__(self, node_class: type) -> None:
        module = sys.modules[node_class.__module__]
        tree = ast.parse(inspect.getsource(module))
        found = [
            n
            for n in ast.walk(tree)
            if isinstance(n, ast.ClassDef) and n.name == node_class.__name__
        ]
        if not found:
            raise LookupError(f'{node_class.__name__} not found in {module.__name__}')
        self.names: dict[str, Any] = dict(vars(module))
        self.methods = {f.name: f for f in found[0].body if isinstance(f, ast.FunctionDef)}

    def evaluate(
        self, expr: ast.expr | None, function: ast.FunctionDef, bound: Mapping[str, Any]
    ) -> Any:
        """Evaluate ``expr`` with the module's names, ``bound`` and the method's locals."""
        expr = self._resolve(expr, function, bound)
        if expr is None:
            raise _Unknown('missing')
        return _evaluate(expr, {**self.names, **bound})

    @staticmethod
    def _resolve(
        expr: ast.expr | None, function: ast.FunctionDef, bound: Mapping[str, Any]
    ) -> ast.expr | None:
        """Follow ``name = expression`` assignments of the method (not the bound names)."""
        local = _locals(function)
        seen = set()
        while (
            isinstance(expr, ast.Name)
            and expr.id not in bound
            and expr.id in local
            and expr.id not in seen
        ):
            seen.add(expr.id)
            expr = local[expr.id]
        return expr

    def descriptor(
        self, expr: ast.expr | None, function: ast.FunctionDef, bound: Mapping[str, Any]
    ) -> tuple[str, bool]:
        """Description and read-only flag of a ``ParameterDescriptor(...)`` argument.

        Only an explicit ``read_only=False`` makes a node parameter run-time.
        """
        expr = self._resolve(expr, function, bound)
        if not isinstance(expr, ast.Call):
            return '', True
        fields = {k.arg: k.value for k in expr.keywords}
        try:
            text = str(self.evaluate(fields.get('description'), function, bound))
        except _Unknown:
            text = ''
        try:
            read_only = bool(self.evaluate(fields.get('read_only'), function, bound))
        except _Unknown:
            # Not said: ROS would let it be set, but the node reads it at start only
            # unless it says otherwise (read_only=False).
            read_only = True
        return text, read_only


def _schema_parameters(sections: Sequence[str]) -> list[NodeParameter]:
    classes = Config.sections()
    try:  # what a node starts with: the default configuration file's values
        _, from_file = default_parameters()
    except ConfigError:
        from_file = {}
    out = []
    for section in sections:
        cls = classes[section]
        defaults = {f.name: f for f in dataclasses.fields(cls)}
        given = from_file.get(section) or {}
        for name, (_, spec) in section_specs(cls).items():
            f = defaults[name]
            if given.get(name) is not None:
                default: str | None = _value_text(given[name])
            elif f.default is not dataclasses.MISSING:
                default = _value_text(f.default)
            elif f.default_factory is not dataclasses.MISSING:
                default = _value_text(f.default_factory())
            else:
                default = None
            out.append(
                NodeParameter(
                    f'{section}.{name}',
                    default,
                    '' if spec.unit == '-' else spec.unit,
                    range_text(spec),
                    not spec.read_only,
                    spec.doc,
                )
            )
    return out


def describe_node(name: str, node_class: type, summary: str = '') -> NodeInterface:
    """Read a node class's topics and parameters from its source.

    The ``--help`` of every node executable prints it (:mod:`quadfloat_ros.nodes.node_help`).
    Nothing is copied by hand, so the help cannot drift from the node:

    * topics and message types come from the ``create_publisher`` (or
      ``create_lifecycle_publisher``) / ``create_subscription`` calls in the node class's
      source, their arguments evaluated against the module's own names (``Imu``,
      ``CLOCK_TOPIC``); a topic chosen at run time (the player's, the recorder's) is said to
      be so;
    * parameters come from the node's ``declare_config`` sections, described by the schema
      of :mod:`quadfloat_ros.params` (unit, default, range, meaning, run-time), and from
      its own ``declare_parameter`` calls with their ``ParameterDescriptor`` description
      (also through a helper method of the class that declares the parameter it is given).

    The source is read, never run: building a node would start DDS, and the recorder would
    create a bag.

    :param name: the executable name.
    :param node_class: the ``rclpy`` node class the executable builds.
    :param summary: one line (default: the first line of the module docstring).
    :return: topics in the order the node creates them; parameters by section, then
        the node's own.
    """
    source = _NodeSource(node_class)
    if not summary:
        summary = (sys.modules[node_class.__module__].__doc__ or '').strip().splitlines()[0]
    topics: list[Topic] = []
    sections: list[str] = []
    own: list[NodeParameter] = []

    def declared(
        call: ast.Call, function: ast.FunctionDef, bound: Mapping[str, Any]
    ) -> NodeParameter | None:
        at = _declaration(call)
        try:
            pname = source.evaluate(_argument(call, at, 'name'), function, bound)
        except _Unknown:
            return None
        try:
            default: str | None = _value_text(
                source.evaluate(
                    _argument(call, at + 1, 'value' if at == 0 else 'default'), function, bound
                )
            )
        except _Unknown:
            default = '(set at start)'
        text, read_only = source.descriptor(_argument(call, at + 2, 'descriptor'), function, bound)
        return NodeParameter(str(pname), default, '', '', not read_only, text)

    # Helper methods that declare the parameter named by one of their arguments.
    helpers: dict[str, ast.FunctionDef] = {}
    for method in source.methods.values():
        arguments = [a.arg for a in method.args.args]
        for call, _ in _calls(method):
            at = _declaration(call)
            name_arg = _argument(call, at, 'name') if at >= 0 else None
            if isinstance(name_arg, ast.Name) and name_arg.id in arguments:
                helpers[method.name] = method

    for method in source.methods.values():
        for call, conditional in _calls(method):
            f = call.func
            attr = (
                f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ''
            )
            publishers = ('create_publisher', 'create_lifecycle_publisher')  # managed nodes
            if attr in (*publishers, 'create_subscription') and _on_self(f):
                direction = 'publishes' if attr in publishers else 'subscribes'
                try:
                    topic: str | None = str(
                        source.evaluate(_argument(call, 1, 'topic'), method, {})
                    )
                except _Unknown:
                    topic = None
                try:
                    msg_type = _msg_type_name(
                        source.evaluate(_argument(call, 0, 'msg_type'), method, {})
                    )
                except _Unknown:
                    msg_type = None
                entry = Topic(direction, topic, msg_type, conditional)
                if entry not in topics:
                    topics.append(entry)
                if topic is not None and _argument(call, 99, 'qos_overriding_options'):
                    own.extend(_qos_override_parameters(direction, topic))
            elif (
                attr == 'NodeDiagnostics'
                and call.args
                and isinstance(call.args[0], ast.Name)
                and call.args[0].id == 'self'
            ):
                # The shared helper creates the node's /diagnostics publisher.
                from diagnostic_msgs.msg import DiagnosticArray

                from quadfloat_ros.ros.diagnostics_pub import DIAGNOSTICS_TOPIC

                entry = Topic(
                    'publishes',
                    DIAGNOSTICS_TOPIC,
                    _msg_type_name(DiagnosticArray),
                    conditional,
                )
                if entry not in topics:
                    topics.append(entry)
            elif attr == 'declare_config':
                try:
                    sections += [
                        s
                        for s in source.evaluate(_argument(call, 1, 'sections'), method, {})
                        if s not in sections
                    ]
                except _Unknown:
                    pass
            elif _declaration(call) >= 0 and method.name not in helpers:
                p = declared(call, method, {})
                if p is not None:
                    own.append(p)
            elif attr in helpers and _on_self(f):
                helper = helpers[attr]
                params = [a.arg for a in helper.args.args][1:]  # without self
                try:
                    bound = {k: source.evaluate(v, method, {}) for k, v in zip(params, call.args)}
                except _Unknown:
                    continue
                for inner, _ in _calls(helper):
                    if _declaration(inner) >= 0:
                        p = declared(inner, helper, bound)
                        if p is not None:
                            own.append(p)
    return NodeInterface(name, summary, tuple(topics), tuple(_schema_parameters(sections) + own))


def node_class(name: str) -> type:
    """Import the node class of executable ``name``.

    :param name: a key of :data:`quadfloat_ros.nodes.NODES`.
    :return: the class.
    :raises KeyError: no such node.
    """
    from quadfloat_ros.nodes import NODES

    module, cls = NODES[name]
    found: type = getattr(importlib.import_module(module), cls)
    return found
