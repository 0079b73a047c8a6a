# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Calibrate the vehicle and the PI design targets against the paper's Table 1.

Run from the repository root::

    .venv/bin/python bench/calibrate.py            # mass budget, calibration, table
    .venv/bin/python bench/calibrate.py --check    # only the table of paper-sim as it is

The values it finds go into ``config/paper-sim.yaml`` (the overlay of the paper's
simulation on ``config/quadfloat.yaml``, motors off); the second calibration, of the
experimental column with the motors on, is ``bench/calibrate_experiment.py``.

What is derived and what is fitted (docs/calibration.md explains each step):

1. **Derived from the parts** (:data:`PARTS`): mass, centre of gravity, inertia
   (box/rod/foam solids sampled on a grid, parallel-axis theorem), and from the
   pontoon's X shape the waterplane area A_wp, its second moments I_wp, the rest draft
   d = m / (rho A_wp), KB = d / 2 (wall-sided), BM = I_wp / nabla, GM = KB + BM - KG.
2. **Chosen, not fitted**: roll and pitch damping give those modes a damping ratio of
   0.5 (D = 2 zeta sqrt(K I)); Table 1 does not see them (the roll mode is ~90 times
   faster than the y loop's crossover); D_X = D_Y (the X hull looks the same from the front and the
   side); base thrust 2 N (the validation runs' thrust); pidtune's default 60 deg margin
   request with its 'lower_margin' fallback; the x/y rise-time target of the paper, 5 s.
3. **Fitted to Table 1's simulation column** (the paper identified its damping by
   trial and error): the yaw damping D_N on the psi stair (scipy's bounded scalar
   minimisation of the worst deviation; ``--yaw-rise-times`` also tries other yaw
   targets), and the sway damping D_Y on the y step (grid), the best worst deviation
   among the values that keep the x/y phase margin above a floor (10.3 deg).

Every figure comes from :func:`quadfloat_ros.sim.closed_loop.simulate` with the
gains :func:`quadfloat_ros.control.tuning.design_controller` returns for the targets, and
from :func:`quadfloat_ros.analysis.paper.compare`.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
import math
from pathlib import Path
import sys
import time

import numpy as np
from scipy import optimize

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mass_budget import RHO, G, MassProperties, mass_properties, print_mass_budget

from quadfloat_ros.analysis import paper, paper_sim
from quadfloat_ros.control import tuning
from quadfloat_ros.params import Config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario

# --------------------------------------------------------------------------------------
# 2. Evaluation of one candidate
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Candidate:
    """Values of one calibration candidate (everything else is derived or chosen)."""

    sway_damping: float  # D_X = D_Y, N s/m
    yaw_damping: float  # D_N, N m s/rad
    yaw_rise_time_s: float  # design target of the yaw loop (0-100 %)
    xy_rise_time_s: float = 5.0  # design target of the x/y loops (the paper's 5 s)


#: Damping ratio chosen for the roll and pitch modes (not observable in Table 1).
ROLL_PITCH_DAMPING_RATIO = 0.5


def mode_damping(
    stiffness: float, inertia: float, ratio: float = ROLL_PITCH_DAMPING_RATIO
) -> float:
    """D = 2 zeta sqrt(K I): the damping that gives I s^2 + D s + K the ratio zeta."""
    return 2.0 * ratio * math.sqrt(stiffness * inertia)


def vehicle_values(mp: MassProperties, cand: Candidate, heave_damping: float) -> dict[str, object]:
    """The ``vehicle`` section values of a candidate."""
    ixx, iyy, izz = mp.inertia_kg_m2
    k_roll = RHO * G * (mp.mass_kg / RHO) * mp.gm_m[0]
    k_pitch = RHO * G * (mp.mass_kg / RHO) * mp.gm_m[1]
    return dict(
        mass_kg=round(mp.mass_kg, 4),
        inertia_xx_kg_m2=float(f'{ixx:.4g}'),
        inertia_yy_kg_m2=float(f'{iyy:.4g}'),
        inertia_zz_kg_m2=float(f'{izz:.4g}'),
        waterplane_area_m2=float(f'{mp.waterplane_area_m2:.4g}'),
        metacentric_height_transverse_m=float(f'{mp.gm_m[0]:.4g}'),
        metacentric_height_longitudinal_m=float(f'{mp.gm_m[1]:.4g}'),
        damping_linear=[
            cand.sway_damping,
            cand.sway_damping,
            heave_damping,
            float(f'{mode_damping(k_roll, ixx):.4g}'),
            float(f'{mode_damping(k_pitch, iyy):.4g}'),
            cand.yaw_damping,
        ],
        damping_quadratic=[0.0] * 6,
    )


