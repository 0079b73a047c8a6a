# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The node graph of quadfloat sim: its description, the launcher, lifecycle transitions."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'description': ['GraphOptions', 'Graph', 'NodeLaunch', 'describe_graph'],
        'launcher': ['run_graph'],
        'lifecycle': ['drive_transitions'],
    },
)
