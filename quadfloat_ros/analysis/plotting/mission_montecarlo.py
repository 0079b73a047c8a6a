# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pipe mission's odds: success against the drawn factors, and the strongest current.

Drawn from a :class:`~quadfloat_ros.analysis.mission_montecarlo.MissionMonteCarloResult`
and :class:`~quadfloat_ros.analysis.mission_montecarlo.StrongestCurrent` in the style of
:mod:`~quadfloat_ros.analysis.plotting.style`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from quadfloat_ros.analysis.plotting.style import Drawn, styled

__all__ = ['draw_mission_montecarlo', 'draw_strongest_current']

#: Okabe-Ito, as the rest: a success, a completed run that missed a goal, a stopped run.
SUCCESS_COLOUR = '#009E73'
MISSED_COLOUR = '#E69F00'
STOPPED_COLOUR = '#D55E00'


def _range(spread_pct: float) -> tuple[float, float]:
    half = 1.05 * spread_pct / 100.0
    return 1.0 - half, 1.0 + half


def draw_mission_montecarlo(result: Any, title: str) -> Drawn:
    """Each run at its drawn current and damping factors, by how it ended: one panel
    against the x damping (surge: what the dead reckoning sails on), one against the
    y damping.

    :param result: the Monte-Carlo's result.
    :param title: the figure's title.
    :return: the figure; marks ``'success'``, ``'missed'``, ``'stopped'`` (one
        collection per panel each).
    """
    current = np.array([d.current_factor for d in result.draws])
    damping = {
        'x': np.array([d.damping_x_factor for d in result.draws]),
        'y': np.array([d.damping_y_factor for d in result.draws]),
    }
    success = np.array(result.success)
    completed = np.array([o.completed for o in result.outcomes])
    groups = (
        ('success', success, SUCCESS_COLOUR, 'o', 'succeeded'),
        ('missed', completed & ~success, MISSED_COLOUR, 's', 'completed, a goal missed'),
        ('stopped', ~completed, STOPPED_COLOUR, 'x', 'did not complete'),
    )
    with styled() as plt:
        fig, axes = plt.subplots(1, 2, figsize=(7.0, 3.8), sharey=True)
        drawn = Drawn(fig)
        for ax, axis in zip(axes, ('x', 'y')):
            for mark, rows, colour, marker, label in groups:
                points = ax.scatter(
                    damping[axis][rows],
                    current[rows],
                    s=16,
                    c=colour,
                    marker=marker,
                    label=f'{label} ({int(rows.sum())})',
                    linewidths=1.0 if marker == 'x' else 0.0,
                )
                drawn.mark(mark, points)
            # The whole drawn range, so that the two panels and two results compare.
            if result.damping_spread_pct > 0.0:
                ax.set_xlim(*_range(result.damping_spread_pct))
            if result.current_spread_pct > 0.0:
                ax.set_ylim(*_range(result.current_spread_pct))
            ax.axvline(1.0, color='k', lw=0.6, ls=':')
            ax.axhline(1.0, color='k', lw=0.6, ls=':')
            ax.set_xlabel(f'plant {axis} damping / configured')
        axes[0].set_ylabel('current speed / mission file')
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc='outside lower center', ncol=3)
        fig.suptitle(title)
    return drawn


def draw_strongest_current(searches: Mapping[str, Any], title: str) -> Drawn:
    """The share of runs that succeeded at each current speed tried, one line per search.

    :param searches: label -> a :class:`StrongestCurrent`.
    :param title: the figure's title.
    :return: the figure; marks ``'tried'`` (one line per search), ``'strongest'``,
        ``'criterion'`` (the share a speed needs, one line per distinct share).
    """
    colours = (SUCCESS_COLOUR, '#0072B2', STOPPED_COLOUR, '#CC79A7')
    with styled() as plt:
        fig, ax = plt.subplots(figsize=(7.0, 3.6))
        drawn = Drawn(fig)
        for share in sorted({s.min_share for s in searches.values()}):
            drawn.mark(
                'criterion',
                ax.axhline(
                    share,
                    color='k',
                    ls=':',
                    lw=1.0,
                    label=f'a speed succeeds: {share:.0%} of runs',
                ),
            )
        for (label, search), colour in zip(searches.items(), colours):
            tried = sorted(search.tried)
            speeds = [s for s, _ in tried]
            share = [k / search.runs_per_speed for _, k in tried]
            (line,) = ax.plot(speeds, share, 'o-', color=colour, label=label)
            drawn.mark('tried', line)
            if np.isfinite(search.succeeds_m_s):
                drawn.mark(
                    'strongest', ax.axvline(search.succeeds_m_s, color=colour, ls='--', lw=1.0)
                )
        ax.set_xlabel('current speed (m/s)')
        ax.set_ylabel('share of runs that succeeded')
        ax.set_ylim(-0.05, 1.05)
        ax.legend(loc='best')
        fig.suptitle(title)
    return drawn
