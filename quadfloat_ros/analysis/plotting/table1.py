# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Table 1's figures: its two step responses with the paper's marks, and its metrics
over a Monte-Carlo fleet.

``quadfloat paper`` draws :func:`draw_y_step` and :func:`draw_psi_staircase`,
``quadfloat montecarlo`` :func:`draw_montecarlo`; all in the style of
:mod:`~quadfloat_ros.analysis.plotting.style`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import math
from typing import Any

import numpy as np

from quadfloat_ros.analysis.plotting.style import (
    COLOURS,
    METRIC_COLOURS,
    REFERENCE_STYLE,
    SOURCE_MARKERS,
    STYLE,
    SYMBOLS,
    Drawn,
    axis_label,
    metric_marker,
    plot_states,
    styled,
)

__all__ = ['draw_y_step', 'draw_psi_staircase', 'draw_montecarlo']


def _table1_marks(
    drawn: Drawn, ax: Any, metrics: Any, rows: Sequence[Any], unit: str, t_end: float
) -> list[Any]:
    """Rise, peak and settling of ours and of Table 1 (sim., exp.) on a step response.

    Rise (0-100 %: the first reach of the target) and settling are drawn on the target
    level, where the curve is at those instants; the peak at its level.  Table 1's peaks
    are levels of a step from 0, so they are placed from this step's start.  A figure
    past the run's end, or one the paper prints in parentheses (never settled), is named
    in the legend and not drawn.

    :return: the legend handles, three per metric (ours, paper sim., paper exp.).
    """
    handles: list[Any] = []
    t0, target = metrics.step_time_s, metrics.target
    sign = math.copysign(1.0, metrics.step_size) if metrics.step_size else 1.0
    table = {r.metric: r for r in rows}
    band = metrics.settling_band * abs(metrics.step_size)
    window = (t0, min(metrics.end_time_s, t_end))
    drawn.mark(
        'band',
        ax.fill_between(
            window,
            target - band,
            target + band,
            color='0.5',
            alpha=0.2,
            lw=0,
            label=f'{100 * metrics.settling_band:g} % settling band',
        ),
    )
    ours = {
        'rise': metrics.rise_time_s,
        'peak': metrics.peak_time_s,
        'settling': metrics.settling_time_s,
    }
    keys = {'rise': 'rise_time_0_100_s', 'peak': 'peak_time_s', 'settling': 'settling_time_2pct_s'}
    for metric in ('rise', 'peak', 'settling'):
        entries = [
            (
                'ours',
                ours[metric],
                metrics.peak_value if metric == 'peak' else target,
                True,
                metrics.peak,
            )
        ]
        row, peak_row = table.get(keys[metric]), table.get('peak')
        if row is not None:
            for source, t_rel, settled, pk in (
                ('sim.', row.paper_sim, True, peak_row.paper_sim if peak_row else math.nan),
                (
                    'exp.',
                    row.paper_exp,
                    row.paper_exp_settled,
                    peak_row.paper_exp if peak_row else math.nan,
                ),
            ):
                level = metrics.initial_value + sign * pk if metric == 'peak' else target
                entries.append((source, t_rel, level, settled, pk))
        for source, t_rel, level, settled, pk in entries:
            if t_rel is None or not math.isfinite(t_rel):
                handles.append(
                    drawn.mark(
                        metric,
                        ax.plot(
                            [],
                            [],
                            SOURCE_MARKERS[source][0],
                            color=METRIC_COLOURS[metric],
                            mfc='none',
                            alpha=0.5,
                            ls='none',
                            label=f'{metric}, {source}: not reached',
                        )[0],
                    )
                )
                continue
            text = f'{t_rel:.3g} s'
            if metric == 'peak':
                text += f', {pk:.3g} {unit}'
            if not settled:
                text = f'({text}) never settled'
            label = f'{metric}, {source}: {text}'
            if t0 + t_rel > t_end or not settled:
                shape = SOURCE_MARKERS[source][0]
                art = ax.plot(
                    [],
                    [],
                    shape,
                    color=METRIC_COLOURS[metric],
                    mfc='none',
                    alpha=0.4,
                    ls='none',
                    label=label,
                )[0]
            else:
                art = metric_marker(ax, t0 + t_rel, level, metric, source, label)
            handles.append(drawn.mark(metric, art))
    return handles


def _table1_legend(fig: Any, handles: Sequence[Any]) -> Any:
    """Table 1's marks in a legend under the figure, one column per metric."""
    return fig.legend(
        handles=list(handles),
        loc='outside lower center',
        ncol=3,
        columnspacing=1.0,
        handletextpad=0.3,
        title='Table 1 marks, times after the step: ● ours, ◇ paper '
        'simulation, □ paper experiment (faded: not on the plot)',
        title_fontsize=STYLE['legend.fontsize'],
    )


