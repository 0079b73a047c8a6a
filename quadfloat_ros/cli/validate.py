# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat validate``: drive the plant model with a bag's thrust commands; fit per signal.

The replay is :func:`quadfloat_ros.analysis.replay.validate_bag`; this verb parses,
prints and saves the figure.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from quadfloat_ros.analysis import plotting
from quadfloat_ros.cli.bag_figures import add_figure_options, write_figures
from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.options import add_bag_argument, add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.params import load_config

# The replay layer loads scipy: main imports it, so that --help does not.

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The bag, the model's configuration, ``--min-fit`` and the figure options."""
    add_bag_argument(parser)
    add_config_option(
        parser, 'vehicle configuration of the model (default: config/quadfloat.yaml)'
    )
    parser.add_argument(
        '--min-fit',
        type=float,
        default=None,
        metavar='PCT',
        help='exit 1 if any assessable signal fits worse than PCT %%',
    )
    add_figure_options(parser)


def main(args: argparse.Namespace) -> int:
    """Print the fit per signal and save the figure; 1 if a fit is below ``--min-fit``."""
    from quadfloat_ros.analysis.validation import validate_bag

    config = load_config(args.config)
    result = validate_bag(args.bag, config, namespace=args.namespace)
    src = 'sim/ground_truth' if result.source == 'ground_truth' else 'imu/data + lidar/pose'
    print(
        f'{args.bag}: plant model driven by {result.commands} recorded motors/thrust_cmd '
        f'({result.rejected_commands} rejected), {result.start_s:.2f} .. '
        f'{result.end_s:.2f} s, compared with {src}'
    )
    print(result.table())
    wall = plotting.wall_limit_m(config.environment.pool_diameter_m, config.vehicle.hull_radius_m)
    write_figures(
        args,
        'validation.png',
        lambda: plotting.draw_validation(result, Path(args.bag).name, wall_m=wall),
        lambda: {
            'source': result.source,
            'commands': result.commands,
            'fits': {
                f.name: {
                    'nrmse': f.nrmse,
                    'fit_pct': f.fit_pct,
                    'max_abs_error': f.max_abs_error,
                    'unit': f.unit,
                    'assessable': f.assessable,
                    'reason': f.reason,
                }
                for f in result.fits
            },
        },
    )
    if args.min_fit is not None:
        low = [f.name for f in result.fits if f.fit_pct is not None and f.fit_pct < args.min_fit]
        if low:
            print(f'fit below {args.min_fit} %: {", ".join(low)}', file=sys.stderr)
            return ExitCode.FAILURE
    return ExitCode.OK


VERB = Verb(
    'validate',
    help="drive the plant model with a bag's thrust commands; fit per signal",
    description='Model validation (the paper\'s section "Experimental Model '
    'Validation"): the recorded motors/thrust_cmd drive the plant model '
    'alone, from the recorded initial state; the result is compared with '
    'the recorded motion (sim/ground_truth, or for a real vehicle the IMU '
    'attitude and LiDAR position). Prints NRMSE and fit = 100 (1 - NRMSE) '
    'per signal and saves the figure. A signal that hardly moves in the '
    "recording (by less than a tenth of the sensors' resolution) is "
    'reported as not assessable, with its max error, instead of an NRMSE.',
    add_arguments=add_arguments,
    main=main,
    reads_bags=True,
)
