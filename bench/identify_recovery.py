# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Figures of docs/identification.md: true vs identified parameters, % error.

Run from the repository root::

    .venv/bin/python bench/identify_recovery.py                 # the synthetic cases
    .venv/bin/python bench/identify_recovery.py --motors        # only the motor cases
    .venv/bin/python bench/identify_recovery.py --write-config perturbed.yaml
    .venv/bin/python bench/identify_recovery.py --sensors BAG...  # IMU + LiDAR only
    .venv/bin/python bench/identify_recovery.py --imu-seeds 10    # coverage, noisy IMU
    .venv/bin/python bench/identify_recovery.py --exact-start     # first sample noise-free
    .venv/bin/python bench/identify_recovery.py --starts [--duration 15] [--runs prbs]
    .venv/bin/python bench/identify_recovery.py --hull            # inertia, thrust scale
    .venv/bin/python bench/identify_recovery.py --closed-loop     # the 60 s y step

The synthetic cases are test/test_identify.py's: the pure closed loop runs the
open-loop scenarios on a vehicle whose parameters are multiplied by the factors of
:data:`CASES`; the ground truth (with 1e-5 m / rad of noise) and the thrust commands
are identified starting from config/quadfloat.yaml.  ``--write-config`` writes case
``impulses-a``'s vehicle as a configuration file (for ``quadfloat sim --config``).
``--sensors`` identifies from bags' ``imu/data`` and ``lidar/pose`` instead of
their ground truth (what the real vehicle records) and compares with case
``impulses-a``'s values.  ``--imu-seeds N`` identifies D_N from N seeds of the
BNO055 model on the pure loop's 12 s yaw PRBS of that vehicle (the spread of the
estimate against its interval), then every parameter from the three PRBS runs
together.  Each synthetic table ends with ``|error| / half-width`` per identified
parameter (above 1: the interval misses the truth); ``--exact-start`` runs the
synthetic cases (not the motor ones) with the first ground-truth sample (the replay's
initial state) noise-free.  ``--starts`` fits case ``impulses-a``'s truth from
starts half and double it (:data:`START_PATTERNS`), staged and unstaged
(``identify.STAGES`` emptied), on the impulses (or PRBS) of ``--duration`` s.
``--hull`` is a hull far off its parts list (:data:`HULL`: damping, GM and I_xx off), fitted with
the seven and with the default set (the inertias too), then with the thrust 20 %
weaker than commanded (the recorded commands scaled by 1 / 0.8) and ``thrust_gain``
fitted as well.  ``--closed-loop`` is the paper's 60 s closed-loop y step (step at
5 s) on a hull 30-60 % off (test_identify_segments' ``HULL_Y``), the default set fitted
from the defaults, replayed whole and in 2 s segments, in still water and in a
3 mm/s current with 3 mm/s gusts that the model lacks; then in still water as the
vehicle's IMU and LiDAR would record it (their noise on the truth), D_Y and GM_T.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
import re
import sys
import time
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))

from test_identify import (  # type: ignore[import-not-found]
    ALL_SEVEN,
    HULL,
    IMPULSES,
    PRBS,
    bno055_imu,
    experiments,
    perturbed,
    true_value,
    with_motors,
)
from test_identify_segments import HULL_Y, y_step_run  # type: ignore[import-not-found]

from quadfloat_ros.analysis.series import read_series
from quadfloat_ros.bag import open_bag
from quadfloat_ros.control.identify import IdentificationResult, experiment_from_series, identify
from quadfloat_ros.control.identify_result import yaml_double
from quadfloat_ros.params import Config, default_config_path, load_config

