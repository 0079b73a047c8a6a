# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The figures of ``quadfloat paper``, ``analyze``, ``validate`` and ``tune`` in one style.

One place decides how a figure looks: the fonts (legible at a printed column width),
grids, Greek symbols and units in every axis label (``φ (rad)``), roll / pitch / yaw in
that order with the same colour and line style everywhere, Table 1's values marked on the
curves, and how a figure is saved (PNG at :data:`PNG_DPI` plus an SVG twin).

Each ``draw_*`` function returns a :class:`Drawn` (the figure and the artists it marked,
for tests); :func:`save` writes and closes it.  matplotlib runs on the Agg backend.
This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
import contextlib
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import numpy as np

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

#: Raster resolution: print quality (a 3.5 in column at 300 dpi).
PNG_DPI = 300
#: The vector twin written beside every PNG.
VECTOR_FORMAT = 'svg'

#: rcParams of every figure: fonts legible when a 7 in wide figure is printed.
STYLE: Mapping[str, Any] = {
    'font.size': 10.0,
    'axes.titlesize': 10.5,
    'axes.labelsize': 10.0,
    'legend.fontsize': 8.5,
    'xtick.labelsize': 9.0,
    'ytick.labelsize': 9.0,
    'figure.titlesize': 11.5,
    'axes.grid': True,
    'axes.grid.which': 'major',
    'grid.alpha': 0.35,
    'grid.linewidth': 0.6,
    'lines.linewidth': 1.5,
    'legend.framealpha': 0.9,
    'figure.constrained_layout.use': True,
    'svg.fonttype': 'path',
    'savefig.dpi': PNG_DPI,
}

#: Signal names as the figures print them.
SYMBOLS: Mapping[str, str] = {
    'x': 'x',
    'y': 'y',
    'z': 'z',
    'roll': 'φ',
    'pitch': 'θ',
    'yaw': 'ψ',
    'phi': 'φ',
    'theta': 'θ',
    'psi': 'ψ',
}
#: One colour per signal (Okabe-Ito, safe for colour-blind readers and in grey print).
COLOURS: Mapping[str, str] = {
    'x': '#0072B2',
    'y': '#D55E00',
    'z': '#999999',
    'roll': '#0072B2',
    'pitch': '#E69F00',
    'yaw': '#009E73',
    'phi': '#0072B2',
    'theta': '#E69F00',
    'psi': '#009E73',
}
#: One line style per signal, so curves on top of each other (an axis at rest) stay
#: distinguishable, in grey print too.
LINESTYLES: Mapping[str, Any] = {
    'x': '-',
    'y': (0, (5, 2)),
    'z': ':',
    'roll': '-',
    'pitch': (0, (5, 2)),
    'yaw': (0, (6, 2, 1.5, 2)),
    'phi': '-',
    'theta': (0, (5, 2)),
    'psi': (0, (6, 2, 1.5, 2)),
}
#: Attitude angles in the order every figure draws them.
ANGLE_ORDER = ('roll', 'pitch', 'yaw')
#: Line style of a reference (setpoint) and of a model prediction.
REFERENCE_STYLE: Mapping[str, Any] = {'color': 'k', 'ls': '--', 'lw': 1.1}
MODEL_STYLE: Mapping[str, Any] = {'color': '#CC79A7', 'ls': '--', 'lw': 1.3}
#: Table 1 marks: one colour per metric, one marker per source.
METRIC_COLOURS: Mapping[str, str] = {'rise': '#009E73', 'peak': '#D55E00', 'settling': '#CC79A7'}
SOURCE_MARKERS: Mapping[str, tuple[str, bool]] = {
    'ours': ('o', True),
    'sim.': ('D', False),
    'exp.': ('s', False),
}
_STATE_COLUMN = {'x': 0, 'y': 1, 'z': 2, 'roll': 3, 'pitch': 4, 'yaw': 5}
_UNITS = {'x': 'm', 'y': 'm', 'z': 'm', 'roll': 'rad', 'pitch': 'rad', 'yaw': 'rad'}


@dataclass
class Drawn:
    """A drawn figure and what it marked.

    :ivar figure: the matplotlib figure.
    :ivar marks: ``{kind: [artist, ...]}``, e.g. ``'stair'`` holds one annotation per
        marked stair of the psi staircase.
    """

    figure: Any
    marks: dict[str, list[Any]] = field(default_factory=dict)

    def mark(self, kind: str, artist: Any) -> Any:
        """Record ``artist`` under ``kind`` and return it."""
        self.marks.setdefault(kind, []).append(artist)
        return artist


