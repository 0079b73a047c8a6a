# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat analyze``: the step metrics (Table 1's) of every setpoint step in a bag,
and the disturbance estimate against the truth when the bag has both; a mission's bag
(one with ``mission/file``) gets the mission report instead.

The metrics are :func:`quadfloat_ros.analysis.replay.analyze_bag`, the disturbance
:func:`quadfloat_ros.analysis.disturbance.compare_disturbance`, the mission report
:func:`quadfloat_ros.analysis.mission_bag.write_mission_report`; this verb parses, prints
and saves the figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from quadfloat_ros.analysis import plotting
from quadfloat_ros.cli.bag_figures import (
    add_figure_options,
    output_dir,
    plots_dir,
    write_figures,
)
from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.options import add_bag_argument, add_config_option
from quadfloat_ros.cli.verb import Verb

# The replay layer loads scipy: main imports it, so that --help does not.

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The bag, the settling band, the rise levels and the figure options."""
    add_bag_argument(parser)
    parser.add_argument(
        '--settling-band',
        type=float,
        default=0.02,
        help='settling band as a fraction of the step (default 0.02)',
    )
    parser.add_argument(
        '--rise',
        type=float,
        nargs=2,
        default=(0.0, 1.0),
        metavar=('LO', 'HI'),
        help="rise-time levels as fractions of the step (default 0 1: the paper's 0-100 %%)",
    )
    parser.add_argument(
        '--disturbance-settle',
        type=float,
        default=None,
        metavar='S',
        help='seconds after the first disturbance estimate left out of its RMS error '
        "(default: the estimator's slowest 2 %% settling time, default configuration: 3.9 s)",
    )
    add_config_option(
        parser, "the vehicle's configuration of a mission bag's report (its hull radius)"
    )
    add_figure_options(parser)


def mission_main(args: argparse.Namespace, reader: Any) -> int:
    """Write a mission bag's report (beside the bag, or in ``--out``; ``--no-plots``:
    without the figure) and say where."""
    from quadfloat_ros.analysis.mission_bag import write_mission_report
    from quadfloat_ros.mission import report_markdown
    from quadfloat_ros.params import load_config

    report = write_mission_report(
        reader,
        output_dir(args),
        config=load_config(args.config),
        namespace=args.namespace,
        figure=not args.no_plots,
    )
    print(f'{args.bag}: a mission bag ({report["mission"]}): the mission report')
    print(report_markdown(report))
    print(report['ending'])
    md, js, *figures = report['files']
    print(f'report: {md} (and {js})')
    if figures:
        print(f'plot: {figures[0]}')
    if args.json is not None:
        args.json.write_text(Path(js).read_text())
    return ExitCode.OK


def main(args: argparse.Namespace) -> int:
    """Print the table of step metrics and save the figure (a mission bag: its report)."""
    from quadfloat_ros.analysis.mission_bag import is_mission_bag
    from quadfloat_ros.analysis.series import open_reader

    reader, _ = open_reader(args.bag)
    with reader:
        if is_mission_bag(list(reader.topics)):
            return mission_main(args, reader)
        from quadfloat_ros.analysis.disturbance import compare_disturbance, has_disturbance
        from quadfloat_ros.analysis.replay import TOPICS, analyze_bag, find_namespace

        analysis = analyze_bag(
            reader,
            namespace=args.namespace,
            settling_band=args.settling_band,
            rise=tuple(args.rise),
        )
        ns = find_namespace(list(reader.topics), TOPICS['setpoint'], args.namespace)
        disturbance = (
            compare_disturbance(reader, namespace=ns, settle_s=args.disturbance_settle)
            if has_disturbance(reader.topics, ns)
            else None
        )
    print(
        f'{args.bag}: {len(analysis.rows)} setpoint steps, response from '
        f'{analysis.source.replace("_", " ")}; rise {args.rise[0]:g}-{args.rise[1]:g}, '
        f'settling band {100 * args.settling_band:g} % (parentheses: never settled, '
        f'time to the end of the step)'
    )
    print(analysis.table())
    if disturbance is not None:
        print(disturbance.table())
        plots = plots_dir(args)
        if plots is not None:
            drawn = plotting.draw_disturbance(disturbance, Path(args.bag).name)
            print(f'plot: {plotting.save(drawn, plots / "disturbance.png")[0]}')
    write_figures(
        args,
        'steps.png',
        (lambda: plotting.draw_steps(analysis, Path(args.bag).name)) if analysis.traces else None,
        lambda: {
            'source': analysis.source,
            'skipped': list(analysis.skipped),
            'steps': [
                {'signal': r.signal, 'unit': r.unit, **r.metrics.as_dict()} for r in analysis.rows
            ],
            **({'disturbance': disturbance.as_dict()} if disturbance is not None else {}),
        },
    )
    return ExitCode.OK


VERB = Verb(
    'analyze',
    help='step metrics of the setpoint steps in a bag',
    description="Rise time, peak and settling time (the paper's Table 1) of every "
    'setpoint step (x, y, yaw) against the recorded response '
    '(sim/ground_truth, or lidar/pose and imu/data yaw on the real '
    'vehicle); prints a table and saves the figure. A mission bag (mission/file) '
    'gets the mission report instead: mission_report.md, .json and the figure '
    'beside the bag (or in --out).',
    add_arguments=add_arguments,
    main=main,
    reads_bags=True,
)
