# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance estimator side by side with the PI alone, in the pure closed loop.

Run: ``.venv/bin/python bench/bench_disturbance.py [--no-write]``.

Every case runs twice through :func:`quadfloat_ros.sim.closed_loop.simulate` with the
sensor models (the nodes' seeds), once with the PI alone and once with the estimator's
force fed forward (``controller.disturbance_feedforward``):

* **hold** (30 s at the start pose) and the paper's **y step** (0.1 m at 5 s, 200 s)
  in a steady current of 0.05 and 0.1 m/s at 0, 45 and 90 degrees to the vehicle (odom
  x is the vehicle's heading);
* a **current step**: still water, then 0.1 m/s across the vehicle from 10 s on, holding;
  the recovery time is from the step until the position error is back within
  ``RECOVERY_BAND_M`` for good;
* **gusts**: the plant's Gauss-Markov current (``environment.current_gust_std_m_s``,
  ``current_time_constant_s``, seeded), on x and y independently, no steady part: the
  force ``D g(t)`` on each axis is first-order filtered white noise, one-sided spectrum
  ``S_F(f) = 4 sigma^2 tau D^2 / (1 + (2 pi f tau)^2)``;
* the **envelope**: the closed form of the strongest current the configured loops can
  balance (the roll/pitch torque limit gives the tilt ``tau_max / K``, under the
  supervisor's ``max_tilt_rad``; the tilted base thrust gives ``F = T sin(tilt)``,
  against ``D v``), and, swept in the loop with the feed-forward on, the strongest
  current it holds station against (steady error < ``HOLD_BAND_M``, tilt under the
  supervisor's limit) and makes headway against (a 0.1 m step upstream, then held
  there within ``HOLD_BAND_M``).

Every run is checked: finite states, and the vehicle moved (a current that does not
move the hull would make the comparison empty).  The tables are printed and written into
the ``## Measured`` section of ``docs/disturbances.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
import re
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadfloat_ros.control.controllers import TiltStiffness  # noqa: E402
from quadfloat_ros.model.current import WaterCurrent  # noqa: E402
from quadfloat_ros.params import Config, load_config  # noqa: E402
from quadfloat_ros.sim.closed_loop import Trajectory, simulate  # noqa: E402
from quadfloat_ros.sim.scenario import Scenario, hold, y_step  # noqa: E402

COMMAND = '.venv/bin/python bench/bench_disturbance.py'
SECTION = '## Measured'
SPEEDS_M_S = (0.05, 0.1)
ANGLES_DEG = (0, 45, 90)
HOLD_S = 30.0
STEP_AT_S = 10.0
STEP_SPEED_M_S = 0.1
STEP_RUN_S = 600.0
RECOVERY_BAND_M = 0.01
RECOVERY_BAND_WIDE_M = 0.02
GUST_STD_M_S = 0.05
GUST_TAU_S = 5.0
GUST_RUN_S = 300.0
HOLD_BAND_M = 0.02
ENVELOPE_SPEEDS_M_S = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.4)
ENVELOPE_RUN_S = 60.0
GOAL_RECOVERY = 5.0
GOAL_GUSTS = 3.0


