# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One run's time series: an open-loop impulse, and a recorded run's model validation
and step responses, with the pool wall where the vehicle comes near it.

``quadfloat paper`` draws :func:`draw_impulse`, ``quadfloat validate``
:func:`draw_validation` and ``quadfloat analyze`` :func:`draw_steps` and
:func:`draw_disturbance` (the estimate against the truth); all in the style of
:mod:`~quadfloat_ros.analysis.plotting.style`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadfloat_ros.analysis.plotting.style import (
    ANGLE_ORDER,
    COLOURS,
    MODEL_STYLE,
    REFERENCE_STYLE,
    SYMBOLS,
    UNITS,
    Drawn,
    axis_label,
    metric_marker,
    plot_states,
    styled,
)

__all__ = ['wall_limit_m', 'draw_impulse', 'draw_validation', 'draw_steps', 'draw_disturbance']


def wall_limit_m(pool_diameter_m: float, hull_radius_m: float) -> float:
    """How far the hull's centre can go from the pool's centre: pool radius - hull radius.

    :param pool_diameter_m: ``environment.pool_diameter_m``.
    :param hull_radius_m: ``vehicle.hull_radius_m``.
    :return: the limit in m.
    """
    return 0.5 * pool_diameter_m - hull_radius_m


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
        plot_states(ax1, traj, ANGLE_ORDER)
        ax1.set_ylabel('attitude φ, θ, ψ (rad)')
        fig.suptitle(f"{name}: 1.5 s torque impulse, open loop (cf. the paper's model validation)")
        ax1.legend(loc='best')
        plot_states(ax2, traj, ('x', 'y'))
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
    return (0 if UNITS.get(name) == 'rad' else 1, order.index(name) if name in order else 9)


def draw_validation(result: Any, title: str, *, wall_m: float | None = None) -> Drawn:
    """Model validation: each recorded signal against the plant model's prediction.

    :param result: a :class:`~quadfloat_ros.analysis.validation.ValidationResult`.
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
                    marker = metric_marker(
                        ax, at_s, value, metric, 'ours', label if first else None
                    )
                    drawn.mark(metric, marker)
                first = False
            ax.set_ylabel(axis_label(signal, UNITS.get(signal)))
            if signal in ('x', 'y'):
                _wall(drawn, ax, y, wall_m)
            ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        axes[-1][0].set_xlabel('time t (s)')
        fig.suptitle(f'Step responses: {title} ({analysis.source.replace("_", " ")})')
    return drawn


def draw_disturbance(comparison: Any, title: str) -> Drawn:
    """The disturbance estimate against the plant's truth: force x, y and torque z.

    :param comparison: a :class:`~quadfloat_ros.analysis.disturbance.DisturbanceComparison`.
    :param title: the figure title (the bag name).
    :return: the figure; marks ``'settled'`` holds the line where the RMS window starts.
    """
    from quadfloat_ros.analysis.disturbance import AXES

    c = comparison
    with styled() as plt:
        fig, axes = plt.subplots(3, 1, figsize=(7.0, 8.0), sharex=True, squeeze=False)
        drawn = Drawn(fig)
        start = float(c.t_s[0] + c.settle_s)
        for k, (ax, (_, unit, field), err) in enumerate(zip(axes[:, 0], AXES, c.rms_error)):
            ax.plot(c.t_s, c.truth[:, k], **REFERENCE_STYLE, label=f'true {field}')
            ax.plot(c.t_s, c.estimate[:, k], color=f'C{k}', label=f'estimated {field}')
            drawn.mark(
                'settled',
                ax.axvline(
                    start,
                    color='0.6',
                    lw=0.7,
                    ls=':',
                    label=f'settled: RMS error {err:.3g} {unit}',
                ),
            )
            ax.set_ylabel(f'{field} ({unit})')
            ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        axes[-1][0].set_xlabel('time t (s)')
        fig.suptitle(f'Disturbance estimate against the truth: {title}')
    return drawn
