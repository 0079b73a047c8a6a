# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Message types by name, as the graph reports them, and the topics of the Quad-float graph.

The recorder subscribes a topic it discovers and the player publishes a topic of a bag
by its type's name (``pkg/msg/Name``): :func:`import_message_type` turns that name into
the generated rclpy class (what ``rosidl_runtime_py.utilities.get_message`` does on a
full ROS 2 install; that package is not on PyPI).
"""

from __future__ import annotations

from collections.abc import Mapping
import importlib

from rclpy.qos import QoSProfile

from quadfloat_ros.ros import qos
from quadfloat_ros.ros.errors import MessageTypeImportError

__all__ = [
    'CLOCK_TOPIC',
    'CLOCK_TYPE',
    'GRAPH_TOPICS',
    'MessageTypeImportError',
    'graph_topics',
    'import_message_type',
]

CLOCK_TOPIC = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
#: Topics of the Quad-float graph (relative names) with their type and the QoS their
#: publishers offer (the recorder subscribes them before discovery, so that a run's
#: first samples are kept).
GRAPH_TOPICS: Mapping[str, tuple[str, QoSProfile]] = {
    'imu/raw': ('sensor_msgs/msg/Imu', qos.SENSOR_PUB),
    'imu/data': ('sensor_msgs/msg/Imu', qos.SENSOR_PUB),
    'lidar/front/range': ('sensor_msgs/msg/Range', qos.SENSOR_PUB),
    'lidar/left/range': ('sensor_msgs/msg/Range', qos.SENSOR_PUB),
    'lidar/pose': ('geometry_msgs/msg/PoseWithCovarianceStamped', qos.SENSOR_PUB),
    'sim/ground_truth': ('nav_msgs/msg/Odometry', qos.STATE),
    'setpoint': ('geometry_msgs/msg/PoseStamped', qos.SETPOINT),
    # Offered as every data publisher offers (qos.COMMAND is the real-time subscription):
    # a volatile recorder matched late would lose the history of these three.
    'cmd_wrench': ('geometry_msgs/msg/WrenchStamped', qos.PUBLISHER),
    'mixer/achieved_wrench': ('geometry_msgs/msg/WrenchStamped', qos.PUBLISHER),
    'motors/thrust_cmd': ('sensor_msgs/msg/JointState', qos.PUBLISHER),
    'supervisor/state': ('diagnostic_msgs/msg/DiagnosticStatus', qos.LATCHED),
    # Latched, published once or at each change: discovered late in a short run, they
    # were lost (a 2.5 s recorded roll impulse had no boundary/ready).
    'boundary/ready': ('std_msgs/msg/Bool', qos.LATCHED),
    'motors/armed': ('std_msgs/msg/Bool', qos.LATCHED),
    # A mission graph's (the mission node; docs/mission.md, The mission on the graph).
    'mission/pose': ('geometry_msgs/msg/PoseWithCovarianceStamped', qos.SENSOR_PUB),
    'mission/status': ('diagnostic_msgs/msg/DiagnosticArray', qos.STATE),
    'mission/file': ('std_msgs/msg/String', qos.LATCHED),
}


def graph_topics(lockstep: bool) -> Mapping[str, tuple[str, QoSProfile]]:
    """:data:`GRAPH_TOPICS` with the QoS their publishers offer in that mode (in real
    time: sensor data for the samples, reliable and volatile for the commands;
    ``quadfloat_ros.ros.qos.sensor_pub``, ``command_pub``)."""
    if lockstep:
        return GRAPH_TOPICS
    sensors = (
        'imu/raw',
        'imu/data',
        'lidar/front/range',
        'lidar/left/range',
        'lidar/pose',
        'mission/pose',
    )
    commands = ('cmd_wrench', 'mixer/achieved_wrench', 'motors/thrust_cmd')
    out: dict[str, tuple[str, QoSProfile]] = {}
    for topic, (msgtype, profile) in GRAPH_TOPICS.items():
        if topic in sensors:
            profile = qos.sensor_pub(False)
        elif topic in commands:
            profile = qos.command_pub(False)
        out[topic] = (msgtype, profile)
    return out


def import_message_type(type_name: str) -> type:
    """Return the rclpy message class of ``type_name`` (``pkg/msg/Name``).

    :param type_name: the ROS 2 type name as the graph reports it.
    :return: the generated message class.
    :raises MessageTypeImportError: not a message type, or its package is missing.
    """
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise MessageTypeImportError(f'{type_name!r} is not a message type (pkg/msg/Name)')
    try:
        cls: type = getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError) as exc:
        raise MessageTypeImportError(
            f'message type {type_name!r} is not installed in this Python ({exc})'
        ) from None
    return cls
