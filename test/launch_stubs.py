# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Stand-ins for the ``launch`` and ``launch_ros`` API the launch file uses.

Neither package is on PyPI, so the launch file cannot run here.  These classes record
what it builds (with the signatures of the real ones), so a test can run its
``generate_launch_description()`` and compare the ``Node`` actions with what
``quadfloat sim`` starts.  :func:`installed` puts them into ``sys.modules`` for the
duration of a ``with`` block only.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
import contextlib
import importlib.util
from pathlib import Path
import sys
import types
from typing import Any


class LaunchDescription:
    def __init__(self, initial_entities: list[Any] | None = None) -> None:
        self.entities = list(initial_entities or [])


class DeclareLaunchArgument:
    def __init__(
        self, name: str, *, default_value: str | None = None, description: str = '', **kwargs: Any
    ) -> None:
        self.name, self.default_value, self.description = name, default_value, description


class OpaqueFunction:
    def __init__(self, *, function: Any, args: Any = None, kwargs: Any = None) -> None:
        self.function = function


class EmitEvent:
    def __init__(self, *, event: Any) -> None:
        self.event = event


class Shutdown:
    def __init__(self, *, reason: str = 'reason not given') -> None:
        self.reason = reason


class LaunchContext:
    """What a LaunchConfiguration reads: ``launch_configurations``."""

    def __init__(self, configurations: Mapping[str, str]) -> None:
        self.launch_configurations: dict[str, str] = dict(configurations)


class LaunchConfiguration:
    def __init__(self, variable_name: str, *, default: str | None = None) -> None:
        self.variable_name, self.default = variable_name, default

    def perform(self, context: LaunchContext) -> str:
        if self.variable_name in context.launch_configurations:
            return context.launch_configurations[self.variable_name]
        if self.default is None:
            raise KeyError(f'launch configuration {self.variable_name!r} not set')
        return self.default


class Node:
    """launch_ros.actions.Node: keeps its keyword arguments."""

    def __init__(
        self,
        *,
        executable: str,
        package: str | None = None,
        name: str | None = None,
        namespace: str | None = None,
        parameters: list[Any] | None = None,
        remappings: list[Any] | None = None,
        ros_arguments: list[str] | None = None,
        arguments: list[str] | None = None,
        **kwargs: Any,
    ) -> None:
        self.executable, self.package, self.name, self.namespace = (
            executable,
            package,
            name,
            namespace,
        )
        self.parameters = list(parameters or [])
        self.remappings = list(remappings or [])
        self.ros_arguments, self.arguments = ros_arguments, arguments
        self.kwargs = kwargs


def _module(name: str, **attrs: Any) -> types.ModuleType:
    module = types.ModuleType(name)
    module.__dict__.update(attrs)
    return module


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """``launch`` and ``launch_ros`` importable as these stubs, inside the block."""
    names = (
        'launch',
        'launch.actions',
        'launch.events',
        'launch.substitutions',
        'launch_ros',
        'launch_ros.actions',
    )
    saved = {n: sys.modules.get(n) for n in names}
    sys.modules.update(
        {
            'launch': _module(
                'launch', LaunchDescription=LaunchDescription, LaunchContext=LaunchContext
            ),
            'launch.actions': _module(
                'launch.actions',
                DeclareLaunchArgument=DeclareLaunchArgument,
                OpaqueFunction=OpaqueFunction,
                EmitEvent=EmitEvent,
            ),
            'launch.events': _module('launch.events', Shutdown=Shutdown),
            'launch.substitutions': _module(
                'launch.substitutions', LaunchConfiguration=LaunchConfiguration
            ),
            'launch_ros': _module('launch_ros'),
            'launch_ros.actions': _module('launch_ros.actions', Node=Node),
        }
    )
    try:
        yield
    finally:
        for n, module in saved.items():
            if module is None:
                sys.modules.pop(n, None)
            else:
                sys.modules[n] = module


def launch_nodes(launch_file: Path, arguments: Mapping[str, str]) -> list[Node]:
    """Run a launch file's description as ``ros2 launch FILE name:=value ...`` would.

    :return: the Node actions, in order, its OpaqueFunctions return.
    :raises KeyError: an argument the launch file does not declare.
    """
    with installed():
        spec = importlib.util.spec_from_file_location('quadfloat_launch_under_test', launch_file)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
        declared = {
            e.name: e.default_value
            for e in description.entities
            if isinstance(e, DeclareLaunchArgument)
        }
        unknown = set(arguments) - set(declared)
        if unknown:
            raise KeyError(f'not declared by {launch_file.name}: {sorted(unknown)}')
        context = LaunchContext({**declared, **arguments})
        nodes: list[Node] = []
        for entity in description.entities:
            if isinstance(entity, OpaqueFunction):
                nodes += [a for a in entity.function(context) if isinstance(a, Node)]
        return nodes


def declared_arguments(launch_file: Path) -> dict[str, str | None]:
    """``{name: default}`` of a launch file's DeclareLaunchArgument actions."""
    with installed():
        spec = importlib.util.spec_from_file_location('quadfloat_launch_args', launch_file)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return {
            e.name: e.default_value
            for e in module.generate_launch_description().entities
            if isinstance(e, DeclareLaunchArgument)
        }