CFG = load_config()
#: name -> (factors on the defaults, runs): test_identify's parametrisation.
CASES: Mapping[str, tuple[dict[str, float], Sequence[tuple[str, float]]]] = {
    'impulses-a': (
        {'D_K': 1.4, 'GM_T': 0.7, 'D_N': 1.5, 'D_M': 0.8, 'GM_L': 1.3, 'D_X': 1.3, 'D_Y': 0.7},
        IMPULSES,
    ),
    'impulses-b': (
        {'D_K': 0.5, 'GM_T': 1.5, 'D_N': 0.7, 'D_M': 1.5, 'GM_L': 0.6, 'D_Y': 1.5},
        IMPULSES,
    ),
    'prbs': ({'D_K': 0.7, 'GM_T': 1.2, 'D_N': 1.3, 'D_M': 1.25, 'GM_L': 0.75}, PRBS),
    # test_surge_damping_and_yaw_are_not_identifiable_from_a_roll_impulse, all seven asked.
    'roll-impulse only': ({'D_K': 1.4, 'GM_T': 0.7, 'D_X': 1.5, 'D_N': 1.5}, IMPULSES[:1]),
}
MOTORS = ('motor_tau', 'motor_delay')
#: name -> (lag s, delay s, factors, runs, parameters): the motor lag and delay
#: (test_recovers_the_motor_lag_and_the_delay_in_whole_steps, then +-50 % on all nine).
MOTOR_CASES: Mapping[
    str, tuple[float, float, dict[str, float], Sequence[tuple[str, float]], tuple[str, ...]]
] = {
    'motors 0.05 s / 0.13 s, roll impulse': (
        0.05,
        0.13,
        {'D_K': 1.3, 'GM_T': 0.8},
        IMPULSES[:1],
        ('D_K', 'GM_T') + MOTORS,
    ),
    'motors 0.075 s / 0.10 s, roll PRBS': (
        0.075,
        0.10,
        {'D_K': 0.7, 'GM_T': 1.2},
        PRBS[:1],
        ('D_K', 'GM_T') + MOTORS,
    ),
    'motors 0.025 s / 0.2 s, the three PRBS, all nine': (
        0.025,
        0.2,
        {'D_K': 0.7, 'GM_T': 1.2, 'D_N': 1.3, 'D_M': 1.25, 'GM_L': 0.75},
        PRBS,
        ALL_SEVEN + MOTORS,
    ),
}


def table(case: str, true: Config, result: IdentificationResult, seconds: float) -> str:
    lines = [
        f'**{case}** ({seconds:.1f} s, {result.evaluations} model evaluations, '
        f'condition number {result.condition_number:.2f})',
        '',
        '| parameter | default | true | identified | +-95 % | error % | status |',
        '|---|---|---|---|---|---|---|',
    ]
    for p in result.estimates:
        t = true_value(true, p.name)
        ci = f'{p.ci95:.3g}' if p.ci95 == p.ci95 else '-'
        lines.append(
            f'| {p.name} | {p.initial:.5g} | {t:.5g} | {p.value:.5g} | {ci} | '
            f'{100 * (p.value / t - 1):+.2f} | {p.status} |'
        )
    ratios = [
        f'{p.name} {abs(p.value - true_value(true, p.name)) / p.ci95:.2f}'
        for p in result.estimates
        if p.status == 'identified'
    ]
    lines += ['', '|error| / half-width: ' + ', '.join(ratios)]
    return '\n'.join(lines)


def write_config(path: Path, true: Config) -> None:
    text = default_config_path().read_text()
    v = true.vehicle
    text = re.sub(
        r'damping_linear: \[[^\]]*\]',
        'damping_linear: [' + ', '.join(yaml_double(d) for d in v.damping_linear) + ']',
        text,
    )
    for key in ('metacentric_height_transverse_m', 'metacentric_height_longitudinal_m'):
        text = re.sub(rf'{key}: [0-9.]+', f'{key}: {yaml_double(getattr(v, key))}', text)
    path.write_text(text)
    load_config(path)  # valid


