# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the shared figure module on synthetic runs with known steps."""

import itertools
import math
from pathlib import Path
import struct

import numpy as np
import pytest

from quadfloat_ros.analysis import paper, plotting
from quadfloat_ros.sim.closed_loop import Trajectory

STAIR_RAD = 0.1745
PERIOD_S = 5.0
DT_S = 0.01


def _second_order(t: np.ndarray, wn: float = 6.0, zeta: float = 0.35) -> np.ndarray:
    """Unit step response of a damped second-order system (0 for t < 0)."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    tt = np.clip(t, 0.0, None)
    y = 1.0 - np.exp(-zeta * wn * tt) * (
        np.cos(wd * tt) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * tt)
    )
    return np.where(t >= 0.0, y, 0.0)


def _trajectory(t: np.ndarray, states: np.ndarray, setpoints: np.ndarray, name: str) -> Trajectory:
    nan4 = np.full((len(t), 4), math.nan)
    return Trajectory(
        t_s=t,
        states=states,
        setpoints=setpoints,
        measured=np.full((len(t), 3), math.nan),
        wrench_commanded=nan4,
        wrench_achieved=nan4,
        thrusts_n=nan4,
        lidar_ticks=(),
        scenario_name=name,
        sensors='models',
        physics_dt_s=DT_S,
    )


def _staircase(n_stairs: int) -> Trajectory:
    """psi_d climbs ``n_stairs`` stairs every 5 s from 5 s; psi follows each one."""
    t = np.arange(0.0, PERIOD_S * (n_stairs + 1), DT_S)
    psi_d = STAIR_RAD * np.clip(np.floor(t / PERIOD_S), 0, n_stairs)
    psi = sum(STAIR_RAD * _second_order(t - PERIOD_S * k) for k in range(1, n_stairs + 1))
    states = np.zeros((len(t), 12))
    states[:, 5] = psi
    setpoints = np.zeros((len(t), 3))
    setpoints[:, 2] = psi_d
    return _trajectory(t, states, setpoints, 'psi-staircase')


def _y_step() -> Trajectory:
    t = np.arange(0.0, 60.0, DT_S)
    states = np.zeros((len(t), 12))
    states[:, 1] = 0.1 * _second_order(t - 5.0, wn=0.6, zeta=0.3)
    states[:, 3] = 0.01 * np.sin(0.5 * t)
    setpoints = np.zeros((len(t), 3))
    setpoints[:, 1] = np.where(t >= 5.0, 0.1, 0.0)
    return _trajectory(t, states, setpoints, 'y-step')


def _rows(signal: str):
    return [r for r in paper.TABLE_1 if r.signal == signal]


def _labels(fig):
    return [ax.get_ylabel() for ax in fig.axes] + [ax.get_xlabel() for ax in fig.axes]


@pytest.mark.parametrize('n_stairs', [2, 4])
def test_staircase_marks_every_stair(n_stairs):
    traj = _staircase(n_stairs)
    stairs = [paper.psi_stair_metrics(traj, k) for k in range(n_stairs)]
    drawn = plotting.draw_psi_staircase(traj, stairs, _rows('psi'))
    try:
        assert len(drawn.marks['stair']) == n_stairs
        texts = [a.get_text() for a in drawn.marks['stair']]
        assert [t.split(' →')[0] for t in texts] == [f'stair {k + 1}' for k in range(n_stairs)]
        # Each stair's peak marked; the first also with Table 1's two peaks.
        assert len(drawn.marks['peak']) == n_stairs + 2
        for stair, art in zip(stairs[1:], drawn.marks['peak'][3:]):
            assert art.get_xdata()[0] == pytest.approx(stair.step_time_s + stair.peak_time_s)
        ax = drawn.figure.axes[0]
        assert ax.get_ylabel() == 'ψ (rad)' and '(s)' in ax.get_xlabel()
        # Every box lies inside the axes horizontally (the last one right-aligned).
        drawn.figure.canvas.draw()
        box = ax.get_window_extent()
        extents = [ann.get_window_extent() for ann in drawn.marks['stair']]
        for ext, ann in zip(extents, drawn.marks['stair']):
            assert box.x0 - 1 <= ext.x0 and ext.x1 <= box.x1 + 1, ann.get_text()
        for left, right in itertools.pairwise(extents):  # no box covers the next one
            assert left.x1 <= right.x0 + 1
        # ... nor the curves' legend.
        legend = ax.get_legend().get_window_extent()
        assert all(not ext.overlaps(legend) for ext in extents)
    finally:
        plotting.pyplot().close(drawn.figure)


def test_y_step_marks_table1_and_labels_greek_with_units():
    traj = _y_step()
    metrics = paper.y_step_metrics(traj)
    drawn = plotting.draw_y_step(traj, metrics, _rows('y'), tilt_limit_rad=0.1)
    try:
        for metric in ('rise', 'peak', 'settling'):
            assert len(drawn.marks[metric]) == 3, metric  # ours, paper sim., paper exp.
        labels = [a.get_label() for a in drawn.marks['peak']]
        assert any('sim.: 8.9 s, 0.16 m' in lab for lab in labels), labels
        ours = drawn.marks['peak'][0]
        assert ours.get_ydata()[0] == pytest.approx(metrics.peak_value)
        assert not ours.get_clip_on()  # a mark at the axes' edge is drawn whole
        text = ' '.join(_labels(drawn.figure))
        assert 'y (m)' in text and 'φ' in text and 'θ' in text and '(rad)' in text
        assert all(ax.xaxis._major_tick_kw.get('gridOn') for ax in drawn.figure.axes)
        assert len(drawn.figure.legends) == 1  # Table 1's legend, under the axes
    finally:
        plotting.pyplot().close(drawn.figure)


def test_impulse_angles_in_order_and_the_wall_drawn_when_near():
    t = np.arange(0.0, 10.0, DT_S)
    states = np.zeros((len(t), 12))
    states[:, 3] = 0.05 * np.exp(-t)
    states[:, 1] = -0.57 * np.clip(t / 6.0, 0.0, 1.0)
    traj = _trajectory(t, states, np.full((len(t), 3), math.nan), 'roll-impulse')
    wall = plotting.wall_limit_m(1.5, 0.177)
    assert wall == pytest.approx(0.573)
    drawn = plotting.draw_impulse(traj, 'roll-impulse', wall_m=wall)
    try:
        ax1, ax2 = drawn.figure.axes
        assert [line.get_label() for line in ax1.get_lines()] == ['φ', 'θ', 'ψ']
        assert [line.get_color() for line in ax1.get_lines()] == [
            plotting.COLOURS[a] for a in plotting.ANGLE_ORDER
        ]
        assert 'φ, θ, ψ (rad)' in ax1.get_ylabel() and '(m)' in ax2.get_ylabel()
        assert sorted(line.get_ydata()[0] for line in drawn.marks['wall']) == pytest.approx(
            [-wall, wall]
        )
    finally:
        plotting.pyplot().close(drawn.figure)
    states[:, 1] = 0.01  # far from the wall: none drawn
    drawn = plotting.draw_impulse(traj, 'roll-impulse', wall_m=wall)
    assert 'wall' not in drawn.marks
    plotting.pyplot().close(drawn.figure)


def _png_size(path: Path):
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', data[16:24])


def test_save_writes_print_png_and_svg_twin(tmp_path):
    with plotting.styled() as plt:
        fig, ax = plt.subplots(figsize=(4.0, 3.0))
        ax.plot([0, 1], [0, 1])
    png, svg = plotting.save(fig, tmp_path / 'sub' / 'f.png')
    assert svg == tmp_path / 'sub' / 'f.svg' and b'<svg' in svg.read_bytes()[:1000]
    width, height = _png_size(png)
    assert plotting.PNG_DPI >= 200
    assert (width, height) == (4 * plotting.PNG_DPI, 3 * plotting.PNG_DPI)
    assert not plt.get_fignums()  # closed


def test_the_same_figure_saves_to_the_same_bytes(tmp_path):
    """PNG and SVG alike (matplotlib's SVG ids are salted at random and the file dated
    unless fixed): a figure drawn twice is the same file twice."""
    out = []
    for name in ('a', 'b'):
        with plotting.styled() as plt:
            fig, ax = plt.subplots(figsize=(3.0, 2.0))
            ax.plot([0, 1, 2], [0, 1, 0], label='φ')
            ax.legend()
        out.append([p.read_bytes() for p in plotting.save(fig, tmp_path / f'{name}.png')])
    assert out[0][0] == out[1][0] and out[0][1] == out[1][1]


def test_axis_label_symbols_and_units():
    assert plotting.axis_label('roll') == 'φ (rad)'
    assert plotting.axis_label('pitch') == 'θ (rad)'
    assert plotting.axis_label('yaw') == 'ψ (rad)'
    assert plotting.axis_label('y') == 'y (m)'
    assert plotting.axis_label('psi', 'deg') == 'ψ (deg)'


def test_style_does_not_leak_into_global_rcparams():
    import matplotlib

    before = dict(matplotlib.rcParams)
    with plotting.styled():
        assert matplotlib.rcParams['axes.grid']
    assert dict(matplotlib.rcParams) == before


def test_validation_orders_angles_first_and_draws_the_wall_on_positions():
    from types import SimpleNamespace

    t = np.arange(0.0, 5.0, DT_S)
    near = 0.56 * np.clip(t / 4.0, 0.0, 1.0)

    def fit(name, unit, values):
        return SimpleNamespace(
            name=name, unit=unit, t_s=t, measured=values, predicted=values, fit_pct=99.0
        )

    fits = (
        fit('x', 'm', near),
        fit('yaw', 'rad', 0 * t),
        fit('roll', 'rad', 0.01 * t),
        fit('y', 'm', 0 * t),
        fit('pitch', 'rad', 0 * t),
        fit('z', 'm', 0 * t),
    )
    result = SimpleNamespace(fits=fits, source='ground_truth')
    drawn = plotting.draw_validation(result, 'bag', wall_m=0.573)
    try:
        left = [ax.get_ylabel() for ax in drawn.figure.axes[0::2]]
        assert left == ['φ (rad)', 'θ (rad)', 'ψ (rad)']
        assert [ax.get_ylabel() for ax in drawn.figure.axes[1::2]] == ['x (m)', 'y (m)', 'z (m)']
        assert len(drawn.marks['wall']) == 2  # on x only: y stays far from the wall
    finally:
        plotting.pyplot().close(drawn.figure)
