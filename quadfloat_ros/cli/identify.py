# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat identify``: fit the plant model's parameters to recorded bags, or plan.

The fit is :mod:`quadfloat_ros.control.identify`, the plan (``--plan``: which runs
identify which parameters) :mod:`quadfloat_ros.control.identify_plan`; this verb
parses, prints and writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from quadfloat_ros.cli.errors import ExitCode, UsageError
from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.params import Config, load_config

# The fit loads scipy: main imports it, so that --help does not.

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The bags, ``--out``, ``--config`` (the starting values), what to fit, ``--plan``."""
    parser.add_argument(
        'bags',
        type=Path,
        nargs='*',
        metavar='BAG',
        help='bag directories (with --plan: optional, the runs to plan from)',
    )
    parser.add_argument(
        '--out',
        type=Path,
        default=Path('out/identify'),
        metavar='DIR',
        help='output directory (default out/identify)',
    )
    add_config_option(parser, 'starting values (default: config/quadfloat.yaml)')
    # Names checked by the fit (an unknown one: one line, exit 2), so that building the
    # parser does not import scipy and the bag layer.
    parser.add_argument(
        '--params',
        nargs='+',
        default=None,
        metavar='NAME',
        help='parameters to fit (default: D_X D_Y D_K D_M D_N GM_T GM_L I_xx I_yy I_zz; '
        'also D_Z thrust_gain, motor_tau motor_delay)',
    )
    parser.add_argument(
        '--namespace',
        default=None,
        help="the vehicle's namespace in the bags (default: the only one)",
    )
    parser.add_argument(
        '--sensors',
        action='store_true',
        help='fit to imu/data and lidar/pose even where a bag has '
        'sim/ground_truth (as on the real vehicle)',
    )
    parser.add_argument(
        '--segment',
        type=float,
        default=None,
        metavar='S',
        help='replay each run in segments of S s, each from the recorded state '
        '(closed-loop and long runs: the position cannot drift; e.g. 2)',
    )
    parser.add_argument(
        '--plan',
        action='store_true',
        help='fit nothing: say which runs identify which parameters, from their '
        "sensitivities (the BAGs, or without them the scenarios simulated on --config's "
        'vehicle as its IMU and LiDAR record them)',
    )


def main(args: argparse.Namespace) -> int:
    """Fit, print the estimates and write ``DIR/identified.yaml``; or print the plan."""
    from quadfloat_ros.control.identify import DEFAULT_PARAMETERS, identify_bags

    if args.segment is not None and not args.segment > 0:
        raise UsageError(f'--segment {args.segment:g}: must be > 0 s')
    config = load_config(args.config)
    params = args.params or list(DEFAULT_PARAMETERS)
    if args.plan:
        return _plan(args, config, params)
    if not args.bags:
        raise UsageError('give the BAGs to fit (or --plan)')
    result = identify_bags(
        args.bags,
        config,
        params,
        namespace=args.namespace,
        sensors=args.sensors,
        segment_s=args.segment,
    )
    source = 'imu/data + lidar/pose' if args.sensors else 'sim/ground_truth where present'
    print(
        f'quadfloat identify: {len(args.bags)} bag(s), parameters {", ".join(params)}, '
        f'motion from {source}'
    )
    print(result.table())
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / 'identified.yaml'
    out.write_text(result.yaml_text())
    print(f'wrote {out}')
    return ExitCode.OK


def _plan(args: argparse.Namespace, config: Config, params: list[str]) -> int:
    from quadfloat_ros.control.identify import read_experiment, segmented
    from quadfloat_ros.control.identify_plan import plan_runs, plan_scenarios

    if args.bags:
        runs = [
            read_experiment(b, config, namespace=args.namespace, sensors=args.sensors)
            for b in args.bags
        ]
        if args.segment is not None:
            runs = [segmented(e, args.segment) for e in runs]
        plan = plan_runs(config, runs, params)
        source = f'{len(args.bags)} bag(s)'
    else:
        plan = plan_scenarios(config, params)
        source = "the scenarios simulated on the configuration's vehicle, IMU + LiDAR"
    print(f'quadfloat identify --plan: {source}, parameters {", ".join(params)}')
    print(plan.table())
    return ExitCode.OK


VERB = Verb(
    'identify',
    help='fit damping, restoring, inertia, thrust gain to recorded bags (--plan: which runs)',
    description='System identification (docs/identification.md): the recorded '
    'motors/thrust_cmd of each bag drive the plant model; least squares '
    'fits the parameters to the recorded motion (sim/ground_truth, or IMU '
    'attitude and LiDAR position). Prints estimates with 95 % intervals, '
    'which parameters the runs do not identify, and the fit per signal; '
    'writes DIR/identified.yaml (a vehicle: section to merge). --plan fits '
    'nothing and says which runs identify which parameters.',
    add_arguments=add_arguments,
    main=main,
    reads_bags=True,
)
