# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Second calibration: Table 1's *experimental* column, with the motor dynamics on.

Run from the repository root::

    .venv/bin/python bench/calibrate_experiment.py           # fit, then the table (~2 min)
    .venv/bin/python bench/calibrate_experiment.py --check   # the table of the YAML (~20 s)

The vehicle's parts (mass, inertia, hydrostatics), the roll/pitch damping, the base
thrust and the x/y design target (the paper's 5 s, pidtune's 60 deg request, given up
where it cannot be reached) are those of the first calibration (``bench/calibrate.py``).
The motors lag and delay as ``config/quadfloat.yaml`` says (``vehicle.motor_*``), and the
gains are designed *with* that motor model (``tuning.design_controller(...,
actuator=tuning.vehicle_actuator(vehicle))``).  Fitted to the experimental column (its
rise time, peak time and peak; its settling figures are in parentheses, "the final
value" of a run that never settled, and are not fitted):

* **psi**: the yaw damping D_N, the yaw rise-time target and the yaw phase-margin
  target, by Nelder-Mead on the worst deviation of the first psi stair of the closed
  loop (``closed_loop.simulate``, ideal sensors: the mixer's saturation matters here,
  so the linear model would not do);
* **y**: the sway damping D_X = D_Y and the x/y rise-time target, on a grid, on the first
  40 s of the y step.

Prints the YAML lines (``vehicle.damping_linear``, the gains) and the table against both
columns; ``docs/calibration.md`` gives the result and what it says.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import dataclasses
import math
from pathlib import Path
import sys
import time

from scipy import optimize

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadfloat_ros.analysis import paper
from quadfloat_ros.analysis.metrics import StepMetrics
from quadfloat_ros.control import tuning
from quadfloat_ros.params import Config, load_config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario

#: The y step is fitted on its first 40 s (rise and first peak are over by ~12 s).
Y_FIT_DURATION_S = 40.0
#: The motor model fitted with: lag 0.05 s + delay 0.135 s, the paper's 0.185 s in all.
MOTOR_DEFAULT = (0.05, 0.135)


def with_damping(cfg: Config, *, sway: float | None = None, yaw: float | None = None) -> Config:
    """``cfg`` with D_X = D_Y = ``sway`` and/or D_N = ``yaw``."""
    d = list(cfg.vehicle.damping_linear)
    if sway is not None:
        d[0] = d[1] = float(sway)
    if yaw is not None:
        d[5] = float(yaw)
    return cfg.replace('vehicle', damping_linear=d)


def with_gains(cfg: Config, **gains: float) -> Config:
    """``cfg`` with some controller gains replaced."""
    return cfg.replace('controller', **gains)


def exp_deviation(m: StepMetrics, signal: str) -> float:
    """Largest |deviation| in % of rise, peak time and peak from the experiment column."""
    values = {'rise_time_0_100_s': m.rise_time_s, 'peak_time_s': m.peak_time_s, 'peak': m.peak}
    worst = 0.0
    for r in paper.TABLE_1:
        if r.signal != signal or r.metric not in values:
            continue
        v = values[r.metric]
        if v is None or not math.isfinite(v):
            return math.inf
        worst = max(worst, 100.0 * abs(v - r.paper_exp) / r.paper_exp)
    return worst


def _yaw_gains(cfg: Config, rise_s: float, pm_deg: float) -> tuple[float, float]:
    plant = tuning.with_actuator(
        tuning.loop_plant('yaw', cfg.vehicle, cfg.controller.base_thrust_n),
        tuning.vehicle_actuator(cfg.vehicle),
    )
    d = tuning.design_pi_for_response_time(plant, rise_s, pm_deg, on_infeasible='lower_margin')
    return d.kp, d.ki


def psi_metrics(cfg: Config) -> StepMetrics:
    """The first stair of the psi staircase (10 s of it), ideal sensors."""
    tr = simulate(cfg, build_scenario('psi-staircase', cfg.scenario), duration_s=10.0)
    return paper.psi_stair_metrics(tr, 0)


def fit_yaw(
    cfg: Config, start: Sequence[float], verbose: bool = True
) -> tuple[float, float, float, float]:
    """Nelder-Mead over (D_N, yaw response time, yaw PM target); return them and the cost."""

    def cost(p: Sequence[float]) -> float:
        d_n, rise, pm = (float(v) for v in p)
        if not (0.001 < d_n < 1.0 and 0.1 < rise < 3.0 and 5.0 < pm < 85.0):
            return 1e3
        c = with_damping(cfg, yaw=d_n)
        try:
            kp, ki = _yaw_gains(c, rise, pm)
            dev = exp_deviation(psi_metrics(with_gains(c, kp_yaw=kp, ki_yaw=ki)), 'psi')
        except (tuning.DesignError, paper.PaperError, ValueError):
            return 1e3
        if verbose:
            print(f'    D_N {d_n:.4g}, t {rise:.4g} s, PM {pm:.4g} deg: {dev:.2f} %', flush=True)
        return dev

    res = optimize.minimize(
        cost,
        list(start),
        method='Nelder-Mead',
        options={'xatol': 1e-3, 'fatol': 0.05, 'maxfev': 150},
    )
    d_n, rise, pm = (float(v) for v in res.x)
    return float(f'{d_n:.4g}'), float(f'{rise:.4g}'), float(f'{pm:.4g}'), float(res.fun)


def y_metrics(cfg: Config, duration_s: float | None = Y_FIT_DURATION_S) -> StepMetrics:
    """The y step (its first ``duration_s``), ideal sensors."""
    tr = simulate(cfg, build_scenario('y-step', cfg.scenario), duration_s=duration_s)
    return paper.y_step_metrics(tr)


def _y_gains(cfg: Config, rise_s: float) -> tuple[float, float, float, float]:
    act = tuning.vehicle_actuator(cfg.vehicle)
    out = []
    for axis in ('x', 'y'):
        plant = tuning.with_actuator(
            tuning.loop_plant(axis, cfg.vehicle, cfg.controller.base_thrust_n), act
        )
        d = tuning.design_pi_for_response_time(
            plant,
            rise_s,
            paper.PAPER_DESIGN_TARGETS.phase_margin_xy_deg,
            on_infeasible='lower_margin',
        )
        out += [d.kp, d.ki]
    return out[0], out[1], out[2], out[3]


def fit_sway(
    cfg: Config, dampings: Sequence[float], rises: Sequence[float]
) -> tuple[float, float, float]:
    """Grid over (D_Y, x/y response time); return the best and its cost."""
    best = (math.inf, math.nan, math.nan)
    for d_y in dampings:
        c = with_damping(cfg, sway=d_y)
        for rise in rises:
            kpx, kix, kpy, kiy = _y_gains(c, rise)
            m = y_metrics(with_gains(c, kp_x=kpx, ki_x=kix, kp_y=kpy, ki_y=kiy))
            dev = exp_deviation(m, 'y')
            print(
                f'  D_Y {d_y:.4g}, response time {rise:.3g} s: rise {m.rise_time_s:.3f} s, '
                f'peak {m.peak:.4f} m at {m.peak_time_s:.2f} s -> worst {dev:.1f} %',
                flush=True,
            )
            if dev < best[0]:
                best = (dev, float(d_y), float(rise))
    return best[1], best[2], best[0]


def experiment_targets(yaw_rise_s: float, yaw_pm_deg: float, xy_rise_s: float) -> str:
    """The DesignTargets literal for analysis/paper.py."""
    return (
        f'DesignTargets(response_time_xy_s={xy_rise_s!r}, response_time_yaw_s={yaw_rise_s!r}, '
        f'phase_margin_xy_deg=60.0, phase_margin_yaw_deg={yaw_pm_deg!r}, '
        f"on_infeasible='lower_margin', definition='response_time')"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only the table of the YAML')
    parser.add_argument(
        '--motor',
        type=float,
        nargs=2,
        default=MOTOR_DEFAULT,
        metavar=('TAU_S', 'DELAY_S'),
        help='motor lag and delay to fit with (default 0.05 0.135: docs/model.md)',
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    cfg = load_config()
    if not args.check:
        tau, delay = args.motor
        cfg = cfg.replace('vehicle', motor_time_constant_s=tau, motor_delay_s=delay)
    act = tuning.vehicle_actuator(cfg.vehicle)
    print(f'motor model of config/quadfloat.yaml: {act.describe()}')
    if act.is_ideal:
        print('the configuration has no motor dynamics: nothing to calibrate', file=sys.stderr)
        return 2
    if not args.check:
        print('Yaw: D_N, yaw response time, yaw PM target (Nelder-Mead, closed loop)')
        d_n, yaw_rise, yaw_pm, cost = fit_yaw(cfg, (0.1, 0.6, 40.0))
        print(f'  D_N {d_n}, yaw response time {yaw_rise} s, PM {yaw_pm} deg: worst {cost:.1f} %')
        cfg = with_damping(cfg, yaw=d_n)
        print('Sway: D_X = D_Y and the x/y response time (grid, first 40 s of the y step)')
        d_y, xy_rise, cost = fit_sway(cfg, (0.08, 0.12, 0.16, 0.2), (5.0, 6.0, 7.0))
        print(f'  D_Y {d_y}, x/y response time {xy_rise} s: worst {cost:.1f} %')
        cfg = with_damping(cfg, sway=d_y)
        targets = dataclasses.replace(
            paper.PAPER_DESIGN_TARGETS,
            response_time_xy_s=xy_rise,
            response_time_yaw_s=yaw_rise,
            phase_margin_yaw_deg=yaw_pm,
            definition='response_time',
        )
        print('paper.EXPERIMENT_DESIGN_TARGETS =', experiment_targets(yaw_rise, yaw_pm, xy_rise))
    else:
        targets = paper.EXPERIMENT_DESIGN_TARGETS
    design = tuning.design_controller(cfg.vehicle, cfg.controller, targets, actuator=act)
    cfg = dataclasses.replace(cfg, controller=design.params)
    print('YAML:')
    print(f'      damping_linear: {list(cfg.vehicle.damping_linear)}')
    for key in ('kp_x', 'ki_x', 'kp_y', 'ki_y', 'kp_yaw', 'ki_yaw'):
        print(f'      {key}: {getattr(design.params, key)!r}')
    for axis in tuning.LOOP_AXES:
        d = getattr(design, axis)
        print(
            f'  {axis:3s}: kp {d.kp:.5g} ki {d.ki:.5g} wc {d.wc:.4f} rad/s '
            f'PM {d.phase_margin_deg:.2f} deg (with the motors) GM {d.gain_margin:.3g}'
        )
    y = y_metrics(cfg, None)
    psi = psi_metrics(cfg)
    for signal, m in (('y', y), ('psi', psi)):
        print(
            f'{signal}: rise {m.rise_time_s:.4g} s, peak {m.peak:.4g} at {m.peak_time_s:.4g} s, '
            f'settling {m.format_settling()} s; worst deviation from the experiment '
            f'{exp_deviation(m, signal):.1f} %'
        )
    print(f'({time.perf_counter() - t0:.0f} s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
