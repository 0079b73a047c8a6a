# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The live Foxglove view: the 3D scene (pure), its Foxglove channels, its rendering.

:mod:`.scene` (entities from the configuration and the newest state, no rclpy, no
foxglove), :mod:`.channels` (foxglove-sdk channels and messages), :mod:`.render` (the
same entities drawn with matplotlib); the ROS node is :mod:`quadfloat_ros.nodes.view`.
"""