class SteppedCurrent(WaterCurrent):
    """The environment's current from ``at_s`` on, still water before."""

    def __init__(self, config: Config, at_s: float) -> None:
        super().__init__(config.environment)
        self.at_s = at_s

    def velocity(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """Zero before the step, the field after."""
        if t_s < self.at_s:
            return (0.0, 0.0)
        return super().velocity(t_s, x_m, y_m)


def configured(
    base: Config,
    feedforward: bool,
    speed: float = 0.0,
    angle_rad: float = 0.0,
    gust_std: float = 0.0,
) -> Config:
    """The configuration of one run."""
    env = dataclasses.replace(
        base.environment,
        current_speed_m_s=speed,
        current_direction_rad=angle_rad,
        current_gust_std_m_s=gust_std,
        current_time_constant_s=GUST_TAU_S
        if gust_std
        else base.environment.current_time_constant_s,
    )
    ctl = dataclasses.replace(base.controller, disturbance_feedforward=feedforward)
    return dataclasses.replace(base, environment=env, controller=ctl)


def run_still(config: Config, scenario: Scenario) -> Trajectory:
    """A checked run in still water (nothing need move: only finite)."""
    tr = simulate(config, scenario, sensors='models')
    if not np.all(np.isfinite(tr.states)):
        raise RuntimeError(f'{scenario.name}: non-finite state')
    return tr


def run(config: Config, scenario: Scenario, current: WaterCurrent | None = None) -> Trajectory:
    """One checked run: finite, and the vehicle moved."""
    tr = simulate(config, scenario, sensors='models', current=current)
    if not np.all(np.isfinite(tr.states)):
        raise RuntimeError(f'{scenario.name}: non-finite state')
    moved = np.hypot(tr.column('x') - tr.column('x')[0], tr.column('y') - tr.column('y')[0])
    if not moved.max() > 1e-3:
        raise RuntimeError(f'{scenario.name}: the vehicle did not move ({moved.max():.2e} m)')
    return tr


@dataclasses.dataclass(frozen=True)
class Metrics:
    """What one run is judged by."""

    rms_m: float
    peak_m: float
    steady_m: float
    rms_heading_rad: float
    peak_heading_rad: float
    thrust_n: float
    rms_tilt_torque_n_m: float
    peak_tilt_rad: float
    recovery_s: float | None = None


def metrics(tr: Trajectory, after_s: float = 0.0) -> Metrics:
    """Position and heading errors against the setpoint (true state), from ``after_s``."""
    keep = tr.t_s >= after_s
    e = np.hypot(tr.column('x') - tr.setpoints[:, 0], tr.column('y') - tr.setpoints[:, 1])[keep]
    h = np.abs(np.angle(np.exp(1j * (tr.column('psi') - tr.setpoints[:, 2]))))[keep]
    tilt = np.arccos(np.cos(tr.column('phi')) * np.cos(tr.column('theta')))[keep]
    last = e[-max(1, len(e) // 10) :]
    return Metrics(
        float(np.sqrt(np.mean(e**2))),
        float(e.max()),
        float(last.mean()),
        float(np.sqrt(np.mean(h**2))),
        float(h.max()),
        float(tr.thrusts_n[keep].sum(axis=1).mean()),
        float(np.sqrt(np.mean(tr.wrench_commanded[keep, 1:3] ** 2))),
        float(tilt.max()),
    )


def recovery_s(tr: Trajectory, at_s: float, band_m: float) -> float | None:
    """Time from ``at_s`` until the error is within ``band_m`` for good (None: never)."""
    e = np.hypot(tr.column('x') - tr.setpoints[:, 0], tr.column('y') - tr.setpoints[:, 1])
    after = tr.t_s >= at_s
    outside = np.nonzero(after & (e > band_m))[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(e) - 1:
        return None
    return float(tr.t_s[last + 1] - at_s)


def _row(name: str, pi: Metrics, ff: Metrics) -> str:
    def pair(a: float, b: float, scale: float = 1e3, fmt: str = '.1f') -> str:
        return f'{a * scale:{fmt}} / {b * scale:{fmt}}'

    return (
        f'| {name} | {pair(pi.rms_m, ff.rms_m)} | {pair(pi.peak_m, ff.peak_m)} | '
        f'{pair(pi.steady_m, ff.steady_m)} | {pair(pi.rms_heading_rad, ff.rms_heading_rad)} | '
        f'{pair(pi.rms_tilt_torque_n_m, ff.rms_tilt_torque_n_m)} | '
        f'{pair(pi.peak_tilt_rad, ff.peak_tilt_rad)} |'
    )


HEADER = (
    '| case | RMS pos. error mm | peak mm | steady mm | RMS heading mrad | '
    'RMS roll/pitch torque mN m | peak tilt mrad |\n|---|---|---|---|---|---|---|'
)


def side_by_side(base: Config) -> tuple[list[str], dict[str, tuple[Metrics, Metrics]]]:
    """The hold and y-step table under steady currents."""
    rows, results = [], {}
    p = base.scenario
    for scenario in (hold(HOLD_S), y_step(p.y_step_time_s, p.y_step_size_m, p.y_step_duration_s)):
        for speed in SPEEDS_M_S:
            for angle in ANGLES_DEG:
                a = math.radians(angle)
                pair = (
                    metrics(run(configured(base, False, speed, a), scenario)),
                    metrics(run(configured(base, True, speed, a), scenario)),
                )
                name = f'{scenario.name}, {speed} m/s at {angle} deg'
                results[name] = pair
                rows.append(_row(name, *pair))
    return rows, results


def current_step(base: Config) -> tuple[Metrics, Metrics, float | None, float | None]:
    """Still water, then 0.1 m/s across the vehicle from ``STEP_AT_S``: recovery.

    :return: PI alone, with the estimator, and the two recoveries to the wide band.
    """
    out, wide = [], []
    for ff in (False, True):
        cfg = configured(base, ff, STEP_SPEED_M_S, math.pi / 2)
        tr = run(cfg, hold(STEP_RUN_S), SteppedCurrent(cfg, STEP_AT_S))
        m = dataclasses.replace(
            metrics(tr, STEP_AT_S), recovery_s=recovery_s(tr, STEP_AT_S, RECOVERY_BAND_M)
        )
        out.append(m)
        wide.append(recovery_s(tr, STEP_AT_S, RECOVERY_BAND_WIDE_M))
    return out[0], out[1], wide[0], wide[1]


def gusts(base: Config) -> tuple[Metrics, Metrics]:
    """The Gauss-Markov current alone, held station against."""
    a, b = (
        metrics(run(configured(base, ff, gust_std=GUST_STD_M_S), hold(GUST_RUN_S)), 20.0)
        for ff in (False, True)
    )
    return a, b


def envelope_closed_form(base: Config) -> tuple[float, float, float]:
    """(tilt rad, force N, current m/s) the configured loops can balance at most."""
    k = TiltStiffness.of_vehicle(base.vehicle)
    tilt = min(
        base.controller.torque_limit_roll_pitch_n_m / min(k.roll_n_m_rad, k.pitch_n_m_rad),
        base.supervisor.max_tilt_rad,
    )
    force = base.controller.base_thrust_n * math.sin(tilt)
    return tilt, force, force / base.vehicle.damping_linear[1]


def envelope(base: Config) -> list[tuple[float, bool, bool, float, float]]:
    """(speed, holds, headway, steady error m, peak tilt rad) across the vehicle, FF on."""
    rows = []
    for speed in ENVELOPE_SPEEDS_M_S:
        cfg = configured(base, True, speed, math.pi / 2)
        try:
            held = metrics(run(cfg, hold(ENVELOPE_RUN_S)))
            holds = (
                held.steady_m < HOLD_BAND_M and held.peak_tilt_rad < base.supervisor.max_tilt_rad
            )
            # Headway: the paper's step, upstream (the current pushes +y), reached and
            # held there (not run past into the upstream wall).
            up = metrics(run(cfg, y_step(5.0, -0.1, ENVELOPE_RUN_S)))
            headway = up.steady_m < HOLD_BAND_M
            rows.append((speed, bool(holds), headway, held.steady_m, held.peak_tilt_rad))
        except RuntimeError:  # a non-finite state: out of the envelope
            rows.append((speed, False, False, math.inf, math.inf))
    return rows


def _fmt_s(v: float | None, run_s: float) -> str:
    return f'> {run_s - STEP_AT_S:.0f} s (not within the run)' if v is None else f'{v:.1f} s'


def section(base: Config) -> str:
    """Measure everything; return the markdown section."""
    t0 = time.monotonic()
    rows, _ = side_by_side(base)
    step_pi, step_ff, wide_pi, wide_ff = current_step(base)
    still_pi, still_ff = (
        metrics(run_still(configured(base, ff), hold(GUST_RUN_S)), 20.0) for ff in (False, True)
    )
    gust_pi, gust_ff = gusts(base)
    tilt, force, v_max = envelope_closed_form(base)
    env_rows = envelope(base)
    elapsed = time.monotonic() - t0
    thrusts = step_pi.thrust_n

    d = base.vehicle.damping_linear[1]
    rec_pi = step_pi.recovery_s if step_pi.recovery_s is not None else math.inf
    rec_ff = step_ff.recovery_s if step_ff.recovery_s is not None else math.inf
    ratio_rec = rec_pi / rec_ff if rec_ff > 0 else math.inf
    ratio_gust = gust_pi.rms_m / gust_ff.rms_m
    met = lambda ok: 'met' if ok else 'missed'  # noqa: E731
    lines = [
        SECTION,
        '',
        f'`{COMMAND}` (pure closed loop, sensor models, the default configuration;'
        f' {elapsed:.0f} s on this machine). Each cell: PI alone / with the estimator fed'
        ' forward. Errors are the true position against the setpoint; "steady" the mean'
        ' over the last tenth of the run; the torque is the commanded roll and pitch torque'
        " (the actuators' work: the collective thrust is held at controller.base_thrust_n,"
        f' {base.controller.base_thrust_n} N, in every run: the four motors sum to'
        f' {thrusts:.3f} N on average after the current step, PI alone).',
        '',
        "### Steady currents: hold (30 s) and the paper's y step (200 s)",
        '',
        HEADER,
        *rows,
        '',
        f'### Current step: still water, then {STEP_SPEED_M_S} m/s across the vehicle at'
        f' {STEP_AT_S:.0f} s',
        '',
        'Recovery: from the step until the error is within'
        f' {RECOVERY_BAND_M * 1e3:.0f} mm for good.',
        '',
        HEADER,
        _row('after the step', step_pi, step_ff),
        '',
        f'Recovery time: PI alone {_fmt_s(step_pi.recovery_s, STEP_RUN_S)}, with the'
        f' estimator {_fmt_s(step_ff.recovery_s, STEP_RUN_S)}: **{ratio_rec:.0f}x** faster'
        f' (goal {GOAL_RECOVERY:.0f}x: **{met(ratio_rec >= GOAL_RECOVERY)}**). To within'
        f' {RECOVERY_BAND_WIDE_M * 1e3:.0f} mm: {_fmt_s(wide_pi, STEP_RUN_S)} and'
        f' {_fmt_s(wide_ff, STEP_RUN_S)}.',
        '',
        '### The price: still water',
        '',
        "The feed-forward passes the estimate's error to the hull, and the position loop is"
        ' soft (kp_y T / K = 0.1 N/m: 1 mN of force error holds 10 mm), so in still water the'
        ' estimator makes the hold noisier, not better:',
        '',
        HEADER,
        _row(f'still water, {GUST_RUN_S:.0f} s from 20 s', still_pi, still_ff),
        '',
        f'### Gusts: Gauss-Markov current, std {GUST_STD_M_S} m/s per axis,'
        f' tau {GUST_TAU_S:.0f} s',
        '',
        f'Force on each axis: std {d * GUST_STD_M_S * 1e3:.1f} mN, one-sided spectrum'
        f' `S_F(f) = 4 sigma^2 tau D^2 / (1 + (2 pi f tau)^2)` ='
        f' {4 * GUST_STD_M_S**2 * GUST_TAU_S * d**2 * 1e6:.2f} mN^2/Hz at 0 Hz, corner'
        f' {1 / (2 * math.pi * GUST_TAU_S) * 1e3:.0f} mHz; seed'
        f' `environment.current_seed` = {base.environment.current_seed}; {GUST_RUN_S:.0f} s,'
        ' measured from 20 s.',
        '',
        HEADER,
        _row('gusts', gust_pi, gust_ff),
        '',
        f'RMS position error **{ratio_gust:.1f}x** lower with the estimator (goal'
        f' {GOAL_GUSTS:.0f}x: **{met(ratio_gust >= GOAL_GUSTS)}**).',
        '',
        '### Envelope',
        '',
        f'Closed form: the roll/pitch torque limit'
        f' {base.controller.torque_limit_roll_pitch_n_m} N m holds the tilt {tilt:.3f} rad'
        f" (under the supervisor's {base.supervisor.max_tilt_rad} rad), the"
        f' {base.controller.base_thrust_n} N base thrust tilted that far gives'
        f' {force * 1e3:.0f} mN, which balances D v at **{v_max:.2f} m/s**. That is far'
        ' beyond the linear damping the plant was identified with (at most a few cm/s in'
        " the pool): read it as the loops' authority, not as a tested speed.",
        '',
        f'Swept with the feed-forward on, the current across the vehicle from t = 0'
        f' ({ENVELOPE_RUN_S:.0f} s runs): "holds" = steady error < {HOLD_BAND_M * 1e3:.0f} mm'
        ' and tilt under the supervisor\'s limit; "headway" = a 0.1 m step upstream, then'
        ' held there as well.',
        '',
        '| current m/s | holds | headway | steady error mm | peak tilt mrad |',
        '|---|---|---|---|---|',
        *(
            f'| {s} | {"yes" if h else "no"} | {"yes" if w else "no"} | {e * 1e3:.1f} |'
            f' {t * 1e3:.0f} |'
            for s, h, w, e, t in env_rows
        ),
        '',
    ]
    return '\n'.join(lines)


def write_section(path: Path, text_section: str) -> None:
    """Replace (or append) the ``## Measured`` section of ``path``."""
    text = path.read_text()
    pattern = re.compile(rf'^{re.escape(SECTION)}\n.*?(?=^## |\Z)', re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: text_section + '\n', text, count=1)
    else:
        text = text.rstrip('\n') + '\n\n' + text_section + '\n'
    path.write_text(text.rstrip('\n') + '\n')


def main(argv: list[str] | None = None) -> int:
    """Measure, print the tables and write them into docs/disturbances.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        '--no-write', action='store_true', help='print only; leave docs/disturbances.md alone'
    )
    args = parser.parse_args(argv)
    text = section(load_config())
    print(text)
    if not args.no_write:
        write_section(ROOT / 'docs' / 'disturbances.md', text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