def targets_of(cand: Candidate) -> tuning.DesignTargets:
    """The design targets of a candidate (see :data:`paper.PAPER_DESIGN_TARGETS`)."""
    return dataclasses.replace(
        paper.PAPER_DESIGN_TARGETS,
        response_time_xy_s=cand.xy_rise_time_s,
        response_time_yaw_s=cand.yaw_rise_time_s,
    )


def configure(
    base: Config, vehicle: dict[str, object], targets: tuning.DesignTargets
) -> tuple[Config, tuning.ControllerDesign]:
    """The configuration with the candidate vehicle and the gains designed for it."""
    cfg = base.replace('vehicle', **vehicle)
    design = tuning.design_controller(cfg.vehicle, cfg.controller, targets)
    return dataclasses.replace(cfg, controller=design.params), design


def run_psi(cfg: Config) -> paper.StepMetrics:
    """Metrics of the first psi stair (runs the first two stairs: 10 s)."""
    tr = simulate(cfg, build_scenario('psi-staircase', cfg.scenario), duration_s=10.0)
    return paper.psi_stair_metrics(tr, 0)


def run_table(cfg: Config) -> tuple[tuple[paper.ComparisonRow, ...], paper.Table1Metrics]:
    """Both Table 1 runs of a configuration, compared with the paper."""
    y_tr = simulate(cfg, build_scenario('y-step', cfg.scenario))
    psi_tr = simulate(cfg, build_scenario('psi-staircase', cfg.scenario))
    metrics = paper.table1_metrics(y_tr, psi_tr)
    return paper.compare(metrics), metrics


def worst_deviation(m: paper.StepMetrics, signal: str) -> float:
    """Largest |deviation| in % of one signal's four metrics from the paper's sim."""
    rows = [r for r in paper.TABLE_1 if r.signal == signal]
    values = {
        'rise_time_0_100_s': m.rise_time_s,
        'peak_time_s': m.peak_time_s,
        'peak': m.peak,
        'settling_time_2pct_s': m.settling_time_s if m.settled else None,
    }
    worst = 0.0
    for r in rows:
        v = values[r.metric]
        if v is None:
            return math.inf
        worst = max(worst, 100.0 * abs(v - r.paper_sim) / r.paper_sim)
    return worst


# --------------------------------------------------------------------------------------
# 3. Calibration
# --------------------------------------------------------------------------------------


def calibrate_yaw(
    base: Config, mp: MassProperties, cand: Candidate, heave: float, rise_times: Sequence[float]
) -> Candidate:
    """For each yaw rise target, fit D_N (bounded scalar minimisation); keep the best."""
    best: tuple[float, Candidate] | None = None
    for rise in rise_times:

        def cost(d_n: float, rise: float = rise) -> float:
            c = dataclasses.replace(cand, yaw_damping=float(f'{d_n:.4g}'), yaw_rise_time_s=rise)
            cfg, _ = configure(base, vehicle_values(mp, c, heave), targets_of(c))
            return worst_deviation(run_psi(cfg), 'psi')

        res = optimize.minimize_scalar(
            cost, bounds=(0.004, 0.03), method='bounded', options={'xatol': 2e-5}
        )
        c = dataclasses.replace(cand, yaw_damping=float(f'{res.x:.4g}'), yaw_rise_time_s=rise)
        print(
            f'  yaw rise target {rise:.2f} s: D_N {c.yaw_damping:.4g} N m s/rad, '
            f'worst psi deviation {res.fun:.1f} %',
            flush=True,
        )
        if best is None or res.fun < best[0]:
            best = (float(res.fun), c)
    assert best is not None
    return best[1]


def calibrate_sway(
    base: Config,
    mp: MassProperties,
    cand: Candidate,
    heave: float,
    grid: Sequence[float],
    margin_floor_deg: float,
) -> tuple[Candidate, list[tuple[float, float, float]]]:
    """Grid over D_Y: design, simulate the y step; best worst-deviation above the floor.

    :return: the best candidate and (D_Y, phase margin, worst deviation) per grid point.
    """
    table = []
    best: tuple[float, Candidate] | None = None
    for d_y in grid:
        c = dataclasses.replace(cand, sway_damping=float(d_y))
        cfg, design = configure(base, vehicle_values(mp, c, heave), targets_of(c))
        margin = min(design.x.phase_margin_deg, design.y.phase_margin_deg)
        tr = simulate(cfg, build_scenario('y-step', cfg.scenario))
        m = paper.y_step_metrics(tr)
        worst = worst_deviation(m, 'y')
        table.append((float(d_y), margin, worst))
        print(
            f'  D_Y {d_y:.4f} N s/m: PM {margin:5.2f} deg, rise {m.rise_time_s:.2f} s, '
            f'peak {m.peak:.4f} m at {m.peak_time_s:.2f} s, settling '
            f'{m.format_settling()} s -> worst {worst:.1f} %',
            flush=True,
        )
        if margin >= margin_floor_deg and (best is None or worst < best[0]):
            best = (worst, c)
    if best is None:
        raise RuntimeError(f'no D_Y in the grid keeps the phase margin >= {margin_floor_deg} deg')
    return best[1], table