def imu_seeds(true: Config, n: int, duration_s: float = 12.0) -> None:
    """D_N from the yaw PRBS seen by the BNO055 model, seeds 0 .. n - 1; then the
    three PRBS runs of the bags (8, 8, 12 s) together, every parameter's coverage."""
    want, errors, covered = true_value(true, 'D_N'), [], 0
    for seed in range(n):
        thrust, imu = bno055_imu(true, 'yaw-prbs', duration_s, seed)
        one = identify(CFG, [experiment_from_series(CFG, thrust, imu=imu)], ('D_N',))
        est = one.estimate('D_N')
        errors.append(est.value / want - 1.0)
        covered += abs(est.value - want) <= est.ci95
        print(
            f'seed {seed}: D_N {est.value:.5g} +- {est.ci95:.3g} '
            f'({100 * est.ci95 / est.value:.2f} %), error {100 * errors[-1]:+.2f} %, {est.status}'
        )
    e = np.array(errors)
    print(
        f'{n} seeds: error mean {100 * e.mean():+.2f} %, std {100 * e.std(ddof=1):.2f} %, '
        f'max |error| {100 * np.abs(e).max():.2f} %; the interval holds the truth {covered}/{n}'
    )
    runs = (('roll-prbs', 8.0), ('pitch-prbs', 8.0), ('yaw-prbs', duration_s))
    rel: dict[str, list[tuple[float, float]]] = {}  # name -> (error, half-width), relative
    for seed in range(n):
        exps = []
        for i, (name, dur) in enumerate(runs):
            thrust, imu = bno055_imu(true, name, dur, 3 * seed + i)
            exps.append(experiment_from_series(CFG, thrust, imu=imu, name=name))
        result = identify(CFG, exps, ALL_SEVEN)
        cells = []
        for p in result.estimates:
            if p.status != 'identified':
                continue
            want = true_value(true, p.name)
            rel.setdefault(p.name, []).append((p.value / want - 1.0, p.ci95 / want))
            cells.append(
                f'{p.name} {100 * rel[p.name][-1][0]:+.2f} +- {100 * p.ci95 / p.value:.2f}'
            )
        print(f'three PRBS, seed {seed}: ' + ', '.join(cells) + ' (% of the truth)')
    for name, rows in rel.items():
        a = np.array(rows)
        held = int(np.sum(np.abs(a[:, 0]) <= a[:, 1]))
        print(
            f'{name}: error mean {100 * a[:, 0].mean():+.2f} %, std '
            f'{100 * a[:, 0].std(ddof=1):.2f} %, interval +-{100 * a[:, 1].mean():.2f} % '
            f'(1.96 x std {196 * a[:, 0].std(ddof=1):.2f} %); holds the truth {held}/{len(a)}'
        )


#: Start / truth per parameter of each ``--starts`` pattern.
START_PATTERNS: Mapping[str, Mapping[str, float]] = {
    'all x0.5': dict.fromkeys(ALL_SEVEN, 0.5),
    'all x2': dict.fromkeys(ALL_SEVEN, 2.0),
    'GM x2, D x0.5': {n: 2.0 if n.startswith('GM') else 0.5 for n in ALL_SEVEN},
    'GM x0.5, D x2': {n: 0.5 if n.startswith('GM') else 2.0 for n in ALL_SEVEN},
}


def starts(duration_s: float | None, prbs: bool) -> None:
    """Recovery of case ``impulses-a`` from starts half and double the truth."""
    import quadfloat_ros.control.identify as ident

    true = perturbed(CASES['impulses-a'][0])
    base = PRBS if prbs else IMPULSES
    runs = experiments(true, [(n, duration_s or d) for n, d in base])
    stages = ident.STAGES
    try:
        for staged in (True, False):
            ident.STAGES = stages if staged else ()
            for label, pattern in START_PATTERNS.items():
                start = perturbed(
                    {n: f * true_value(true, n) / true_value(CFG, n) for n, f in pattern.items()}
                )
                t0 = time.perf_counter()
                result = identify(start, runs, ALL_SEVEN)
                dt = time.perf_counter() - t0
                cells = [
                    f'{p.name} {100 * (p.value / true_value(true, p.name) - 1):+.2f} % {p.status}'
                    for p in result.estimates
                ]
                kind = 'staged' if staged else 'unstaged'
                print(f'{kind:<8} {label:<14} {dt:5.1f} s: ' + ', '.join(cells))
    finally:
        ident.STAGES = stages


