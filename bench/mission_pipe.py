# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The example pipe mission in the pure closed loop: its report and its figure.

    .venv/bin/python bench/mission_pipe.py [--mission FILE] [--seed N] [--out DIR]
        [--no-failsafes] [--xy-integral-off] [--feedforward] [--integral-frame F]
        [--damping-scale K]
        [--damping-std F]

Runs ``config/mission_pipe.yaml`` (or FILE) with ``config/quadfloat.yaml``'s vehicle,
controller and sensors through :func:`quadfloat_ros.mission.closed_loop.simulate_mission`,
prints the report as markdown (docs/mission.md quotes it) and writes
``mission_pipe.png`` (and its SVG) to DIR.  ``--no-failsafes`` turns the lateral and
wall failsafes off (the along-pipe one stays), to see the whole run past a trip;
``--xy-integral-off`` sets ``controller.ki_x`` and ``ki_y`` to 0 (the experiment that
shows what the body-frame integrators do at the inspection turns: docs/mission.md);
``--feedforward`` turns ``controller.disturbance_feedforward`` on (the disturbance
estimator runs in the loop as in :mod:`quadfloat_ros.sim.closed_loop`);
``--integral-frame body`` holds the x and y integrals in the body frame, the paper's loops
(the mission file's ``mission.integral_frame``, default odom, is what the mission sets
``controller.integral_frame`` to);
``--damping-scale K`` scales the plant's x and y damping by K while the positioning
keeps believing the configured one (the Monte-Carlo's damping spread, one draw);
``--damping-std F`` tells the positioning the damping is known to F (relative).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
import sys
import time

from quadfloat_ros.analysis.plotting import draw_mission, save
from quadfloat_ros.mission import load_mission, mission_report, report_markdown, simulate_mission
from quadfloat_ros.params import load_config

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--mission', type=Path, default=ROOT / 'config' / 'mission_pipe.yaml')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--out', type=Path, default=Path('out/mission'))
    parser.add_argument('--no-failsafes', action='store_true')
    parser.add_argument('--xy-integral-off', action='store_true')
    parser.add_argument('--feedforward', action='store_true')
    parser.add_argument('--integral-frame', choices=('body', 'odom'), default='odom')
    parser.add_argument('--damping-scale', type=float, default=1.0)
    parser.add_argument('--damping-std', type=float, default=0.0)
    args = parser.parse_args(argv)
    mission = load_mission(args.mission)
    name = 'mission_pipe'
    if args.no_failsafes:
        mission = dataclasses.replace(
            mission,
            failsafe=dataclasses.replace(
                mission.failsafe, lateral_time_s=1e9, wall_clearance_m=-1e9
            ),
        )
        name += '_no_failsafes'
    config = load_config()
    variant = 'lateral and wall failsafes off' if args.no_failsafes else 'as shipped'
    if args.xy_integral_off:
        config = config.replace('controller', ki_x=0.0, ki_y=0.0)
        name += '_xy_integral_off'
        variant += ', x/y integrators off'
    if args.feedforward:
        config = config.replace('controller', disturbance_feedforward=True)
        name += '_feedforward'
        variant += ', disturbance feed-forward'
    if args.integral_frame != mission.mission.integral_frame:
        mission = dataclasses.replace(
            mission,
            mission=dataclasses.replace(mission.mission, integral_frame=args.integral_frame),
        )
        name += f'_integral_{args.integral_frame}'
        variant += f', x/y integrals in {args.integral_frame}'
    believed = config
    if args.damping_scale != 1.0:
        damping = list(config.vehicle.damping_linear)
        damping[0] *= args.damping_scale
        damping[1] *= args.damping_scale
        config = config.replace('vehicle', damping_linear=tuple(damping))
        name += f'_damping_{args.damping_scale:g}'
        variant += f', plant damping x{args.damping_scale:g}'
    if args.damping_std:
        name += f'_damping_std_{args.damping_std:g}'
        variant += f', damping known to {args.damping_std:g}'
    start = time.perf_counter()
    run = simulate_mission(
        mission, config, seed=args.seed, believed=believed, damping_std_fraction=args.damping_std
    )
    wall = time.perf_counter() - start
    report = mission_report(mission, run.series)
    print(report_markdown(report))
    for trip in run.trips:
        print(f'- trip at {trip.stamp_ns / 1e9:.2f} s: failsafe({trip.cause}): {trip.detail}')
    print(f'\n({wall:.1f} s of wall time for {report["along_the_way"]["duration_s"]:.0f} s)')
    title = f'{mission.mission.name} ({variant}), seed {args.seed}'
    drawn = draw_mission(mission, run.series, config.vehicle.hull_radius_m, title)
    for path in save(drawn, args.out / f'{name}.png'):
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
