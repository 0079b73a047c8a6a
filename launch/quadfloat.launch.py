# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Start the Quad-float node graph, as ``quadfloat sim`` does.

    ros2 launch quadfloat_ros quadfloat.launch.py scenario:=y-step mode:=lockstep
    ros2 launch quadfloat_ros quadfloat.launch.py namespace:=/qf1 use_plant:=false \\
        mode:=realtime params_file:=my.yaml
    ros2 launch quadfloat_ros quadfloat.launch.py --show-args

The nodes, their parameters and remaps come from
``quadfloat_ros.graph.description.describe_graph``,
the description ``quadfloat sim`` starts too; the arguments are ``quadfloat sim``'s
options with the same defaults.  The launch shuts down when the scenario ends (or any
node exits), as ``quadfloat sim`` stops the graph.
"""

from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from quadfloat_ros.graph.description import (
    COMMON_PARAMETERS,
    LAUNCH_ARGUMENTS,
    PACKAGE,
    describe_graph,
    launch_options,
    remappings,
)


def _graph_nodes(context, *args, **kwargs):
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in LAUNCH_ARGUMENTS}
    graph = describe_graph(launch_options(values))
    return [
        Node(
            package=PACKAGE,
            executable=node.name,
            namespace=graph.namespace or None,
            parameters=[str(graph.params_file), dict(COMMON_PARAMETERS), dict(node.overrides)],
            remappings=remappings(graph.namespace),
            ros_arguments=['--log-level', node.log_level] if node.log_level else None,
            output='screen',
            on_exit=[EmitEvent(event=Shutdown(reason=f'{node.name} exited'))],
        )
        for node in graph.nodes
    ]


def generate_launch_description():
    """Declare the arguments; the nodes follow from their values at launch time."""
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=description)
            for name, default, description in LAUNCH_ARGUMENTS
        ]
        + [OpaqueFunction(function=_graph_nodes)]
    )