def hull() -> None:
    """A hull far off its parts list: the inertias outside and inside the fit, the thrust scale."""
    import dataclasses

    from quadfloat_ros.control.identify import DEFAULT_PARAMETERS

    true = perturbed(HULL | {'I_yy': 0.8, 'I_zz': 1.3})
    runs = experiments(true, IMPULSES)
    weak = [dataclasses.replace(e, thrusts=e.thrusts / 0.8) for e in runs]
    for label, exps, fit in (
        ('hull, the seven (inertias held)', runs, ALL_SEVEN),
        ('hull, the default set', runs, DEFAULT_PARAMETERS),
        ('hull, thrust 0.8 x commanded, default set', weak, DEFAULT_PARAMETERS),
        (
            'hull, thrust 0.8 x commanded, + thrust_gain',
            weak,
            (*DEFAULT_PARAMETERS, 'thrust_gain'),
        ),
    ):
        t0 = time.perf_counter()
        result = identify(CFG, exps, fit)
        dt = time.perf_counter() - t0
        rows = []
        for p in result.estimates:
            t = 0.8 if p.name == 'thrust_gain' else true_value(true, p.name)
            rows.append(f'{p.name} {100 * (p.value / t - 1):+.2f} % {p.status}')
        print(f'{label} ({dt:.1f} s): ' + ', '.join(rows))


def closed_loop_y_step() -> None:
    """The 60 s closed-loop y step, whole and in segments, still water and a current."""
    from quadfloat_ros.control.identify import DEFAULT_PARAMETERS

    true = perturbed(HULL_Y)
    for current in (0.0, 0.003):
        thrust, truth = y_step_run(true, current, duration_s=60.0, step_time_s=5.0)
        run = experiment_from_series(CFG, thrust, truth=truth, name='y-step')
        for segment in (None, 2.0):
            t0 = time.perf_counter()
            result = identify(CFG, [run], DEFAULT_PARAMETERS, segment_s=segment)
            dt = time.perf_counter() - t0
            how = 'whole' if segment is None else f'{segment:g} s segments'
            print(
                f'current {current:g} m/s, {how} ({dt:.1f} s, {result.evaluations} evaluations):'
            )
            for p in result.estimates:
                t = true_value(true, p.name)
                ci = f'+-{100 * p.rel_ci95:.2f} %' if p.ci95 == p.ci95 else ''
                print(f'  {p.name} {100 * (p.value / t - 1):+.2f} % {ci} {p.status}')
            for f in result.fits:
                print(
                    f'    {f.name} fit {f.fit_before_pct:.1f} -> {f.fit_after_pct:.1f} %, '
                    f'Q {f.q:.3g} (limit {f.q_limit:.3g}), RMS {f.rms:.2g}'
                )