def draw_y_step(traj: Any, metrics: Any, rows: Sequence[Any], *, tilt_limit_rad: float) -> Drawn:
    """The y step (Table 1, y rows): y with its setpoint and the tilts φ, θ.

    :param traj: the y-step :class:`~quadfloat_ros.sim.closed_loop.Trajectory`.
    :param metrics: our :class:`~quadfloat_ros.analysis.metrics.StepMetrics` of the step.
    :param rows: Table 1's y rows (:data:`quadfloat_ros.analysis.paper.TABLE_1`).
    :param tilt_limit_rad: the design limit on |φ|, |θ|.
    :return: the figure; marks ``'rise'``, ``'peak'``, ``'settling'``, ``'band'``.
    """
    with styled() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 7.0), sharex=True, height_ratios=(3, 2))
        drawn = Drawn(fig)
        ax1.plot(traj.t_s, traj.setpoints[:, 1], **REFERENCE_STYLE, label='setpoint $y_d$')
        ax1.plot(traj.t_s, traj.states[:, 1], color=COLOURS['y'], label='y (ground truth)')
        marks = _table1_marks(drawn, ax1, metrics, rows, 'm', float(traj.t_s[-1]))
        ax1.set_ylabel(axis_label('y', 'm'))
        fig.suptitle('0.1 m y step on the node graph, with Table 1 of the paper')
        curves, _ = ax1.get_legend_handles_labels()
        ax1.legend(handles=[h for h in curves if h not in marks], loc='lower right')
        _table1_legend(fig, marks)
        plot_states(ax2, traj, ('roll', 'pitch'))
        for sign in (1.0, -1.0):
            ax2.axhline(
                sign * tilt_limit_rad,
                color='#D55E00',
                ls=':',
                lw=1.0,
                label=f'design limit ±{tilt_limit_rad:g} rad' if sign > 0 else None,
            )
        ax2.set_ylabel('tilt φ, θ (rad)')
        ax2.set_xlabel('time t (s)')
        ax2.set_xlim(float(traj.t_s[0]), float(traj.t_s[-1]))
        ax2.legend(loc='lower right', ncol=3)
    return drawn


def _stair_labels(
    drawn: Drawn, fig: Any, ax: Any, labels: Sequence[tuple[Any, str]], t_end: float
) -> None:
    """One box per stair in a band kept free above the curves, from the stair's step.

    A box that would run past the axes' right edge (a short last stair) is right-aligned
    to the run's end instead.  The boxes sit above the curves and the legend lies below
    them, so neither covers data.
    """
    from matplotlib.transforms import blended_transform_factory

    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.38 * (hi - lo))  # the band the boxes sit in
    where = blended_transform_factory(ax.transData, ax.transAxes)
    boxes = []
    for m, text in labels:
        boxes.append(
            drawn.mark(
                'stair',
                ax.annotate(
                    text,
                    xy=(m.step_time_s, 0.985),
                    xycoords=where,
                    xytext=(3, 0),
                    textcoords='offset points',
                    ha='left',
                    va='top',
                    fontsize=7.0,
                    bbox={'boxstyle': 'round,pad=0.25', 'fc': 'white', 'ec': '0.7', 'alpha': 0.95},
                ),
            )
        )
    fig.canvas.draw()  # lays the figure out, so the boxes have their final extents
    for box in boxes:
        if box.get_window_extent().x1 > ax.get_window_extent().x1:
            box.xy = (t_end, 0.985)
            box.set_position((-3, 0))
            box.set_horizontalalignment('right')


