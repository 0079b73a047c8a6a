# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The figures of the quadfloat verbs and of the pipe mission, in one style."""

from quadfloat_ros.analysis.plotting.mission import draw_mission
from quadfloat_ros.analysis.plotting.mission_montecarlo import (
    draw_mission_montecarlo,
    draw_strongest_current,
)
from quadfloat_ros.analysis.plotting.runs import (
    draw_disturbance,
    draw_impulse,
    draw_steps,
    draw_validation,
    wall_limit_m,
)
from quadfloat_ros.analysis.plotting.style import (
    ANGLE_ORDER,
    COLOURS,
    LINESTYLES,
    PNG_DPI,
    STYLE,
    SYMBOLS,
    VECTOR_FORMAT,
    Drawn,
    axis_label,
    pyplot,
    save,
    styled,
)
from quadfloat_ros.analysis.plotting.table1 import (
    draw_montecarlo,
    draw_psi_staircase,
    draw_y_step,
)

__all__ = [
    'PNG_DPI',
    'VECTOR_FORMAT',
    'STYLE',
    'SYMBOLS',
    'COLOURS',
    'LINESTYLES',
    'ANGLE_ORDER',
    'Drawn',
    'pyplot',
    'styled',
    'axis_label',
    'save',
    'draw_y_step',
    'draw_psi_staircase',
    'draw_impulse',
    'draw_validation',
    'draw_steps',
    'draw_disturbance',
    'wall_limit_m',
    'draw_montecarlo',
    'draw_mission',
    'draw_mission_montecarlo',
    'draw_strongest_current',
]
