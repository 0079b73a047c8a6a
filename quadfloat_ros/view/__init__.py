# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The live Foxglove view: the 3D scene, its channels, its rendering."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'scene': ['Scene', 'SceneState'],
        'channels': ['ViewServer'],
        'client': ['FoxgloveClient'],
        'render': ['draw_scene', 'render_bag'],
    },
)
