# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat validate`` and ``quadfloat analyze``: what a bag says about a run.

``validate`` drives the plant model with a bag's recorded thrust commands and prints the
fit per signal; ``analyze`` prints the step metrics of the setpoint steps.  The numbers
come from :mod:`quadfloat_ros.analysis.replay`, the figures from
:mod:`quadfloat_ros.analysis.plotting`; both verbs work on bag files alone, without ROS,
and bad input ends with one line (:func:`~quadfloat_ros.cli.guarded.guarded`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
from pathlib import Path
import sys
from typing import Any

from quadfloat_ros.analysis import plotting
from quadfloat_ros.cli.guarded import guarded


# ----------------------------------------------------------------------------- plots
def _plots_dir(args: argparse.Namespace) -> Path | None:
    """``--out DIR``, else ``<bag>_plots`` beside the bag (never the current directory)."""
    if args.no_plots:
        return None
    if args.plots is not None:
        return args.plots
    bag = Path(args.bag)
    if bag.name in ('', '..'):  # '.', '..': the directory's own name
        bag = bag.resolve()
    return bag.with_name(f'{bag.name}_plots')


def _outputs(
    args: argparse.Namespace,
    name: str,
    draw: Callable[[], Any] | None,
    figures: Callable[[], dict[str, Any]],
) -> None:
    """The figure ``name`` in the plots directory (unless ``--no-plots`` or nothing to
    draw) and, with ``--json FILE``, the bag's figures as JSON."""
    plots = _plots_dir(args)
    if plots is not None and draw is not None:
        print(f'plot: {plotting.save(draw(), plots / name)[0]}')
    if args.json is not None:
        args.json.write_text(json.dumps({'bag': str(args.bag), **figures()}, indent=2))


# ----------------------------------------------------------------------------- validate
def _cmd_validate(args: argparse.Namespace) -> int:
    from quadfloat_ros.analysis.validation import validate_bag
    from quadfloat_ros.params import load_config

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
    _outputs(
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
            return 1
    return 0


# ----------------------------------------------------------------------------- analyze
def _cmd_analyze(args: argparse.Namespace) -> int:
    from quadfloat_ros.analysis.replay import analyze_bag

    kwargs = {'settling_band': args.settling_band, 'rise': tuple(args.rise)}
    analysis = analyze_bag(args.bag, namespace=args.namespace, **kwargs)
    print(
        f'{args.bag}: {len(analysis.rows)} setpoint steps, response from '
        f'{analysis.source.replace("_", " ")}; rise {args.rise[0]:g}-{args.rise[1]:g}, '
        f'settling band {100 * args.settling_band:g} % (parentheses: never settled, '
        f'time to the end of the step)'
    )
    print(analysis.table())
    _outputs(
        args,
        'steps.png',
        (lambda: plotting.draw_steps(analysis, Path(args.bag).name)) if analysis.traces else None,
        lambda: {
            'source': analysis.source,
            'skipped': list(analysis.skipped),
            'steps': [
                {'signal': r.signal, 'unit': r.unit, **r.metrics.as_dict()} for r in analysis.rows
            ],
        },
    )
    return 0


# ----------------------------------------------------------------------------- parser
def _plot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '--namespace',
        default=None,
        help="the vehicle's namespace in the bag (default: the only one)",
    )
    p.add_argument(
        '--out',
        '--plots',
        dest='plots',
        type=Path,
        default=None,
        metavar='DIR',
        help='directory for the PNG figures (default: <bag>_plots beside the '
        'bag, e.g. runs/ystep_plots for runs/ystep); the path written is '
        'printed',
    )
    p.add_argument('--no-plots', action='store_true', help='print the table only')
    p.add_argument(
        '--json', type=Path, default=None, metavar='FILE', help='also write the figures as JSON'
    )


def add_analysis_commands(subparsers: Any) -> None:
    """Add ``validate`` and ``analyze`` to ``quadfloat``.

    :param subparsers: the ``add_subparsers()`` object of the main parser.
    """
    p = subparsers.add_parser(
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
    )
    p.add_argument('bag', type=Path, help='the bag directory')
    p.add_argument(
        '--config',
        type=Path,
        default=None,
        help='vehicle configuration of the model (default: config/quadfloat.yaml)',
    )
    p.add_argument(
        '--min-fit',
        type=float,
        default=None,
        metavar='PCT',
        help='exit 1 if any assessable signal fits worse than PCT %%',
    )
    _plot_options(p)
    p.set_defaults(func=guarded('validate', _cmd_validate))

    p = subparsers.add_parser(
        'analyze',
        help='step metrics of the setpoint steps in a bag',
        description="Rise time, peak and settling time (the paper's Table 1) of every "
        'setpoint step (x, y, yaw) against the recorded response '
        '(sim/ground_truth, or lidar/pose and imu/data yaw on the real '
        'vehicle); prints a table and saves the figure.',
    )
    p.add_argument('bag', type=Path, help='the bag directory')
    p.add_argument(
        '--settling-band',
        type=float,
        default=0.02,
        help='settling band as a fraction of the step (default 0.02)',
    )
    p.add_argument(
        '--rise',
        type=float,
        nargs=2,
        default=(0.0, 1.0),
        metavar=('LO', 'HI'),
        help="rise-time levels as fractions of the step (default 0 1: the paper's 0-100 %%)",
    )
    _plot_options(p)
    p.set_defaults(func=guarded('analyze', _cmd_analyze))


__all__: list[str] = ['add_analysis_commands']