def pyplot() -> Any:
    """Return ``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


@contextlib.contextmanager
def styled() -> Iterator[Any]:
    """Draw inside this context to get the shared style; yields ``pyplot``."""
    plt = pyplot()
    with plt.rc_context(dict(STYLE)):
        yield plt


def axis_label(signal: str, unit: str | None = None) -> str:
    """``'φ (rad)'`` for ``('roll', 'rad')``: the symbol, then the unit in parentheses.

    :param signal: a key of :data:`SYMBOLS` or any text.
    :param unit: the unit; default the signal's own (m for positions, rad for angles).
    :return: the label.
    """
    unit = unit if unit is not None else _UNITS.get(signal, '')
    name = SYMBOLS.get(signal, signal)
    return f'{name} ({unit})' if unit else name


def save(drawn: Any, path: Path) -> list[Path]:
    """Write a figure as PNG (:data:`PNG_DPI`) and its vector twin; close it.

    :param drawn: a :class:`Drawn` or a matplotlib figure.
    :param path: the PNG file; the twin gets the same name with :data:`VECTOR_FORMAT`.
    :return: ``[png, vector]``.
    """
    fig = drawn.figure if isinstance(drawn, Drawn) else drawn
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    twin = path.with_suffix(f'.{VECTOR_FORMAT}')
    fig.savefig(path, dpi=PNG_DPI)
    fig.savefig(twin)
    pyplot().close(fig)
    return [path, twin]


def wall_limit_m(pool_diameter_m: float, hull_radius_m: float) -> float:
    """How far the hull's centre can go from the pool's centre: pool radius - hull radius.

    :param pool_diameter_m: ``environment.pool_diameter_m``.
    :param hull_radius_m: ``vehicle.hull_radius_m``.
    :return: the limit in m.
    """
    return 0.5 * pool_diameter_m - hull_radius_m


def _marker(ax: Any, t: float, v: float, metric: str, source: str, label: str | None) -> Any:
    shape, filled = SOURCE_MARKERS[source]
    colour = METRIC_COLOURS[metric]
    # clip_on=False: a mark at the edge of the axes is drawn whole, not cut in half.
    return ax.plot(
        [t],
        [v],
        shape,
        ms=7 if filled else 8,
        color=colour,
        mfc=colour if filled else 'none',
        mew=1.5,
        clip_on=False,
        zorder=5,
        ls='none',
        label=label,
    )[0]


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
                art = _marker(ax, t0 + t_rel, level, metric, source, label)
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
        for name in ('roll', 'pitch'):
            ax2.plot(
                traj.t_s,
                traj.states[:, _STATE_COLUMN[name]],
                color=COLOURS[name],
                ls=LINESTYLES[name],
                label=SYMBOLS[name],
            )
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
                        _marker(ax, m.step_time_s + m.rise_time_s, m.target, 'rise', 'ours', None),
                    )
                drawn.mark(
                    'peak',
                    _marker(ax, m.step_time_s + m.peak_time_s, m.peak_value, 'peak', 'ours', None),
                )
                if m.settling_time_s is not None:
                    drawn.mark(
                        'settling',
                        _marker(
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


def _wall(drawn: Drawn, ax: Any, positions: Any, wall_m: float | None) -> bool:
    """Draw the pool wall at ±``wall_m`` on a position axis when the vehicle comes within
    half of it; return whether it was drawn."""
    values = np.asarray(positions, dtype=float)
    reach = float(np.nanmax(np.abs(values))) if values.size else 0.0
    if wall_m is None or not reach >= 0.5 * wall_m:
        return False
    for sign in (1.0, -1.0):
        drawn.mark(
            'wall',
            ax.axhline(
                sign * wall_m,
                color='0.25',
                lw=1.6,
                ls='-.',
                label=f'pool wall: ±{wall_m:.3g} m (pool radius − hull radius)'
                if sign > 0
                else None,
            ),
        )
    return True


def draw_impulse(traj: Any, name: str, *, wall_m: float | None) -> Drawn:
    """An open-loop torque impulse (the paper's model validation): φ, θ, ψ and x, y.

    :param traj: the impulse run's Trajectory.
    :param name: the scenario name (``roll-impulse``...).
    :param wall_m: :func:`wall_limit_m`, drawn as ±wall on the position axes when the
        vehicle comes within half of it; ``None`` draws no wall.
    :return: the figure; marks ``'wall'`` holds the wall lines.
    """
    with styled() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.6), sharex=True)
        drawn = Drawn(fig)
        for angle in ANGLE_ORDER:
            ax1.plot(
                traj.t_s,
                traj.states[:, _STATE_COLUMN[angle]],
                color=COLOURS[angle],
                ls=LINESTYLES[angle],
                label=SYMBOLS[angle],
            )
        ax1.set_ylabel('attitude φ, θ, ψ (rad)')
        fig.suptitle(f"{name}: 1.5 s torque impulse, open loop (cf. the paper's model validation)")
        ax1.legend(loc='best')
        for axis in ('x', 'y'):
            ax2.plot(
                traj.t_s,
                traj.states[:, _STATE_COLUMN[axis]],
                color=COLOURS[axis],
                ls=LINESTYLES[axis],
                label=axis,
            )
        if wall_m is not None and _wall(drawn, ax2, traj.states[:, 0:2], wall_m):
            # Room under the lower wall for the legend, which then covers no curve.
            ax2.set_ylim(-1.45 * wall_m, 1.1 * wall_m)
        ax2.set_ylabel('position x, y (m)')
        ax2.set_xlabel('time t (s)')
        ax2.set_xlim(float(traj.t_s[0]), float(traj.t_s[-1]))
        ax2.legend(loc='lower center', ncol=3)
    return drawn


def _signal_order(name: str) -> tuple[int, int]:
    order = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
    return (0 if _UNITS.get(name) == 'rad' else 1, order.index(name) if name in order else 9)


def draw_validation(result: Any, title: str, *, wall_m: float | None = None) -> Drawn:
    """Model validation: each recorded signal against the plant model's prediction.

    :param result: a :class:`~quadfloat_ros.analysis.replay.ValidationResult`.
    :param title: the figure title (the bag name).
    :param wall_m: :func:`wall_limit_m`, drawn on the x and y panels when the vehicle
        comes near it; ``None`` draws no wall.
    :return: the figure; marks ``'wall'`` holds the wall lines.
    """
    fits = sorted(result.fits, key=lambda f: _signal_order(f.name))
    rows = max(1, (len(fits) + 1) // 2)
    with styled() as plt:
        fig, axes = plt.subplots(
            rows, 2, figsize=(9.0, 2.3 * rows + 0.6), sharex=True, squeeze=False
        )
        drawn = Drawn(fig)
        for k, f in enumerate(fits):
            ax = axes[k % rows][k // rows]
            ax.plot(f.t_s, f.measured, color=COLOURS.get(f.name, 'C0'), label='recorded')
            ax.plot(f.t_s, f.predicted, **MODEL_STYLE, label='model')
            fit = f'fit {f.fit_pct:.1f} %' if f.fit_pct is not None else 'not assessable'
            sym = SYMBOLS.get(f.name, f.name)
            ax.set_title(f'{sym} ({f.name}): {fit}' if sym != f.name else f'{sym}: {fit}')
            ax.set_ylabel(axis_label(f.name, f.unit))
            if f.name in ('x', 'y'):
                _wall(drawn, ax, np.concatenate([f.measured, f.predicted]), wall_m)
        for k in range(len(fits), rows * 2):
            axes[k % rows][k // rows].set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel('time t (s)')
        axes[0][0].legend(loc='best')
        if 'wall' in drawn.marks:
            fig.legend(handles=drawn.marks['wall'][:1], loc='outside lower center')
        src = 'ground truth' if result.source == 'ground_truth' else 'IMU and LiDAR'
        fig.suptitle(
            f'Model validation: {title}\nrecorded {src} against the plant model '
            f'driven by motors/thrust_cmd'
        )
    return drawn


def draw_steps(analysis: Any, title: str, *, wall_m: float | None = None) -> Drawn:
    """Step responses of a recorded run: every step's rise, peak and settling marked.

    :param analysis: a :class:`~quadfloat_ros.analysis.replay.StepAnalysis`.
    :param title: the figure title (the bag name).
    :param wall_m: :func:`wall_limit_m`, drawn on the x and y panels when the vehicle
        comes near it; ``None`` draws no wall.
    :return: the figure; marks ``'step'`` holds one line per analysed step.
    """
    # x, y, then ψ: the paper's order, positions before the heading.
    order = {'x': 0, 'y': 1, 'yaw': 2}
    traces = sorted(dict(analysis.traces).items(), key=lambda kv: order.get(kv[0], 9))
    n = max(1, len(traces))
    with styled() as plt:
        fig, axes = plt.subplots(n, 1, figsize=(7.0, 2.4 * n + 0.8), sharex=True, squeeze=False)
        drawn = Drawn(fig)
        for ax, (signal, (t, ref, y)) in zip(axes[:, 0], traces):
            sym = SYMBOLS.get(signal, signal)
            ax.plot(t, ref, **REFERENCE_STYLE, drawstyle='steps-post', label=f'setpoint {sym}$_d$')
            ax.plot(t, y, color=COLOURS.get(signal, 'C0'), label=f'{sym} response')
            first = True
            for row in analysis.rows:
                if row.signal != signal:
                    continue
                m = row.metrics
                drawn.mark('step', ax.axvline(m.step_time_s, color='0.6', lw=0.7, ls=':'))
                marks = (
                    ('rise', m.rise_time_s, m.target, 'rise'),
                    ('peak', m.peak_time_s, m.peak_value, 'peak'),
                    ('settling', m.settling_time_s, m.target, '2 % settling'),
                )
                for metric, after_s, value, label in marks:
                    if after_s is None:
                        continue  # not reached in the window
                    at_s = m.step_time_s + after_s
                    marker = _marker(ax, at_s, value, metric, 'ours', label if first else None)
                    drawn.mark(metric, marker)
                first = False
            ax.set_ylabel(axis_label(signal, _UNITS.get(signal)))
            if signal in ('x', 'y'):
                _wall(drawn, ax, y, wall_m)
            ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        axes[-1][0].set_xlabel('time t (s)')
        fig.suptitle(f'Step responses: {title} ({analysis.source.replace("_", " ")})')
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
