# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat tune``: the margins of the PI loops with the motor delay, and robust gains.

The report and its figures are :mod:`quadfloat_ros.cli.tune_report`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.params import load_config

# The report and the design load scipy: main imports them, so that --help does not.

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The configuration, the target margins, the motor model and where the plots go."""
    add_config_option(parser, 'configuration file (default: config/quadfloat.yaml)')
    parser.add_argument(
        '--pm',
        type=float,
        default=45.0,
        metavar='DEG',
        help='target phase margin with the motor model (default 45)',
    )
    parser.add_argument(
        '--ms',
        type=float,
        default=2.0,
        metavar='MS',
        help='target peak sensitivity with the motor model (default 2)',
    )
    parser.add_argument(
        '--delay',
        type=float,
        default=None,
        metavar='S',
        help="motor delay of every loop (default: the configured vehicle's motors, or "
        "without them the paper's, x 0.19 s, y 0.18 s, psi 0.19 s)",
    )
    parser.add_argument(
        '--lag',
        type=float,
        default=0.0,
        metavar='S',
        help='motor first-order lag time constant (default 0)',
    )
    parser.add_argument(
        '--pade-order',
        type=int,
        default=6,
        metavar='N',
        help='Pade order of the delay for poles and steps (even, default 6)',
    )
    parser.add_argument(
        '--disturbance-feedforward',
        choices=('true', 'false'),
        default=None,
        help='controller.disturbance_feedforward: true adds the margins with the '
        "disturbance estimator's feed-forward in the loop (default: the file's)",
    )
    parser.add_argument(
        '--out',
        type=Path,
        default=Path('out/tune'),
        metavar='DIR',
        help='where the plots go (default out/tune)',
    )


def main(args: argparse.Namespace) -> int:
    """Print the report and the design, write the plots (out of reach: ``DesignError``)."""
    from quadfloat_ros.cli.tune_report import run_tune
    from quadfloat_ros.control.robustness import RobustTarget, paper_actuators

    target = RobustTarget(args.pm, args.ms)
    config = load_config(args.config)
    if args.disturbance_feedforward is not None:
        config = config.replace(
            'controller', disturbance_feedforward=args.disturbance_feedforward == 'true'
        )
    actuators = paper_actuators(args.lag, args.delay, args.pade_order, config.vehicle)
    return run_tune(
        config, actuators, target, args.out, str(args.config or 'config/quadfloat.yaml')
    )


VERB = Verb(
    'tune',
    help='margins of the PI loops with the motor delay; robust gains',
    description='Robustness report (docs/control.md): gain, phase, delay and disk '
    'margins and the peak sensitivity Ms of the x, y and psi loops for the '
    "configured gains, without and with the motor model (the paper's "
    'measured 0.18-0.19 s delay, linear loop models only); then the PI '
    'gains with the fastest rise time that meet the target with the motor '
    'model, their Table 1 predictions, and plots in DIR. With the disturbance '
    "feed-forward on (--disturbance-feedforward true, or the file's), each loop's "
    "margins with the disturbance estimator in it beside the PI's, on the nominal plant "
    'and over a drawn plant set (docs/disturbances.md).',
    add_arguments=add_arguments,
    main=main,
)
