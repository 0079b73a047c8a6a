# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat montecarlo --mission FILE``: the pipe mission's odds (docs/mission.md, The odds).

The mission mode of :mod:`quadfloat_ros.cli.montecarlo`: N runs of the mission's pure
closed loop with drawn currents and damping (the success rate, each goal's pass rate,
the worst runs and the command that reruns each), ``--only-run I`` one of them again
with its report and figure, ``--strongest-current`` the bisection on the current's
speed.  The computation is :mod:`quadfloat_ros.analysis.mission_montecarlo`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import shlex
from typing import Any

from quadfloat_ros.analysis.mission_montecarlo import GOAL_NAMES
from quadfloat_ros.cli.errors import ExitCode, UsageError
from quadfloat_ros.params import Config

__all__ = [
    'MISSION_DEFAULTS',
    'MISSION_ONLY',
    'TABLE1_ONLY',
    'apply_sets',
    'main',
    'rerun_command',
]

#: The mission mode's defaults (the example mission's goal: +-30 % on the current and the
#: damping; the positioning takes the configured damping as exact).
MISSION_DEFAULTS = {
    'n': 200,
    'current_spread': 30.0,
    'damping_spread': 30.0,
    'damping_std_fraction': 0.0,
}
#: Runs per speed of ``--strongest-current`` unless ``--runs`` says.
STRONGEST_RUNS = 4
#: Options of the Table 1 mode alone: (attribute, option).
TABLE1_ONLY = (
    ('spread', '--spread'),
    ('scenario', '--scenario'),
    ('duration', '--duration'),
    ('tolerance', '--tolerance'),
    ('column', '--column'),
    ('current', '--current'),
)
#: Options of the mission mode alone: (attribute, option).
MISSION_ONLY = (
    ('damping_spread', '--damping-spread'),
    ('damping_std_fraction', '--damping-std-fraction'),
    ('only_run', '--only-run'),
    ('strongest_current', '--strongest-current'),
    ('goals', '--goals'),
)


def _parse_set(item: str, sections: tuple[str, ...]) -> tuple[str, str, Any]:
    import yaml

    name, sep, text = item.partition('=')
    section, dot, key = name.partition('.')
    if not sep or not dot or not section or not key:
        raise UsageError(f'--set {item!r}: must be SECTION.KEY=VALUE')
    if section not in sections:
        raise UsageError(
            f'--set {item!r}: no section {section!r} (sections: {", ".join(sections)})'
        )
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UsageError(f'--set {item!r}: the value is not YAML ({exc})') from None
    return section, key, value


def apply_sets(config: Config, sets: list[str]) -> Config:
    """The configuration with each ``SECTION.KEY=VALUE`` applied (VALUE read as YAML),
    validated again; items naming a mission file's section are left to
    :func:`apply_mission_sets`.

    :raises UsageError: an item not of that form, or a section that does not exist.
    :raises ConfigError: a key or value the section refuses (naming it).
    """
    from quadfloat_ros.mission.file import SECTIONS as MISSION_SECTIONS

    for item in sets:
        section, key, value = _parse_set(item, (*Config.sections(), *MISSION_SECTIONS))
        if section not in MISSION_SECTIONS:
            config = config.replace(section, **{key: value})
    return config


def apply_mission_sets(path: Path, sets: list[str]) -> Any:
    """The mission of ``path`` with each ``SECTION.KEY=VALUE`` of a mission file's
    section applied (e.g. ``mission.integral_frame=body``, which a configuration's
    ``controller.integral_frame`` cannot change: the mission sets it), validated again.

    :raises UsageError: an item not of that form.
    :raises MissionFileError: a key or value the mission file refuses (naming it).
    """
    import yaml

    from quadfloat_ros.mission.file import SECTIONS as MISSION_SECTIONS
    from quadfloat_ros.mission.file import load_mission, mission_from_mapping

    mine = [
        parsed
        for parsed in (_parse_set(item, (*Config.sections(), *MISSION_SECTIONS)) for item in sets)
        if parsed[0] in MISSION_SECTIONS
    ]
    mission = load_mission(path)  # the file as written must be valid (errors name it)
    if not mine:
        return mission
    raw = yaml.safe_load(Path(path).read_text())
    for section, key, value in mine:
        raw.setdefault(section, {})[key] = value
    return mission_from_mapping(raw, source=f'{path} (with --set)')


def rerun_command(args: argparse.Namespace, run: int) -> str:
    """The command that reruns one run of this Monte-Carlo alone, with its figure."""
    words = [
        'quadfloat',
        'montecarlo',
        '--mission',
        str(args.mission),
        '--seed',
        str(args.seed),
        '--current-spread',
        f'{args.current_spread:g}',
        '--damping-spread',
        f'{args.damping_spread:g}',
    ]
    if args.damping_std_fraction:
        words += ['--damping-std-fraction', f'{args.damping_std_fraction:g}']
    for item in args.set:
        words += ['--set', item]
    if tuple(args.goals) != GOAL_NAMES:
        words += ['--goals', ','.join(args.goals)]
    if args.config is not None:
        words += ['--config', str(args.config)]
    words += ['--only-run', str(run), '--out', str(args.out / f'run_{run}')]
    return shlex.join(words)


