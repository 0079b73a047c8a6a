# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Start the Quad-float node graph, as ``quadfloat sim`` does.

    ros2 launch quadfloat_ros quadfloat.launch.py scenario:=y-step mode:=lockstep
    ros2 launch quadfloat_ros quadfloat.launch.py --show-args

The arguments, nodes, parameters and remaps all come from
``quadfloat_ros.graph.description`` (``GRAPH_ARGUMENTS``, ``describe_graph``); this file
only turns them into launch actions.
"""

from itertools import pairwise

from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.events import Shutdown, matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

from launch import LaunchDescription
from quadfloat_ros.graph.description import (
    COMMON_PARAMETERS,
    LAUNCH_ARGUMENTS,
    PACKAGE,
    TRANSITION_GOALS,
    describe_graph,
    launch_options,
    remappings,
)


def _change(action, label):
    """The ChangeState event of transition ``label`` (lifecycle_msgs) for ``action``."""
    return EmitEvent(
        event=ChangeState(
            lifecycle_node_matcher=matches_action(action),
            transition_id=getattr(Transition, f'TRANSITION_{label.upper()}'),
        )
    )


def _startup(action, name, transitions):
    """The first transition at once, each next one when the previous reached its goal;
    a failed configure (configuring -> unconfigured) ends the launch."""
    entities = [
        RegisterEventHandler(
            OnStateTransition(
                target_lifecycle_node=action,
                goal_state=TRANSITION_GOALS[previous],
                entities=[_change(action, label)],
            )
        )
        for previous, label in pairwise(transitions)
    ]
    entities.append(
        RegisterEventHandler(
            OnStateTransition(
                target_lifecycle_node=action,
                start_state='configuring',
                goal_state='unconfigured',
                entities=[EmitEvent(event=Shutdown(reason=f'{name}: configure failed'))],
            )
        )
    )
    return [*entities, _change(action, transitions[0])]


def _graph_nodes(context, *args, **kwargs):
    """The graph's node actions for the arguments' values.

    The launch shuts down when the scenario ends (or any node exits), as ``quadfloat sim``
    stops the graph.  A managed node (the Teensy bridge, ``bridge:=DEVICE``) is a
    LifecycleNode driven through its startup transitions (:func:`_startup`).
    """
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in LAUNCH_ARGUMENTS}
    graph = describe_graph(launch_options(values))
    actions = []
    for node in graph.nodes:
        common = dict(
            package=PACKAGE,
            executable=node.name,
            parameters=[str(graph.params_file), dict(COMMON_PARAMETERS), dict(node.overrides)],
            remappings=remappings(graph.namespace) + list(node.remaps),
            ros_arguments=['--log-level', node.log_level] if node.log_level else None,
            output='screen',
            on_exit=[EmitEvent(event=Shutdown(reason=f'{node.name} exited'))],
        )
        if node.transitions:  # a managed node: launch_ros needs its name and namespace
            action = LifecycleNode(name=node.name, namespace=graph.namespace or '', **common)
            actions += [action, *_startup(action, node.name, node.transitions)]
        else:
            actions.append(Node(namespace=graph.namespace or None, **common))
    return actions


def generate_launch_description():
    """Declare the arguments; the nodes follow from their values at launch time."""
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=description)
            for name, default, description in LAUNCH_ARGUMENTS
        ]
        + [OpaqueFunction(function=_graph_nodes)]
    )