def closed_loop_from_sensors() -> None:
    """The 60 s y step in still water as the vehicle records it: the ground truth's
    attitude with 0.002 rad of noise (the IMU), x, y every third tick with 3 mm (the
    LiDAR's 33 Hz); D_Y and GM_T fitted, in 2 s segments and whole."""
    from test_identify import imu_series

    from quadfloat_ros.analysis.series import Series

    true = perturbed(HULL_Y)
    thrust, truth = y_step_run(true, 0.0, duration_s=60.0, step_time_s=5.0)
    noise = 0.003 * np.random.default_rng(2).standard_normal((len(truth.t_ns[::3]), 3))
    pose = Series('lidar/pose', ('x', 'y', 'z'), truth.t_ns[::3], truth.values[::3, 0:3] + noise)
    run = experiment_from_series(
        CFG, thrust, imu=imu_series(truth, 0.002, 1), pose=pose, name='y-step'
    )
    for segment in (2.0, None):
        t0 = time.perf_counter()
        result = identify(CFG, [run], ('D_Y', 'GM_T'), segment_s=segment)
        dt = time.perf_counter() - t0
        how = 'whole' if segment is None else f'{segment:g} s segments'
        cells = [
            f'{p.name} {100 * (p.value / true_value(true, p.name) - 1):+.2f} % '
            f'+-{100 * p.rel_ci95:.2f} % {p.status}'
            for p in result.estimates
        ]
        fits = [
            f'{f.name} fit {f.fit_before_pct:.1f} -> {f.fit_after_pct:.1f} %' for f in result.fits
        ]
        print(f'sensors, {how} ({dt:.1f} s): ' + ', '.join(cells) + '; ' + ', '.join(fits))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--write-config', type=Path, default=None)
    ap.add_argument('--sensors', type=Path, nargs='+', default=None, metavar='BAG')
    ap.add_argument('--motors', action='store_true', help='only the motor lag / delay cases')
    ap.add_argument('--imu-seeds', type=int, default=None, metavar='N')
    ap.add_argument('--exact-start', action='store_true', help='first sample noise-free')
    ap.add_argument('--starts', action='store_true', help='from starts half / double')
    ap.add_argument('--duration', type=float, default=None, help='--starts: run length, s')
    ap.add_argument('--runs', choices=('impulses', 'prbs'), default='impulses')
    ap.add_argument(
        '--hull', action='store_true', help='a hull far off its parts list (damping, GM, I_xx)'
    )
    ap.add_argument('--closed-loop', action='store_true', help='the 60 s closed-loop y step')
    args = ap.parse_args(argv)
    if args.closed_loop:
        closed_loop_y_step()
        closed_loop_from_sensors()
        return 0
    if args.hull:
        hull()
        return 0
    if args.starts:
        starts(args.duration, args.runs == 'prbs')
        return 0
    true_a = perturbed(CASES['impulses-a'][0])
    if args.imu_seeds is not None:
        imu_seeds(true_a, args.imu_seeds)
        return 0
    if args.write_config is not None:
        write_config(args.write_config, true_a)
        print(f'wrote {args.write_config}')
        return 0
    if args.sensors is not None:
        runs: list[Any] = []
        for bag in args.sensors:
            with open_bag(bag) as reader:
                names = {
                    t.rsplit('/', 2)[-2] + '/' + t.rsplit('/', 1)[-1]: t for t in reader.topics
                }
                s = read_series(
                    reader, [names['motors/thrust_cmd'], names['imu/data'], names['lidar/pose']]
                )
            runs.append(
                experiment_from_series(
                    CFG,
                    s[names['motors/thrust_cmd']],
                    imu=s[names['imu/data']],
                    pose=s[names['lidar/pose']],
                    name=str(bag),
                )
            )
        t0 = time.perf_counter()
        result = identify(CFG, runs, ALL_SEVEN)
        print(table('sensors (imu/data + lidar/pose)', true_a, result, time.perf_counter() - t0))
        print()
        print(result.table())
        return 0
    for case, (factors, scenario_runs) in ({} if args.motors else CASES).items():
        true = perturbed(factors)
        t0 = time.perf_counter()
        result = identify(CFG, experiments(true, scenario_runs, args.exact_start), ALL_SEVEN)
        print(table(case, true, result, time.perf_counter() - t0))
        print()
    for case, (tau, delay, factors, scenario_runs, fit) in (
        {} if args.exact_start else MOTOR_CASES
    ).items():
        true = with_motors(perturbed(factors), tau, delay)
        t0 = time.perf_counter()
        result = identify(CFG, experiments(true, scenario_runs, args.exact_start), fit)
        print(table(case, true, result, time.perf_counter() - t0))
        print()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
