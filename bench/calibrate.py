# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Calibrate the vehicle and the PI design targets against the paper's Table 1.

Run from the repository root::

    .venv/bin/python bench/calibrate.py            # mass budget, calibration, table
    .venv/bin/python bench/calibrate.py --check    # only the table of the YAML values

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

from quadfloat_ros.analysis import paper
from quadfloat_ros.control import tuning
from quadfloat_ros.params.schema import Config, load_config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario

RHO = 1000.0
G = 9.81


# --------------------------------------------------------------------------------------
# 1. Mass budget
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Part:
    """One item of the mass budget.

    Heights ``z`` are above the keel (bottom of the pontoon); x forward, y left, from
    the frame centre.  ``kind``: 'box' (solid box of size ``size``), 'rods' (four rods
    along the X diagonals from ``size[0]`` to ``size[1]`` m from the centre, mass
    shared), 'quad' (four boxes of size ``size`` at the rotor positions (+-a, +-a),
    ``a = xy[0]``, mass shared), 'pontoon' (the foam X, see :data:`PONTOON`).
    """

    name: str
    mass_kg: float
    kind: str
    xy: tuple[float, float]
    z: float
    size: tuple[float, float, float]
    source: str


@dataclass(frozen=True)
class Pontoon:
    """The 50 mm Styrofoam sheet cut to the X frame: two crossed bars on the diagonals.

    :ivar bar_length_m: tip to tip of one bar.
    :ivar bar_width_m: width of a bar.
    :ivar thickness_m: sheet thickness (the paper: 50 mm).
    :ivar density_kg_m3: extruded polystyrene.
    """

    bar_length_m: float = 0.34
    bar_width_m: float = 0.08
    thickness_m: float = 0.05
    density_kg_m3: float = 33.0

    def inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mask of footprint points (x, y) inside the X."""
        u = (x + y) / math.sqrt(2.0)  # along the front-left / rear-right diagonal
        v = (x - y) / math.sqrt(2.0)  # along the front-right / rear-left diagonal
        half_l, half_w = 0.5 * self.bar_length_m, 0.5 * self.bar_width_m
        bar_a = (np.abs(u) <= half_l) & (np.abs(v) <= half_w)
        bar_b = (np.abs(v) <= half_l) & (np.abs(u) <= half_w)
        return bar_a | bar_b


PONTOON = Pontoon()
#: Rotor positions (+-a, +-a): arm_lx_m = arm_ly_m = 2 a = 0.16 m, a 226 mm X frame.
ROTOR_A_M = 0.08
#: The mass budget.  Masses are datasheet or weighed-typical values of the named parts.
PARTS: tuple[Part, ...] = (
    Part(
        'pontoon (XPS foam, 33 kg/m^3)',
        0.0,
        'pontoon',
        (0.0, 0.0),
        0.025,
        (0.0, 0.0, 0.05),
        'volume of the X x density (computed)',
    ),
    Part(
        'pontoon coating + glue',
        0.025,
        'pontoon',
        (0.0, 0.0),
        0.025,
        (0.0, 0.0, 0.05),
        'epoxy skin, ~10 g/dm^2 of top face',
    ),
    Part(
        'frame bottom plate (3 mm carbon)',
        0.035,
        'box',
        (0.0, 0.0),
        0.0515,
        (0.09, 0.09, 0.003),
        '225 mm class 5" frame',
    ),
    Part(
        'frame arms (5 mm carbon)',
        0.056,
        'rods',
        (0.0, 0.0),
        0.0555,
        (0.03, 0.125, 0.0),
        '4 x 14 g',
    ),
    Part('standoffs, screws', 0.015, 'box', (0.0, 0.0), 0.068, (0.08, 0.08, 0.03), ''),
    Part(
        'frame top plate (2 mm carbon)', 0.020, 'box', (0.0, 0.0), 0.083, (0.09, 0.09, 0.002), ''
    ),
    Part(
        'motors Emax RS2205-2600KV',
        0.120,
        'quad',
        (ROTOR_A_M, ROTOR_A_M),
        0.069,
        (0.028, 0.028, 0.030),
        '4 x 30 g (datasheet)',
    ),
    Part(
        'propellers 5"',
        0.018,
        'quad',
        (ROTOR_A_M, ROTOR_A_M),
        0.089,
        (0.11, 0.11, 0.008),
        '4 x 4.5 g; 0.11 m square = inertia of a 5" disc',
    ),
    Part(
        'ESC Airbot Typhoon 32 v2 4x35 A',
        0.014,
        'box',
        (0.0, 0.0),
        0.058,
        (0.036, 0.036, 0.008),
        '4-in-1 board',
    ),
    Part(
        'electronics compartment (ABS box, gasket, glands)',
        0.045,
        'box',
        (0.0, 0.0),
        0.0675,
        (0.09, 0.07, 0.025),
        'between the frame plates',
    ),
    Part(
        'Teensy 3.6 (K66), carrier, regulators, BNO055, 2x VL53L0X, wiring',
        0.034,
        'box',
        (0.0, 0.0),
        0.0675,
        (0.07, 0.05, 0.015),
        '5 + 12 + 3 + 2x2 + 10 g',
    ),
    Part(
        'battery compartment (ABS box, lid)',
        0.060,
        'box',
        (0.0, 0.0),
        0.1065,
        (0.115, 0.05, 0.045),
        'on the top plate',
    ),
    Part(
        'battery LiPo 4S 2200 mAh',
        0.255,
        'box',
        (0.0, 0.0),
        0.1065,
        (0.105, 0.035, 0.035),
        'typical 4S 2200 mAh 45C pack',
    ),
    Part(
        'sensor brackets, mounts (printed PETG)',
        0.015,
        'box',
        (0.0, 0.0),
        0.07,
        (0.2, 0.2, 0.01),
        'LiDAR and IMU mounts at the box edges',
    ),
    Part('power wiring, XT60, straps', 0.040, 'box', (0.0, 0.0), 0.07, (0.10, 0.10, 0.03), ''),
)


def _box_points(centre: Sequence[float], size: Sequence[float], n: int = 6) -> np.ndarray:
    """Points filling a box uniformly (cell centres of an n x n x n grid)."""
    axes = [c + s * ((np.arange(n) + 0.5) / n - 0.5) for c, s in zip(centre, size)]
    grid = np.meshgrid(*axes, indexing='ij')
    return np.stack([g.ravel() for g in grid], axis=1)


def _pontoon_points(p: Pontoon, z_centre: float, step: float = 0.002) -> tuple[np.ndarray, float]:
    """Points of the foam X (2 mm cells, 5 layers) and its volume in m^3."""
    half = 0.5 * p.bar_length_m
    ax = np.arange(-half + 0.5 * step, half, step)
    x, y = np.meshgrid(ax, ax, indexing='ij')
    mask = p.inside(x, y)
    xs, ys = x[mask], y[mask]
    layers = z_centre + p.thickness_m * ((np.arange(5) + 0.5) / 5 - 0.5)
    pts = np.concatenate([np.stack([xs, ys, np.full(xs.shape, zl)], axis=1) for zl in layers])
    return pts, float(mask.sum()) * step * step * p.thickness_m


def _part_points(part: Part) -> tuple[np.ndarray, float]:
    """Sample points of a part and its mass (mass spread evenly over the points)."""
    if part.kind == 'box':
        return _box_points((part.xy[0], part.xy[1], part.z), part.size), part.mass_kg
    if part.kind == 'quad':
        a, b = part.xy
        pts = [
            _box_points((sx * a, sy * b, part.z), part.size) for sx in (1, -1) for sy in (1, -1)
        ]
        return np.concatenate(pts), part.mass_kg
    if part.kind == 'rods':
        r = np.linspace(part.size[0], part.size[1], 40)
        pts = [
            np.stack(
                [sx * r / math.sqrt(2), sy * r / math.sqrt(2), np.full(r.shape, part.z)], axis=1
            )
            for sx in (1, -1)
            for sy in (1, -1)
        ]
        return np.concatenate(pts), part.mass_kg
    if part.kind == 'pontoon':
        pontoon_pts, volume = _pontoon_points(PONTOON, part.z)
        mass = part.mass_kg if part.mass_kg > 0.0 else volume * PONTOON.density_kg_m3
        return pontoon_pts, mass
    raise ValueError(f'part {part.name!r}: kind = {part.kind!r}: unknown')


@dataclass(frozen=True)
class MassProperties:
    """What the mass budget and the pontoon shape give.

    :ivar masses: (name, kg) per part.
    """

    mass_kg: float
    kg_m: float  # CG height above the keel
    inertia_kg_m2: tuple[float, float, float]
    waterplane_area_m2: float
    iwp_m4: tuple[float, float]  # second moments of the waterplane about x, y
    draft_m: float
    kb_m: float
    bm_m: tuple[float, float]
    gm_m: tuple[float, float]
    masses: tuple[tuple[str, float], ...]


def mass_properties(parts: Sequence[Part] = PARTS, pontoon: Pontoon = PONTOON) -> MassProperties:
    """Mass, CG, inertia about the CG and the hydrostatics of the pontoon.

    :param parts: the mass budget.
    :param pontoon: the foam X.
    :return: the properties; GM = KB + BM - KG per axis.
    """
    all_pts, all_w, masses = [], [], []
    for part in parts:
        pts, mass = _part_points(part)
        all_pts.append(pts)
        all_w.append(np.full(len(pts), mass / len(pts)))
        masses.append((part.name, mass))
    pts = np.concatenate(all_pts)
    w = np.concatenate(all_w)
    m = float(w.sum())
    cg = (w[:, None] * pts).sum(axis=0) / m
    d = pts - cg
    ixx = float((w * (d[:, 1] ** 2 + d[:, 2] ** 2)).sum())
    iyy = float((w * (d[:, 0] ** 2 + d[:, 2] ** 2)).sum())
    izz = float((w * (d[:, 0] ** 2 + d[:, 1] ** 2)).sum())
    # Waterplane of the wall-sided X (2 mm cells).
    step = 0.001
    half = 0.5 * pontoon.bar_length_m
    ax = np.arange(-half + 0.5 * step, half, step)
    x, y = np.meshgrid(ax, ax, indexing='ij')
    mask = pontoon.inside(x, y)
    da = step * step
    area = float(mask.sum()) * da
    iwp_x = float((y[mask] ** 2).sum()) * da  # about the x axis (roll)
    iwp_y = float((x[mask] ** 2).sum()) * da  # about the y axis (pitch)
    nabla = m / RHO
    draft = nabla / area
    kb = 0.5 * draft
    bm = (iwp_x / nabla, iwp_y / nabla)
    gm = (kb + bm[0] - float(cg[2]), kb + bm[1] - float(cg[2]))
    return MassProperties(
        mass_kg=m,
        kg_m=float(cg[2]),
        inertia_kg_m2=(ixx, iyy, izz),
        waterplane_area_m2=area,
        iwp_m4=(iwp_x, iwp_y),
        draft_m=draft,
        kb_m=kb,
        bm_m=bm,
        gm_m=gm,
        masses=tuple(masses),
    )


def print_mass_budget(mp: MassProperties) -> None:
    """Print the mass budget and the derived vehicle values."""
    print('Mass budget')
    for name, mass in mp.masses:
        print(f'  {1000 * mass:7.1f} g  {name}')
    print(f'  {1000 * mp.mass_kg:7.1f} g  total')
    print(
        f'KG {1000 * mp.kg_m:.1f} mm above the keel; inertia about the CG '
        f'(kg m^2): {mp.inertia_kg_m2[0]:.4g} {mp.inertia_kg_m2[1]:.4g} '
        f'{mp.inertia_kg_m2[2]:.4g}'
    )
    print(
        f'A_wp {mp.waterplane_area_m2:.4f} m^2, I_wp {mp.iwp_m4[0]:.4g} / '
        f'{mp.iwp_m4[1]:.4g} m^4, draft {1000 * mp.draft_m:.1f} mm, '
        f'KB {1000 * mp.kb_m:.1f} mm, BM {mp.bm_m[0]:.4f} m, GM_T {mp.gm_m[0]:.4f} m, '
        f'GM_L {mp.gm_m[1]:.4f} m'
    )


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
    """The YAML lines to put into config/quadfloat.yaml."""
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
    base = load_config()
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
