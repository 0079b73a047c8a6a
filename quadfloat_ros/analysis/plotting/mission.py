# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pipe mission's figure: the top view of the pipe with the track, and its time series.

Drawn from a :class:`~quadfloat_ros.mission.MissionSeries` in the style of
:mod:`~quadfloat_ros.analysis.plotting.style`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadfloat_ros.analysis.plotting.style import COLOURS, REFERENCE_STYLE, Drawn, styled

__all__ = ['draw_mission']

#: Colours of the tracks (Okabe-Ito, as the rest).
TRUE_COLOUR = '#0072B2'
ESTIMATE_COLOUR = '#E69F00'
STATION_COLOUR = '#009E73'
WALL_COLOUR = '#555555'


def draw_mission(mission: Any, series: Any, hull_radius_m: float, title: str) -> Drawn:
    """Top view of the pipe (walls at the waterline, the hull's limit, stations, current)
    with the true and the estimated track; below, the lateral deviation and the
    along-pipe error of the estimate against time, with the tolerances.

    :param mission: the :class:`~quadfloat_ros.mission.Mission`.
    :param series: its run's :class:`~quadfloat_ros.mission.MissionSeries`.
    :param hull_radius_m: ``vehicle.hull_radius_m`` (the hull centre's limit).
    :param title: the figure's title.
    :return: the figure; marks ``'station'`` holds a line per station, ``'stop'`` the
        last position when the run ended in ``stopped``.
    """
    a = series.checked()
    t, true, est = a['t'], a['true'], a['est']
    axis, b = mission.pipe.axis_y_m, mission.half_width_m
    tol = mission.tolerances
    with styled() as plt:
        fig = plt.figure(figsize=(7.0, 6.4))
        grid = fig.add_gridspec(3, 1, height_ratios=[1.3, 1.0, 1.0])
        top = fig.add_subplot(grid[0])
        drawn = Drawn(fig)
        length = mission.pipe.length_m
        for side in (1.0, -1.0):
            top.axhline(axis + side * b, color=WALL_COLOUR, lw=2.0)
            top.axhline(axis + side * (b - hull_radius_m), color=WALL_COLOUR, ls=':', lw=1.0)
            top.axhline(axis + side * tol.lateral_m, color=STATION_COLOUR, ls='--', lw=0.8)
        for xf in mission.faces_x_m:
            top.axvline(xf, color=WALL_COLOUR, lw=2.0)
        for i, station in enumerate(mission.stations):
            drawn.mark('station', top.axvline(station.distance_m, color=STATION_COLOUR, lw=1.0))
            for heading in station.inspection_headings_rad:
                top.annotate(
                    '',
                    xy=(
                        station.distance_m + 0.25 * math.cos(heading),
                        axis + 0.2 * math.sin(heading),
                    ),
                    xytext=(station.distance_m, axis),
                    arrowprops={'arrowstyle': '->', 'color': STATION_COLOUR, 'lw': 1.0},
                )
            top.text(station.distance_m + 0.05, axis - 0.93 * b, f'S{i}', color=STATION_COLOUR)
        vx = mission.current.velocity_x_m_s
        if vx != 0.0:
            x0 = 0.35 * length + (-0.5 if vx > 0.0 else 0.5)
            top.annotate(
                '',
                xy=(x0 + (1.0 if vx > 0.0 else -1.0), axis + 0.8 * b),
                xytext=(x0, axis + 0.8 * b),
                arrowprops={'arrowstyle': '-|>', 'color': COLOURS['y'], 'lw': 1.5},
            )
            top.text(
                0.35 * length, axis + 0.6 * b, f'current {abs(vx):g} m/s', color=COLOURS['y'],
                ha='center', fontsize=8.5,
            )  # fmt: skip
        top.plot(true[:, 0], true[:, 1], color=TRUE_COLOUR, lw=1.0, label='true')
        top.plot(est[:, 0], est[:, 1], color=ESTIMATE_COLOUR, lw=0.8, ls='--', label='estimate')
        if a['phases'][-1] == 'stopped':
            drawn.mark(
                'stop',
                top.plot(
                    true[-1, 0], true[-1, 1], 'x', color='k', ms=8, label='stopped (failsafe)'
                )[0],
            )
        top.set_xlim(-0.2, length + 0.2)
        top.set_ylim(axis - 1.1 * b, axis + 1.1 * b)
        top.set_xlabel('along the pipe x (m)')
        top.set_ylabel('lateral y (m)')
        top.set_title('top view (y stretched): walls at the waterline, hull limit dotted')
        top.legend(loc='upper right', ncol=3, fontsize=7.5)

        lat = fig.add_subplot(grid[1])
        lat.plot(t, true[:, 1] - axis, color=TRUE_COLOUR, lw=1.0, label='true')
        lat.plot(t, est[:, 1] - axis, color=ESTIMATE_COLOUR, lw=0.8, ls='--', label='estimate')
        for side in (1.0, -1.0):
            lat.axhline(side * tol.lateral_m, **REFERENCE_STYLE)
            lat.axhline(side * (b - hull_radius_m), color=WALL_COLOUR, ls=':', lw=1.0)
        dwell = np.asarray(a['phases'] == 'dwell', dtype=bool)
        lat.fill_between(
            t, -b, b, where=dwell, color=STATION_COLOUR, alpha=0.12, lw=0, label='dwell'
        )
        lat.set_ylim(-1.15 * (b - hull_radius_m), 1.15 * (b - hull_radius_m))
        lat.set_ylabel('lateral deviation (m)')
        lat.legend(loc='lower left', ncol=3, fontsize=7.5)

        along = fig.add_subplot(grid[2], sharex=lat)
        along.plot(t, est[:, 0] - true[:, 0], color=COLOURS['x'], lw=1.0)
        faces = np.flatnonzero(a['face'])
        if faces.size:
            along.plot(t[faces], np.zeros(faces.size), '|', color='k', ms=6, label='face fix')
            along.legend(loc='lower left', fontsize=7.5)
        along.axhline(0.0, **REFERENCE_STYLE)
        along.set_ylabel('along-pipe error (m)\nestimate - true')
        along.set_xlabel('time t (s)')
        along.set_xlim(float(t[0]), float(t[-1]))
        fig.suptitle(title)
    return drawn
