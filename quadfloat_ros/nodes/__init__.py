# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 nodes: thin shells that convert messages, call the core, publish.

Beside them, what only they use: their ``--help`` (``interface``, ``node_help``), the
plant's messages as bytes (``plant_outputs``), the recorder's subscriptions and
bookkeeping (``recorder_subscriptions``, ``recording``), the one ``main()`` (``runner``).

``NODES`` maps each executable name (``ros2 run quadfloat_ros NAME``) to its module and
node class; setup.py lists the same names (a test checks they agree).
"""

__all__ = ['NODES']

NODES = {
    'plant': ('quadfloat_ros.nodes.plant', 'PlantNode'),
    'imu_driver': ('quadfloat_ros.nodes.imu_driver', 'ImuDriverNode'),
    'lidar_driver': ('quadfloat_ros.nodes.lidar_driver', 'LidarDriverNode'),
    'controller': ('quadfloat_ros.nodes.controller', 'ControllerNode'),
    'disturbance_estimator': (
        'quadfloat_ros.nodes.disturbance_estimator',
        'DisturbanceEstimatorNode',
    ),
    'mixer': ('quadfloat_ros.nodes.mixer', 'MixerNode'),
    'scenario': ('quadfloat_ros.nodes.scenario', 'ScenarioNode'),
    'mission': ('quadfloat_ros.nodes.mission', 'MissionNode'),
    'recorder': ('quadfloat_ros.nodes.recorder', 'RecorderNode'),
    'player': ('quadfloat_ros.nodes.player', 'PlayerNode'),
    'teensy_bridge': ('quadfloat_ros.nodes.teensy_bridge', 'TeensyBridgeNode'),
    'view': ('quadfloat_ros.nodes.view', 'ViewNode'),
}
