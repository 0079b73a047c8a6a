# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The figures of ``quadfloat paper``, ``analyze``, ``validate`` and ``tune`` in one style.

One place decides how a figure looks: the fonts (legible at a printed column width),
grids, Greek symbols and units in every axis label (``φ (rad)``), roll / pitch / yaw in
that order with the same colour and line style everywhere, Table 1's values marked on the
curves, and how a figure is saved (PNG at :data:`PNG_DPI` plus an SVG twin).

The package keeps that style apart from the figures that use it:

* :mod:`~quadfloat_ros.analysis.plotting.style`: the style itself (rcParams, symbols,
  colours, line styles, Table 1's marks) and :func:`styled`, :func:`axis_label`,
  :func:`save`; every figure is drawn inside :func:`styled`.
* :mod:`~quadfloat_ros.analysis.plotting.table1`: Table 1's figures (the y step, the ψ
  staircase, the Monte-Carlo histograms).
* :mod:`~quadfloat_ros.analysis.plotting.runs`: one run's time series (the open-loop
  impulses, a bag's model validation and step responses, the pool wall).

Every name below is importable from here (``plotting.draw_y_step``), as it was when the
package was one module.  Each ``draw_*`` function returns a :class:`Drawn` (the figure
and the artists it marked, for tests); :func:`save` writes and closes it.  matplotlib
runs on the Agg backend.  This package does not import rclpy.
"""

from quadfloat_ros.analysis.plotting.runs import (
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
    'wall_limit_m',
    'draw_montecarlo',
]
