# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat montecarlo``: Table 1's metrics over N vehicles drawn within +-PCT, or
(``--mission FILE``) the pipe mission's odds.

The verb parses and prints; the computation is
:func:`quadfloat_ros.analysis.montecarlo.run_montecarlo`, the files
:func:`quadfloat_ros.analysis.montecarlo_report.write_outputs` (``docs/montecarlo.md``);
the mission mode is :mod:`quadfloat_ros.cli.montecarlo_mission` (``docs/mission.md``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from quadfloat_ros.cli.errors import ExitCode, UsageError
from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.params import load_config

# The Monte Carlo modules load scipy: the functions import them, so that --help does not.

__all__ = ['TABLE1_DEFAULTS', 'VERB', 'add_arguments', 'format_summary', 'main']

#: The Table 1 mode's defaults (None in the parser, so that the mission mode can refuse
#: them and give the shared ones its own).
TABLE1_DEFAULTS: dict[str, Any] = {
    'n': 1000,
    'spread': 10.0,
    'scenario': 'y-step',
    'tolerance': 20.0,
    'column': 'sim',
}


def format_summary(result: Any) -> str:
    """The printed summary: the distribution per metric, the pass fractions, the worst.

    :param result: a :class:`~quadfloat_ros.analysis.montecarlo.MonteCarloResult`.
    :return: the text.
    """
    from quadfloat_ros.analysis.montecarlo_report import summary_rows

    rows = summary_rows(result)
    ok = sum(s == 'ok' for s in result.status)
    lines = [
        f'{result.scenario}: {result.n} vehicles, parameters within ±{result.spread_pct:g} % '
        f'(seed {result.seed}); simulated in {result.run_time_s:.1f} s, '
        f'measured in {result.metrics_time_s:.1f} s; {ok} ran to the end',
    ]
    if result.currents is not None:
        env = result.currents[0]
        lines.append(
            f'water current towards {env.current_direction_rad:g} rad, speed within '
            f'±{result.current_spread_pct:g} % of '
            f'{env.current_speed_m_s / result.current_factors[0]:.4g} m/s (gusts '
            f'{env.current_gust_std_m_s:g} m/s std), each vehicle its own'
        )
    lines += [
        f'{"metric":<22} {"paper " + result.column:>9} {"p5":>9} {"median":>9} {"p95":>9} '
        f'{"within ±" + format(result.tolerance_pct, "g") + " %":>12}',
    ]
    for row in rows[:-1]:
        lines.append(
            f'{row["metric"]:<22} {row["paper"]:>9.4g} {row["p5"]:>9.4g} '
            f'{row["median"]:>9.4g} {row["p95"]:>9.4g} {row["fraction_within"]:>12.1%}'
        )
    lines.append(f'{"every metric":<22} {"":>40} {rows[-1]["fraction_within"]:>12.1%}')
    lines.append(f"worst vehicles (largest deviation from the paper's {result.column} column):")
    for i in result.worst(5):
        devs = ', '.join(
            f'{m} {result.values[m][i]:.4g}'
            + (
                ''
                if math.isnan(result.deviation_pct[m][i])
                else f' ({result.deviation_pct[m][i]:.0f} % off)'
            )
            for m in result.values
        )
        # The four parameters drawn farthest from nominal (all are in worst.csv).
        drawn = [(n, f) for n, f in zip(result.names, result.factors[i]) if not math.isnan(f)]
        drawn.sort(key=lambda nf: -abs(nf[1] - 1.0))
        factors = ', '.join(f'{name} x{f:.3f}' for name, f in drawn[:4])
        lines.append(f'  #{i} [{result.status[i]}] {devs}; {factors}')
    return '\n'.join(lines)


def main(args: argparse.Namespace) -> int:
    """Run the fleet (or the mission's runs), print the summary and write the files."""
    from quadfloat_ros.cli import montecarlo_mission

    if args.mission is not None:
        return montecarlo_mission.main(args)
    for attr, option in montecarlo_mission.MISSION_ONLY:
        if getattr(args, attr) not in (None, False):
            raise UsageError(f'{option}: a mission option, needs --mission FILE')
    for attr, value in TABLE1_DEFAULTS.items():
        if getattr(args, attr) is None:
            setattr(args, attr, value)
    from quadfloat_ros.analysis.montecarlo import run_montecarlo
    from quadfloat_ros.analysis.montecarlo_report import write_outputs
    from quadfloat_ros.analysis.paper_sim import paper_sim_config
    from quadfloat_ros.graph.description import parse_current, parse_waves

    # The column's configuration: the paper-sim overlay for the simulation column.
    config = paper_sim_config(args.config) if args.column == 'sim' else load_config(args.config)
    config = montecarlo_mission.apply_sets(config, args.set)
    if args.current is not None:
        speed, direction = parse_current(args.current)
        config = config.replace(
            'environment', current_speed_m_s=speed, current_direction_rad=direction
        )
    if args.waves is not None:
        config = config.replace('environment', **parse_waves(args.waves))
    if args.disturbance_feedforward is not None:
        config = config.replace(
            'controller', disturbance_feedforward=args.disturbance_feedforward == 'true'
        )
    result = run_montecarlo(
        config,
        args.n,
        args.spread,
        seed=args.seed,
        scenario=args.scenario,
        duration_s=args.duration,
        tolerance_pct=args.tolerance,
        jobs=args.jobs,
        column=args.column,
        current_spread_pct=args.current_spread,
    )
    print(format_summary(result))
    for path in write_outputs(result, args.out):
        print(f'wrote {path}')
    return ExitCode.OK


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The fleet (size, spread, seed), the experiment, the tolerance and the outputs; the
    mission mode's options."""
    p.add_argument(
        '--n',
        '--runs',
        type=int,
        default=None,
        metavar='N',
        help='vehicles (default 1000); with --mission: runs (default 200; '
        'with --strongest-current: runs at each speed, default 4)',
    )
    p.add_argument(
        '--spread',
        type=float,
        default=None,
        metavar='PCT',
        help='half-width of the uniform draw of each parameter, %% (default 10)',
    )
    p.add_argument(
        '--seed', type=int, default=0, metavar='S', help='seed of the draws (default 0)'
    )
    p.add_argument(
        '--scenario',
        default=None,
        choices=('y-step', 'psi-staircase'),
        help='the Table 1 experiment (default y-step)',
    )
    p.add_argument(
        '--duration',
        type=float,
        default=None,
        metavar='S',
        help="sim seconds (default: the scenario's, 200 s for the y step)",
    )
    p.add_argument(
        '--tolerance',
        type=float,
        default=None,
        metavar='PCT',
        help="pass band around the paper's simulation column, %% (default 20)",
    )
    p.add_argument(
        '--jobs',
        type=int,
        default=1,
        metavar='J',
        help='processes to split the fleet over (same result for any J; default 1)',
    )
    p.add_argument(
        '--column',
        default=None,
        choices=('sim', 'exp'),
        help="Table 1's column: sim (default; the paper-sim overlay applied to the "
        "configuration: motors off) or exp (the configuration as is: the vehicle's)",
    )
    p.add_argument(
        '--current',
        default=None,
        metavar='SPEED,DIRECTION',
        help='a steady water current in m/s towards DIRECTION rad from odom +x, as '
        "quadfloat sim --current; unset: the file's",
    )
    p.add_argument(
        '--current-spread',
        type=float,
        default=None,
        metavar='PCT',
        help="with a current: half-width of the uniform draw of each vehicle's current "
        'speed, %% (default: --spread); each vehicle gets gusts of its own. With --mission: '
        "of each run's current speed around the mission file's (default 30)",
    )
    p.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='SECTION.KEY=VALUE',
        help='change one key of the configuration (VALUE read as YAML, validated), e.g. '
        'controller.kp_x=0.5, or with --mission one of the mission file, e.g. '
        "mission.integral_frame=body (the mission sets the controller's); repeatable",
    )
    m = p.add_argument_group('the pipe mission (docs/mission.md)')
    m.add_argument(
        '--mission',
        type=Path,
        default=None,
        metavar='FILE',
        help="run the mission file's mission N times in its pure closed loop instead, "
        'each run with its own sensor seed, current speed and plant x/y damping, and '
        'report the success rate with its 95 %% interval',
    )
    m.add_argument(
        '--damping-spread',
        type=float,
        default=None,
        metavar='PCT',
        help="half-width of the uniform draw of each run's plant x and y damping, each "
        'its own factor, %% (default 30); the positioning keeps the configured damping',
    )
    m.add_argument(
        '--damping-std-fraction',
        type=float,
        default=None,
        metavar='F',
        help='tell the positioning its damping is known to F (relative 1-sigma; '
        'default 0: taken as exact)',
    )
    m.add_argument(
        '--only-run',
        type=int,
        default=None,
        metavar='I',
        help='rerun run I of the seed alone and write its report and figure',
    )
    m.add_argument(
        '--goals',
        default=None,
        metavar='NAME,...',
        help='the goals a run must meet to succeed, besides completing (default all: '
        'stations,lateral,heading,along,wall); each pass rate is reported anyway',
    )
    m.add_argument(
        '--strongest-current',
        type=float,
        nargs='?',
        const=1.0,
        default=None,
        metavar='SHARE',
        help="bisect on the current's speed for the largest the mission succeeds "
        'against, a speed succeeding when at least SHARE of its runs do (default 1: '
        'every one), with the nominal damping and with the spreads',
    )
    p.add_argument(
        '--waves',
        default=None,
        metavar='RMS[,PERIOD[,DIRECTION]]',
        help="waves on, as quadfloat sim --waves: each vehicle's pool's sloshing modes, "
        "driven by its own hull, plus ambient waves of RMS m (0: none); unset: the file's",
    )
    p.add_argument(
        '--disturbance-feedforward',
        choices=('true', 'false'),
        default=None,
        help="controller.disturbance_feedforward: each vehicle's disturbance estimator "
        "fed forward; unset: the file's",
    )
    add_config_option(p)
    p.add_argument(
        '--out', type=Path, default=Path('out/montecarlo'), metavar='DIR', help='output directory'
    )


VERB = Verb(
    'montecarlo',
    help="Table 1's metrics over N vehicles with parameters drawn within ±PCT, or a "
    "mission's odds",
    description='Draw N vehicles around the configured one (mass, inertias, damping, '
    'restoring, motor lag and delay, each within ±PCT), give each its own sensor '
    'noise seed, run the scenario on all of them at once (the batched closed loop), '
    "and write the distribution of Table 1's metrics (DIR/vehicles.csv, "
    'summary.csv, histograms.png), the fraction within the tolerance of the '
    "paper's simulation column, and the worst vehicles with their parameters "
    '(worst.csv, worst.json). docs/montecarlo.md. With --mission FILE: N runs of '
    "the pipe mission with drawn currents and damping, the success rate and each goal's "
    '(DIR/runs.csv, summary.csv, worst.csv, worst.json, mission_montecarlo.png); '
    'docs/mission.md.',
    add_arguments=add_arguments,
    main=main,
)