def draw_psi_staircase(traj: Any, stairs: Sequence[Any], rows: Sequence[Any]) -> Drawn:
    """The ψ staircase (Table 1, ψ rows): every stair's rise, peak and settling marked.

    :param traj: the psi-staircase Trajectory.
    :param stairs: our StepMetrics of each stair, in time order (the first is Table 1's).
    :param rows: Table 1's ψ rows; marked on the first stair only (the paper's).
    :return: the figure; marks ``'stair'`` holds one annotation per stair.
    """
    with styled() as plt:
        fig, ax = plt.subplots(figsize=(7.0, 5.4))
        drawn = Drawn(fig)
        ax.plot(
            traj.t_s,
            traj.setpoints[:, 2],
            **REFERENCE_STYLE,
            drawstyle='steps-post',
            label='setpoint $ψ_d$',
        )
        ax.plot(traj.t_s, traj.states[:, 5], color=COLOURS['yaw'], label='ψ (ground truth)')
        t_end = float(traj.t_s[-1])
        marks: list[Any] = []
        labels: list[tuple[Any, str]] = []
        for k, m in enumerate(stairs):
            if k == 0:
                marks = _table1_marks(drawn, ax, m, rows, 'rad', t_end)
            else:
                # Later stairs: ours only, in the colours of Table 1's legend (no entries).
                if m.rise_time_s is not None:
                    drawn.mark(
                        'rise',
                        metric_marker(
                            ax, m.step_time_s + m.rise_time_s, m.target, 'rise', 'ours', None
                        ),
                    )
                drawn.mark(
                    'peak',
                    metric_marker(
                        ax, m.step_time_s + m.peak_time_s, m.peak_value, 'peak', 'ours', None
                    ),
                )
                if m.settling_time_s is not None:
                    drawn.mark(
                        'settling',
                        metric_marker(
                            ax,
                            m.step_time_s + m.settling_time_s,
                            m.target,
                            'settling',
                            'ours',
                            None,
                        ),
                    )
            ax.axvline(m.step_time_s, color='0.6', lw=0.7, ls=':')
            rise = f'{m.rise_time_s:.3g} s' if m.rise_time_s is not None else 'not reached'
            settle = (
                f'{m.settling_time_s:.3g} s'
                if m.settling_time_s is not None
                else f'none in {m.window_s:.3g} s'
            )
            # Narrow (four short lines): a box fits in one 5 s stair of the full run.
            labels.append(
                (
                    m,
                    f'stair {k + 1} → {m.target:.4f} rad\nrise {rise}\n'
                    f'peak {m.peak_value:.3f} rad\nsettling {settle}',
                )
            )
        ax.set_xlim(float(traj.t_s[0]), t_end)
        _stair_labels(drawn, fig, ax, labels, t_end)
        ax.set_xlabel('time t (s)')
        ax.set_ylabel(axis_label('yaw', 'rad'))
        fig.suptitle(
            'ψ staircase on the node graph, every stair marked; Table 1 of the paper on the first'
        )
        curves, _ = ax.get_legend_handles_labels()
        # Centre left: before the first stair psi rests at 0, under the legend's height.
        ax.legend(handles=[h for h in curves if h not in marks], loc='center left')
        _table1_legend(fig, marks)
    return drawn


#: Panel titles of the Monte-Carlo histograms (Table 1's metrics).
_METRIC_TITLES: Mapping[str, tuple[str, str]] = {
    'rise_time_0_100_s': ('rise time 0-100 %', 's'),
    'peak_time_s': ('peak time', 's'),
    'peak': ('peak', ''),
    'settling_time_2pct_s': ('settling time 2 %', 's'),
}


def draw_montecarlo(
    values: Mapping[str, Any],
    paper: Mapping[str, float],
    fraction_within: Mapping[str, float],
    *,
    signal: str,
    tolerance_pct: float,
    title: str,
    reference: str = "paper's simulation",
) -> Drawn:
    """Histograms of Table 1's metrics over a Monte-Carlo fleet, one panel per metric.

    Each panel shades the paper's simulation figure +-``tolerance_pct`` and says which
    fraction of the fleet lies in it (:mod:`~quadfloat_ros.analysis.montecarlo`).

    :param values: metric -> the fleet's figures (NaN: undefined, not drawn).
    :param paper: metric -> the paper's figure (the column named by ``reference``).
    :param fraction_within: metric -> fraction of the fleet that passes.
    :param signal: 'y' or 'psi' (the unit of the peak).
    :param tolerance_pct: the band's half-width, percent.
    :param title: the figure's title.
    :param reference: what ``paper`` is, for the legend.
    :return: the figure; marks ``'band'`` (one per panel) and ``'paper'``.
    """
    with styled() as plt:
        from matplotlib.ticker import MaxNLocator

        fig, axes = plt.subplots(2, 2, figsize=(7.0, 6.0))
        drawn = Drawn(fig)
        colour = COLOURS.get(signal, COLOURS['y'])
        handles: list[Any] = []
        for ax, metric in zip(axes.flat, values):
            v = np.asarray(values[metric], dtype=float)
            v = v[np.isfinite(v)]
            ref = float(paper[metric])
            lo, hi = ref * (1.0 - tolerance_pct / 100.0), ref * (1.0 + tolerance_pct / 100.0)
            band = ax.axvspan(lo, hi, color='#009E73', alpha=0.15, lw=0)
            band.set_label(f'{reference} ±{tolerance_pct:g} %')
            line = ax.axvline(ref, color='k', ls='--', lw=1.1, label=reference)
            drawn.mark('band', band)
            drawn.mark('paper', line)
            # One bin width for the band and the fleet, so both read on one scale.
            low = min(lo, float(v.min())) if v.size else lo
            high = max(hi, float(v.max())) if v.size else hi
            bars = ax.hist(v, bins=np.linspace(low, high, 41), color=colour)[2]
            if not handles and len(bars):
                bars[0].set_label(f'ours ({v.size} vehicles)')
                handles = [bars[0], line, band]
            name, unit = _METRIC_TITLES.get(metric, (metric, ''))
            unit = unit or ('m' if signal == 'y' else 'rad')
            ax.set_title(f'{name}: {fraction_within[metric]:.1%} within')
            ax.set_xlabel(f'{SYMBOLS.get(signal, signal)} {name} ({unit})')
            ax.set_ylabel('vehicles')
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        fig.legend(handles=handles, loc='outside lower center', ncol=3)
        fig.suptitle(title)
    return drawn
