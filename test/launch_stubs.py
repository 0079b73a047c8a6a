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


class LifecycleNode(Node):
    """launch_ros.actions.LifecycleNode: a Node whose name and namespace are required."""

    def __init__(self, *, name: str, namespace: str, **kwargs: Any) -> None:
        super().__init__(name=name, namespace=namespace, **kwargs)


class RegisterEventHandler:
    def __init__(self, event_handler: Any, **kwargs: Any) -> None:
        self.event_handler = event_handler


class OnStateTransition:
    """launch_ros.event_handlers.OnStateTransition: what it waits for, what it emits."""

    def __init__(
        self,
        *,
        entities: Any,
        target_lifecycle_node: Any = None,
        transition: str | None = None,
        start_state: str | None = None,
        goal_state: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.entities = list(entities)
        self.target_lifecycle_node = target_lifecycle_node
        self.transition, self.start_state, self.goal_state = transition, start_state, goal_state


class ChangeState:
    """launch_ros.events.lifecycle.ChangeState."""

    def __init__(self, *, lifecycle_node_matcher: Any, transition_id: int) -> None:
        self.lifecycle_node_matcher = lifecycle_node_matcher
        self.transition_id = transition_id


def matches_action(target_action: Any) -> Any:
    """launch.events.matches_action: a matcher; here it keeps its action to compare."""

    def matcher(action: Any) -> bool:
        return action is target_action

    matcher.target = target_action  # type: ignore[attr-defined]
    return matcher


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
        'launch_ros.event_handlers',
        'launch_ros.events',
        'launch_ros.events.lifecycle',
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
                RegisterEventHandler=RegisterEventHandler,
            ),
            'launch.events': _module(
                'launch.events', Shutdown=Shutdown, matches_action=matches_action
            ),
            'launch.substitutions': _module(
                'launch.substitutions', LaunchConfiguration=LaunchConfiguration
            ),
            'launch_ros': _module('launch_ros'),
            'launch_ros.actions': _module(
                'launch_ros.actions', Node=Node, LifecycleNode=LifecycleNode
            ),
            'launch_ros.event_handlers': _module(
                'launch_ros.event_handlers', OnStateTransition=OnStateTransition
            ),
            'launch_ros.events': _module('launch_ros.events'),
            'launch_ros.events.lifecycle': _module(
                'launch_ros.events.lifecycle', ChangeState=ChangeState
            ),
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
    return [a for a in launch_actions(launch_file, arguments) if isinstance(a, Node)]


def lifecycle_startup(actions: list[Any], node: Node) -> list[tuple[str | None, int]]:
    """The transitions the launch drives ``node`` through, as ``(after state, id)``:
    ``(None, id)`` emitted at once, ``('inactive', id)`` once it reached that state."""
    out: list[tuple[str | None, int]] = []
    for a in actions:
        if isinstance(a, EmitEvent) and isinstance(a.event, ChangeState):
            if a.event.lifecycle_node_matcher.target is node:
                out.append((None, a.event.transition_id))
        elif isinstance(a, RegisterEventHandler):
            handler = a.event_handler
            if handler.target_lifecycle_node is node and handler.start_state is None:
                for e in handler.entities:
                    if isinstance(e, EmitEvent) and isinstance(e.event, ChangeState):
                        out.append((handler.goal_state, e.event.transition_id))
    return out


def configure_failure_ends_the_launch(actions: list[Any], node: Node) -> bool:
    """Whether a configuring -> unconfigured transition of ``node`` emits Shutdown."""
    return any(
        isinstance(a, RegisterEventHandler)
        and a.event_handler.target_lifecycle_node is node
        and (a.event_handler.start_state, a.event_handler.goal_state)
        == ('configuring', 'unconfigured')
        and any(isinstance(e.event, Shutdown) for e in a.event_handler.entities)
        for a in actions
    )


def launch_actions(launch_file: Path, arguments: Mapping[str, str]) -> list[Any]:
    """Every action the launch file's OpaqueFunctions return, in order."""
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
        actions: list[Any] = []
        for entity in description.entities:
            if isinstance(entity, OpaqueFunction):
                actions += list(entity.function(context))
        return actions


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
