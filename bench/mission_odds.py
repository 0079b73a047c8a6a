# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The example pipe mission's odds: the long Monte-Carlo runs of docs/mission.md (The odds).

    nice -n 10 .venv/bin/python bench/mission_odds.py --variant shipped --runs 200 --jobs 2
    nice -n 10 .venv/bin/python bench/mission_odds.py --variant body --runs 200 --jobs 2
    nice -n 10 .venv/bin/python bench/mission_odds.py --variant shipped --strongest 4 --jobs 2

Runs ``config/mission_pipe.yaml`` with ``config/quadfloat.yaml`` as shipped (``shipped``:
the mission's x/y integrals in odom) or with the paper's body-frame integrals (``body``:
``--set mission.integral_frame=body``),
current and x/y damping each within +-30 % (``--spread``), through
:func:`quadfloat_ros.analysis.mission_montecarlo.run_mission_montecarlo` (what
``quadfloat montecarlo --mission`` runs), writes its files to ``OUT/VARIANT`` and the figure
to ``DOCS/mission_montecarlo_VARIANT.png``, and prints the summary and markdown tables for
docs/mission.md.  ``--strongest K`` runs the bisection on the current's speed instead (K runs
a speed; with the nominal damping and with the spreads) into
``DOCS/mission_strongest_current_VARIANT.png``.  Each run is 3-10 s of CPU (a stopped
run is shorter); the runs go in chunks of ``--chunk`` (20), the files written after each
(``OUT/VARIANT/summary.md`` the tables), so a run cut short keeps what it did.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
import shutil
import sys
import time

from quadfloat_ros.analysis.mission_montecarlo import (
    GOAL_NAMES,
    MissionMonteCarloResult,
    run_mission_montecarlo,
    strongest_current,
)
from quadfloat_ros.analysis.mission_montecarlo_report import (
    GOAL_TITLES,
    format_strongest,
    format_summary,
    read_strongest,
    summary_rows,
    write_outputs,
    write_strongest,
)
from quadfloat_ros.cli.montecarlo_mission import apply_mission_sets, apply_sets
from quadfloat_ros.params import load_config

ROOT = Path(__file__).resolve().parent.parent
#: The variants: name -> the ``--set`` items (the mission file's own integral frame is
#: odom; ``body`` is the paper's loops).
VARIANTS = {'shipped': [], 'body': ['mission.integral_frame=body']}