def _check_options(args: argparse.Namespace) -> None:
    """Refuse the Table 1 mode's options in the mission mode, and fill in the defaults."""
    for attr, option in TABLE1_ONLY:
        if getattr(args, attr) is not None:
            raise UsageError(f'{option}: a Table 1 option, not for --mission')
    for attr, value in MISSION_DEFAULTS.items():
        if getattr(args, attr) is None:
            setattr(args, attr, value)
    if args.only_run is not None and args.strongest_current is not None:
        raise UsageError('--only-run and --strongest-current: one or the other')
    if args.goals is None:
        args.goals = GOAL_NAMES
    else:
        args.goals = tuple(g for g in args.goals.split(',') if g)
        unknown = [g for g in args.goals if g not in GOAL_NAMES]
        if unknown:
            raise UsageError(
                f'--goals {unknown[0]!r}: not a goal (goals: {", ".join(GOAL_NAMES)})'
            )


def _only_run(args: argparse.Namespace, mission: Any, config: Config) -> int:
    from quadfloat_ros.analysis.mission_montecarlo import draw_run, run_one
    from quadfloat_ros.analysis.plotting import draw_mission, save
    from quadfloat_ros.mission import report_markdown

    draw = draw_run(mission, args.seed, args.only_run, args.current_spread, args.damping_spread)
    outcome, series = run_one(
        mission,
        config,
        draw,
        damping_std_fraction=args.damping_std_fraction,
        keep_series=True,
    )
    text = report_markdown(outcome.report)
    print(text)
    print(
        f'run {draw.run}: {outcome.final_phase}'
        + (f' [{" ".join(outcome.trips)}]' if outcome.trips else '')
        + f', {"success" if outcome.succeeds(args.goals) else "failure"}; sensor seed '
        f'{draw.sensor_seed}, '
        f'current {draw.current_speed_m_s:.4g} m/s (x{draw.current_factor:.3f}), damping x '
        f'x{draw.damping_x_factor:.3f}, y x{draw.damping_y_factor:.3f}'
    )
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f'run_{draw.run}.md'
    path.write_text(text)
    print(f'wrote {path}')
    title = (
        f'{mission.mission.name}, run {draw.run} of seed {args.seed}: current '
        f'x{draw.current_factor:.3f}, damping x{draw.damping_x_factor:.3f} / '
        f'x{draw.damping_y_factor:.3f}'
    )
    drawn = draw_mission(mission, series, config.vehicle.hull_radius_m, title)
    for p in save(drawn, args.out / f'run_{draw.run}.png'):
        print(f'wrote {p}')
    return ExitCode.OK


def _strongest(args: argparse.Namespace, mission: Any, config: Config) -> int:
    from quadfloat_ros.analysis.mission_montecarlo import strongest_current
    from quadfloat_ros.analysis.mission_montecarlo_report import (
        format_strongest,
        write_strongest,
    )

    runs = args.n if args.n_given else STRONGEST_RUNS
    searches = {}
    for label, current_spread, damping_spread in (
        ('nominal damping', 0.0, 0.0),
        (
            f'current ±{args.current_spread:g} %, damping ±{args.damping_spread:g} %',
            args.current_spread,
            args.damping_spread,
        ),
    ):
        search = strongest_current(
            mission,
            config,
            runs,
            current_spread_pct=current_spread,
            damping_spread_pct=damping_spread,
            seed=args.seed,
            damping_std_fraction=args.damping_std_fraction,
            jobs=args.jobs,
            min_share=args.strongest_current,
            goals=args.goals,
            progress=lambda v, k, n: print(f'  {v:.4g} m/s: {k}/{n}', flush=True),
        )
        print(format_strongest(search, mission.current.direction))
        searches[label] = search
    title = (
        f'{mission.mission.name}: the strongest current ({mission.current.direction}), '
        f'{runs} runs a speed'
    )
    for path in write_strongest(searches, args.out, title):
        print(f'wrote {path}')
    return ExitCode.OK


def main(args: argparse.Namespace) -> int:
    """The mission mode: the Monte-Carlo, one run of it, or the strongest current."""
    from quadfloat_ros.params import load_config

    args.n_given = args.n is not None
    _check_options(args)
    mission = apply_mission_sets(args.mission, args.set)
    config = apply_sets(load_config(args.config), args.set)
    if args.only_run is not None:
        return _only_run(args, mission, config)
    if args.strongest_current is not None:
        return _strongest(args, mission, config)
    from quadfloat_ros.analysis.mission_montecarlo import run_mission_montecarlo
    from quadfloat_ros.analysis.mission_montecarlo_report import format_summary, write_outputs

    result = run_mission_montecarlo(
        mission,
        config,
        args.n,
        current_spread_pct=args.current_spread,
        damping_spread_pct=args.damping_spread,
        seed=args.seed,
        damping_std_fraction=args.damping_std_fraction,
        jobs=args.jobs,
        goals=args.goals,
    )
    print(format_summary(result, lambda i: rerun_command(args, i)))
    settings = {'set': list(args.set), 'config': None if args.config is None else str(args.config)}
    for path in write_outputs(
        result, args.out, settings=settings, rerun=lambda i: rerun_command(args, i)
    ):
        print(f'wrote {path}')
    return ExitCode.OK