def yaml_block(vehicle: dict[str, object], design: tuning.ControllerDesign) -> str:
    """The YAML lines to put into config/paper-sim.yaml (and the parts into quadfloat.yaml)."""
    lines = ['    vehicle:']
    for key, value in vehicle.items():
        lines.append(f'      {key}: {value}')
    p = design.params
    lines.append('    controller:')
    for key in ('kp_x', 'ki_x', 'kp_y', 'ki_y', 'kp_yaw', 'ki_yaw'):
        lines.append(f'      {key}: {getattr(p, key)!r}')
    return '\n'.join(lines)


def print_design(design: tuning.ControllerDesign) -> None:
    """Print the three loop designs (gains, margins, predicted linear step)."""
    for axis in tuning.LOOP_AXES:
        d = getattr(design, axis)
        s = d.step
        print(
            f'  {axis:3s}: kp {d.kp:.5g}  ki {d.ki:.5g}  wc {d.wc:.4f} rad/s  '
            f'PM {d.phase_margin_deg:.2f} deg  GM {d.gain_margin:.3g}  '
            f'({d.adjustment}); linear 0-100 rise {s.rise_time_100_s:.3f} s, '
            f'overshoot {s.overshoot_pct:.1f} %'
        )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        '--check', action='store_true', help='only run Table 1 on the configuration file as it is'
    )
    parser.add_argument(
        '--margin-floor-deg',
        type=float,
        default=10.3,
        help='smallest x/y phase margin accepted (test_tuning needs > 10)',
    )
    parser.add_argument(
        '--yaw-rise-times',
        type=float,
        nargs='+',
        default=[paper.PAPER_DESIGN_TARGETS.response_time_yaw_s],
        help='yaw rise-time targets to try (default: the documented one)',
    )
    args = parser.parse_args(argv)
    # The paper-sim configuration (no motor dynamics): the first calibration is of the
    # paper's simulation column (config/paper-sim.yaml holds its results).
    base = paper_sim.paper_sim_config()
    t0 = time.perf_counter()
    if not args.check:
        mp = mass_properties()
        print_mass_budget(mp)
        heave = float(base.vehicle.damping_linear[2])
        targets = paper.PAPER_DESIGN_TARGETS
        cand = Candidate(
            sway_damping=0.065,
            yaw_damping=0.011,
            yaw_rise_time_s=targets.response_time_yaw_s,
            xy_rise_time_s=targets.response_time_xy_s,
        )
        print('Yaw: fit D_N on the first psi stair')
        cand = calibrate_yaw(base, mp, cand, heave, args.yaw_rise_times)
        print('Sway: D_Y grid on the y step')
        grid = [round(v, 5) for v in np.arange(0.050, 0.0801, 0.0025)]
        cand, _ = calibrate_sway(base, mp, cand, heave, grid, args.margin_floor_deg)
        vehicle = vehicle_values(mp, cand, heave)
        cfg, design = configure(base, vehicle, targets_of(cand))
        print(
            f'Chosen: D_Y {cand.sway_damping} N s/m, D_N {cand.yaw_damping} N m s/rad, '
            f'yaw rise target {cand.yaw_rise_time_s} s'
        )
        print('YAML (vehicle and controller gains):')
        print(yaml_block(vehicle, design))
    else:
        cfg = base
        design = tuning.design_controller(cfg.vehicle, cfg.controller, paper.PAPER_DESIGN_TARGETS)
    print('Design (tuning.design_controller, paper.PAPER_DESIGN_TARGETS):')
    print_design(design)
    rows, metrics = run_table(cfg)
    print('Table 1 (ideal sensors):')
    print(paper.format_table(rows))
    print(
        f'max |phi|, |theta| during the y step: {metrics.max_tilt_y_step_rad:.4f} rad '
        f'(limit {paper.TILT_LIMIT_RAD})'
    )
    print(f'({time.perf_counter() - t0:.0f} s)')
    return 0 if all(r.passed for r in rows) else 1


if __name__ == '__main__':
    raise SystemExit(main())