def _markdown(result: MissionMonteCarloResult) -> str:
    low, high = result.interval
    lines = [
        f'success {result.successes}/{result.n} = **{result.success_rate:.1%}** '
        f'(95 % interval {low:.1%} to {high:.1%}), completed '
        f'{result.pass_rate("completed"):.1%}',
        '',
        '| goal | limit | p5 | median | p95 | met |',
        '|---|---|---|---|---|---|',
    ]
    for row in summary_rows(result)[: len(GOAL_NAMES)]:
        unit = f' {row["unit"]}' if row['unit'] else ''
        lines.append(
            f'| {GOAL_TITLES[row["goal"]][0]} | {row["limit"]:g}{unit} | {row["p5"]:.3g} | '
            f'{row["median"]:.3g} | {row["p95"]:.3g} | {row["pass_rate"]:.1%} |'
        )
    lines += ['', '| why runs failed (first reason) | runs |', '|---|---|']
    lines += [f'| {why} | {k} |' for why, k in result.failure_causes().items()]
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--mission', type=Path, default=ROOT / 'config' / 'mission_pipe.yaml')
    parser.add_argument('--variant', choices=tuple(VARIANTS), default='shipped')
    parser.add_argument('--runs', type=int, default=200)
    parser.add_argument('--spread', type=float, default=30.0)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--strongest', type=int, default=0, metavar='K')
    parser.add_argument('--share', type=float, default=1.0)
    parser.add_argument('--chunk', type=int, default=20)
    parser.add_argument('--replot', action='store_true', help='draw OUT/VARIANT again')
    parser.add_argument('--goals', default=','.join(GOAL_NAMES))
    parser.add_argument('--out', type=Path, default=Path('out/mission_odds'))
    parser.add_argument('--docs', type=Path, default=ROOT / 'docs')
    args = parser.parse_args(argv)
    sets = VARIANTS[args.variant]
    mission = apply_mission_sets(args.mission, sets)
    config = apply_sets(load_config(), sets)
    out = args.out / args.variant
    goals = tuple(g for g in args.goals.split(',') if g)
    start = time.perf_counter()
    if args.replot:
        searches = read_strongest(out / 'strongest_current.json')
        title = (
            f'{mission.mission.name} ({args.variant}): the strongest current '
            f'({mission.current.direction}), {next(iter(searches.values())).runs_per_speed} '
            'runs a speed'
        )
        files = write_strongest(searches, out, title)
        figure = f'mission_strongest_current_{args.variant}.png'
        shutil.copyfile(out / 'strongest_current.png', args.docs / figure)
    elif args.strongest:
        searches = {}
        for label, spread in (
            ('nominal damping and current', 0.0),
            (f'current and damping ±{args.spread:g} %', args.spread),
        ):
            search = strongest_current(
                mission,
                config,
                args.strongest,
                current_spread_pct=spread,
                damping_spread_pct=spread,
                seed=args.seed,
                jobs=args.jobs,
                min_share=args.share,
                goals=goals,
                progress=lambda v, k, n: print(f'  {v:.4g} m/s: {k}/{n}', flush=True),
            )
            print(format_strongest(search, mission.current.direction))
            searches[label] = search
        title = (
            f'{mission.mission.name} ({args.variant}): the strongest current '
            f'({mission.current.direction}), {args.strongest} runs a speed'
        )
        files = write_strongest(searches, out, title)
        figure = f'mission_strongest_current_{args.variant}.png'
        shutil.copyfile(out / 'strongest_current.png', args.docs / figure)
    else:
        rerun = ' '.join(f'--set {s}' for s in sets)

        where = args.mission.resolve()
        where = where.relative_to(ROOT) if where.is_relative_to(ROOT) else where

        def command(i: int) -> str:
            return (
                f'quadfloat montecarlo --mission {where} --seed '
                f'{args.seed} --current-spread {args.spread:g} --damping-spread '
                f'{args.spread:g} {rerun} --only-run {i} --out out/run_{i}'.replace('  ', ' ')
            )

        # In chunks, each written when done: run i's draws are its own, so the first k
        # runs of a cut-short Monte-Carlo are those of the whole one.
        result = None
        for first in range(0, args.runs, args.chunk):
            part = run_mission_montecarlo(
                mission,
                config,
                min(args.chunk, args.runs - first),
                current_spread_pct=args.spread,
                damping_spread_pct=args.spread,
                seed=args.seed,
                jobs=args.jobs,
                goals=goals,
                first_run=first,
            )
            result = part if result is None else dataclasses.replace(
                result,
                draws=result.draws + part.draws,
                outcomes=result.outcomes + part.outcomes,
                wall_time_s=time.perf_counter() - start,
            )  # fmt: skip
            files = write_outputs(result, out, settings={'set': sets}, rerun=command)
            (out / 'summary.md').write_text(_markdown(result) + '\n')
            figure = f'mission_montecarlo_{args.variant}.png'
            shutil.copyfile(out / 'mission_montecarlo.png', args.docs / figure)
            print(
                f'  {result.n} runs, {result.successes} succeeded '
                f'({time.perf_counter() - start:.0f} s)',
                flush=True,
            )
        assert result is not None
        print(format_summary(result, command))
        print()
        print(_markdown(result))
    for path in [*files, args.docs / figure]:
        print(f'wrote {path}')
    print(f'({time.perf_counter() - start:.0f} s of wall time)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
