#!/usr/bin/env python3
# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The paper's y step on moving water: the roll and pitch the pool's waves give.

Runs the pure closed loop (``quadfloat_ros.sim.closed_loop.simulate``, what the graph
equals; ideal sensors, so that the sensor noise's own roll does not hide the waves') of
the ``y-step`` scenario (0.1 m at 5 s, 200 s) on flat water and with
``environment.waves_*`` on: the pool's modes driven by the hull at two damping ratios,
and with ambient waves too.  For each it prints the wave band (0.2-2 Hz, scipy's
Butterworth, causal: the pool's modes are at 0.34-0.77 Hz, the closed loop's own motion
mostly below 0.1 Hz) of the roll's and pitch's difference from flat water as RMS and
peak in windows (still before the step, moving, the paper's 80-90 s, late), the band's
strongest period (Welch), and the y oscillation about its final value after 80 s
against the paper's "about 10 % from the steady state".  Writes
``docs/waves_y_step.png`` (and ``.svg``) unless ``--no-figure``.  docs/waves.md
("Against the paper") has the results and what they say.

Run: ``.venv/bin/python bench/waves_y_step.py [--no-figure]`` (about 20 s).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadfloat_ros.analysis.plotting.style import axis_label, save, styled  # noqa: E402
from quadfloat_ros.model.dynamics import IPHI, ITHETA, IY  # noqa: E402
from quadfloat_ros.model.waves import sloshing_modes  # noqa: E402
from quadfloat_ros.params import load_config  # noqa: E402
from quadfloat_ros.sim.closed_loop import simulate  # noqa: E402
from quadfloat_ros.sim.scenario import build_scenario  # noqa: E402

#: Windows (s): still water before the 5 s step, the move, the paper's 80-90 s, late.
WINDOWS = ((0.0, 5.0), (5.0, 30.0), (80.0, 90.0), (150.0, 200.0))
BAND_HZ = (0.2, 2.0)
#: The cases: label and environment.waves_* overrides (None: flat water).
CASES: tuple[tuple[str, dict[str, float | bool] | None], ...] = (
    ('flat water', None),
    ('modes, zeta 0.02', {'waves_enabled': True}),
    ('modes, zeta 0.005', {'waves_enabled': True, 'waves_damping_ratio': 0.005}),
    (
        'modes + ambient 0.5 mm',
        {'waves_enabled': True, 'waves_ambient_amplitude_m': 0.0005},
    ),
)


def band(x: np.ndarray, dt: float) -> np.ndarray:
    """The wave band of ``x`` (causal: nothing of the step leaks into the time before it)."""
    sos = signal.butter(4, BAND_HZ, btype='bandpass', fs=1.0 / dt, output='sos')
    return np.asarray(signal.sosfilt(sos, x))


def wave_part(run, flat, col: int) -> np.ndarray:
    """The state column on moving water less flat water's (flat water: its own)."""
    x = run.states[:, col]
    return x if run is flat else x - flat.states[:, col]


def strongest_period(x: np.ndarray, dt: float) -> float:
    """The period (s) of the largest Welch PSD value in the wave band."""
    f, p = signal.welch(x, fs=1.0 / dt, nperseg=min(len(x), 4096))
    inside = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
    return float(1.0 / f[inside][np.argmax(p[inside])])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--no-figure', action='store_true', help='print the tables only')
    args = parser.parse_args(argv)
    cfg = load_config()
    scenario = build_scenario('y-step', cfg.scenario)
    env = cfg.environment
    modes = sloshing_modes(0.5 * env.pool_diameter_m, env.pool_water_depth_m, 3, 3)
    print(
        'pool modes (m, n): period s: ' + ', '.join(f'{m.m}{m.n}: {m.period_s:.3f}' for m in modes)
    )
    runs = {}
    for label, waves in CASES:
        c = cfg if waves is None else cfg.replace('environment', **waves)
        runs[label] = simulate(c, scenario, sensors='ideal')
    t = runs['flat water'].t_s
    dt = float(t[1] - t[0])
    head = ' | '.join(f'{a:.0f}-{b:.0f} s' for a, b in WINDOWS)
    flat = runs['flat water']
    for name, col in (('roll', IPHI), ('pitch', ITHETA)):
        print(
            f'\n{name}, wave band (moving water: of the difference from flat water) RMS / peak '
            f'(mrad): case | {head} | period (s) 5-60 s'
        )
        for label, run in runs.items():
            x = band(wave_part(run, flat, col), dt)
            cells = []
            for a, b in WINDOWS:
                m = (t >= a) & (t < b)
                rms, peak = np.sqrt(np.mean(x[m] ** 2)), np.abs(x[m]).max()
                cells.append(f'{1e3 * rms:.4f} / {1e3 * peak:.4f}')
            m = (t >= 5.0) & (t < 60.0)
            period = strongest_period(x[m], dt) if np.abs(x[m]).max() > 1e-9 else math.nan
            print(f'{label} | ' + ' | '.join(cells) + f' | {period:.2f}')
    print('\ny after 80 s about its final value: std, peak-to-peak (mm); peak y (m)')
    for label, run in runs.items():
        y = run.states[:, IY]
        late = y[t >= 80.0] - y[-1]
        print(f'{label} | {1e3 * late.std():.3f} | {1e3 * np.ptp(late):.3f} | {y.max():.4f}')
    if not args.no_figure:
        figure(runs, t, dt, modes, ROOT / 'docs' / 'waves_y_step.png')
    return 0


def figure(runs: dict, t: np.ndarray, dt: float, modes: list, path: Path) -> None:
    """Roll on flat and moving water; the hull-driven part's wave band and its PSD."""
    with styled() as plt:
        fig, axes = plt.subplots(3, 1, figsize=(7.0, 7.5), constrained_layout=True)
        colour = {label: f'C{i}' for i, label in enumerate(runs)}
        flat = runs['flat water']
        m = (t >= 5.0) & (t < 60.0)
        for label, run in runs.items():
            axes[0].plot(t, run.states[:, IPHI] * 1e3, lw=0.8, color=colour[label], label=label)
            if run is flat or 'ambient' in label:
                continue
            x = band(wave_part(run, flat, IPHI), dt)
            axes[1].plot(t, x * 1e6, lw=0.8, color=colour[label], label=label)
            f, p = signal.welch(x[m], fs=1 / dt, nperseg=4096)
            axes[2].semilogy(f, p, lw=0.8, color=colour[label], label=label)
        axes[0].set_xlim(0, 100)
        axes[0].set_ylabel(axis_label('roll', 'mrad'))
        axes[0].set_title('y step (0.1 m at 5 s): roll on flat and on moving water')
        axes[1].set_xlim(0, 100)
        axes[1].set_ylabel('hull-driven roll, 0.2-2 Hz (µrad)')
        axes[1].set_xlabel('t (s)')
        axes[1].axvspan(80, 90, color='0.9', zorder=0, label="the paper's 80-90 s")
        for mode in modes:
            if mode.m == 1:  # the family a hull moving through the centre drives most
                axes[2].axvline(1 / mode.period_s, color='0.5', ls=':', lw=0.8)
        axes[2].set_xlim(0.2, 2.0)
        axes[2].set_ylim(1e-16, 1e-9)
        axes[2].set_xlabel('f (Hz); dotted: the pool modes (1, 1), (1, 2), (1, 3)')
        axes[2].set_ylabel('its PSD, 5-60 s (rad²/Hz)')
        for ax in axes:
            ax.legend(loc='upper right')
        save(fig, path)


if __name__ == '__main__':
    raise SystemExit(main())
