# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The files and the printed summary of a mission Monte-Carlo (``quadfloat montecarlo --mission``).

:func:`write_outputs` writes them for a
:class:`~quadfloat_ros.analysis.mission_montecarlo.MissionMonteCarloResult`,
:func:`format_summary` is what the verb prints; docs/mission.md lists the columns.
No rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import csv
import json
import math
from pathlib import Path
from typing import Any

from quadfloat_ros.analysis.mission_montecarlo import (
    CONFIDENCE,
    GOAL_NAMES,
    MissionMonteCarloResult,
    StrongestCurrent,
)

__all__ = [
    'GOAL_TITLES',
    'format_strongest',
    'format_summary',
    'read_strongest',
    'run_rows',
    'strongest_record',
    'summary_rows',
    'write_outputs',
    'write_strongest',
]

#: How the summary names each goal, and its unit.
GOAL_TITLES = {
    'stations': ('stations not reached', ''),
    'lateral': ('lateral deviation, peak', 'm'),
    'heading': ('heading error in a dwell, peak', 'deg'),
    'along': ('along-pipe error / distance since a face', ''),
    'wall': ('wall contacts', ''),
}
#: How many worst runs are written out, and printed.
WORST_COUNT = 10
PRINTED_WORST = 5


def run_rows(result: MissionMonteCarloResult) -> list[dict[str, Any]]:
    """One row per run: its draws, how it ended, each goal's value and whether met."""
    rows = []
    for d, o, ok in zip(result.draws, result.outcomes, result.success):
        row: dict[str, Any] = {
            'run': d.run,
            'sensor_seed': d.sensor_seed,
            'current_factor': round(d.current_factor, 6),
            'current_speed_m_s': d.current_speed_m_s,
            'current_seed': d.current_seed,
            'damping_x_factor': round(d.damping_x_factor, 6),
            'damping_y_factor': round(d.damping_y_factor, 6),
            'final_phase': o.final_phase,
            'trips': ' '.join(o.trips),
        }
        for g in GOAL_NAMES:
            row[g] = o.values[g]
            row[f'{g}_met'] = o.met[g]
        row.update(
            completed=o.completed,
            success=ok,
            duration_s=round(o.duration_s, 3),
            current_estimate_m_s=o.current_estimate_m_s,
            wall_time_s=round(o.wall_time_s, 2),
        )
        rows.append(row)
    return rows


def summary_rows(result: MissionMonteCarloResult) -> list[dict[str, Any]]:
    """Per goal: its limit, the pass rate and the distribution of its value; then the
    completion and the success rate with its interval."""
    rows: list[dict[str, Any]] = []
    for g in GOAL_NAMES:
        defined, p5, median, p95 = result.distribution(g)
        rows.append(
            {
                'goal': g,
                'title': GOAL_TITLES[g][0],
                'limit': result.limits[g],
                'unit': GOAL_TITLES[g][1],
                'measured': defined,
                'p5': p5,
                'median': median,
                'p95': p95,
                'pass_rate': result.pass_rate(g),
                'ci_low': math.nan,
                'ci_high': math.nan,
            }
        )
    blank = dict.fromkeys(('limit', 'p5', 'median', 'p95', 'ci_low', 'ci_high'), math.nan)
    rows.append(
        {
            **blank,
            'goal': 'completed',
            'title': 'completed (not stopped)',
            'unit': '',
            'measured': result.n,
            'pass_rate': result.pass_rate('completed'),
        }
    )
    low, high = result.interval
    rows.append(
        {
            **blank,
            'goal': 'success',
            'title': 'success (completed, ' + ', '.join(result.goals) + ' met)',
            'unit': '',
            'measured': result.n,
            'pass_rate': result.success_rate,
            'ci_low': low,
            'ci_high': high,
        }
    )
    return rows


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    with path.open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _fmt(value: float) -> str:
    return 'n/a' if not math.isfinite(value) else f'{value:.4g}'


def format_summary(
    result: MissionMonteCarloResult, rerun: Callable[[int], str] | None = None
) -> str:
    """The printed summary: the success rate and its interval, each goal's pass rate and
    distribution, why runs failed, the worst runs with their draws (and the command
    that reruns each, when ``rerun`` gives it)."""
    low, high = result.interval
    lines = [
        f'{result.mission.mission.name}: {result.n} runs, current within '
        f'±{result.current_spread_pct:g} % of {result.mission.current.speed_m_s:g} m/s '
        f'({result.mission.current.direction}), x and y damping within '
        f"±{result.damping_spread_pct:g} % (the positioning: the file's current, the "
        f'configured damping, known to {result.damping_std_fraction:g}), seed {result.seed}; '
        f'{result.wall_time_s:.0f} s',
        f'success {result.successes}/{result.n} = {result.success_rate:.1%}, '
        f'{CONFIDENCE:.0%} interval {low:.1%} to {high:.1%} (Wilson; a success completes '
        f'and meets {", ".join(result.goals) or "no goal"}); completed '
        f'{result.pass_rate("completed"):.1%}',
        'success were one goal dropped: '
        + ', '.join(f'{g} {result.rate_without(g):.1%}' for g in result.goals),
        f'{"goal":<42} {"limit":>7} {"p5":>8} {"median":>8} {"p95":>8} {"met":>7}',
    ]
    for row in summary_rows(result)[: len(GOAL_NAMES)]:
        title = row['title'] + (f' ({row["unit"]})' if row['unit'] else '')
        lines.append(
            f'{title:<42} {_fmt(row["limit"]):>7} {_fmt(row["p5"]):>8} '
            f'{_fmt(row["median"]):>8} {_fmt(row["p95"]):>8} {row["pass_rate"]:>7.1%}'
        )
    causes = result.failure_causes()
    if causes:
        lines.append('why runs failed (each its first reason): ' + '; '.join(
            f'{why} {k}' for why, k in causes.items()
        ))  # fmt: skip
    lines.append('worst runs:')
    for i in result.worst(PRINTED_WORST):
        d, o = result.draws[i], result.outcomes[i]
        values = ', '.join(
            f'{g} {_fmt(o.values[g])}{"" if o.met[g] else " (missed)"}' for g in GOAL_NAMES
        )
        trips = f' [{" ".join(o.trips)}]' if o.trips else ''
        lines.append(
            f'  run {d.run}: {o.final_phase}{trips} at {o.duration_s:.0f} s; {values}; '
            f'current x{d.current_factor:.3f}, damping x x{d.damping_x_factor:.3f}, '
            f'y x{d.damping_y_factor:.3f}'
        )
        if rerun is not None:
            lines.append(f'    {rerun(d.run)}')
    return '\n'.join(lines)


def write_outputs(
    result: MissionMonteCarloResult,
    out: Path,
    *,
    settings: dict[str, Any] | None = None,
    rerun: Callable[[int], str] | None = None,
) -> list[Path]:
    """Write ``runs.csv``, ``summary.csv``, ``worst.csv``, ``worst.json`` and the figure
    (``mission_montecarlo.png`` and its SVG twin) into ``out``.

    :param result: the result.
    :param out: the directory (created).
    :param settings: what else the JSON should hold (the configuration's changes...).
    :param rerun: run index -> the command that reruns it alone.
    :return: the files written.
    """
    from quadfloat_ros.analysis.plotting import draw_mission_montecarlo, save

    out.mkdir(parents=True, exist_ok=True)
    rows = run_rows(result)
    files = [out / 'runs.csv', out / 'summary.csv', out / 'worst.csv', out / 'worst.json']
    _write_csv(files[0], rows)
    _write_csv(files[1], summary_rows(result))
    worst = [
        {**rows[i], **({'rerun': rerun(result.draws[i].run)} if rerun else {})}
        for i in result.worst(WORST_COUNT)
    ]
    _write_csv(files[2], worst)
    low, high = result.interval
    meta = {
        'mission': result.mission.source,
        'runs': result.n,
        'seed': result.seed,
        'current_spread_pct': result.current_spread_pct,
        'damping_spread_pct': result.damping_spread_pct,
        'damping_std_fraction': result.damping_std_fraction,
        'goals': list(result.goals),
        **(settings or {}),
        'successes': result.successes,
        'success_rate': result.success_rate,
        'confidence': CONFIDENCE,
        'ci': [low, high],
        'failure_causes': result.failure_causes(),
        'wall_time_s': result.wall_time_s,
        'worst': worst,
    }
    files[3].write_text(json.dumps(meta, indent=2, allow_nan=True) + '\n')
    title = (
        f'{result.mission.mission.name}: {result.n} runs, current ±'
        f'{result.current_spread_pct:g} %, damping ±{result.damping_spread_pct:g} %\n'
        f'success {result.success_rate:.1%} ({CONFIDENCE:.0%} interval {low:.1%} to {high:.1%})'
    )
    files += save(draw_mission_montecarlo(result, title), out / 'mission_montecarlo.png')
    return files


def format_strongest(search: StrongestCurrent, direction: str) -> str:
    """The bisection's speeds and successes, and its answer."""
    lines = [
        f'strongest current ({direction}): {search.runs_per_speed} runs a speed, current '
        f'±{search.current_spread_pct:g} %, damping ±{search.damping_spread_pct:g} %; a speed '
        f'succeeds when at least {search.min_share:.0%} of its runs complete and meet '
        f'{", ".join(search.goals) or "no goal"}'
    ]
    for speed, k in search.tried:
        causes = '; '.join(f'{why} {n}' for why, n in search.causes[speed].items())
        lines.append(
            f'  {speed:.4g} m/s: {k}/{search.runs_per_speed}' + (f' ({causes})' if causes else '')
        )
    lines.append(
        f'succeeds up to {_fmt(search.succeeds_m_s)} m/s, fails at {_fmt(search.fails_m_s)} m/s'
    )
    return '\n'.join(lines)


def strongest_record(searches: dict[str, StrongestCurrent]) -> dict[str, Any]:
    """The searches as plain data (what ``strongest_current.json`` holds)."""
    return {
        label: {
            'runs_per_speed': s.runs_per_speed,
            'min_share': s.min_share,
            'goals': list(s.goals),
            'current_spread_pct': s.current_spread_pct,
            'damping_spread_pct': s.damping_spread_pct,
            'tried': [list(t) for t in s.tried],
            'succeeds_m_s': s.succeeds_m_s,
            'fails_m_s': s.fails_m_s,
            'causes': {str(k): v for k, v in s.causes.items()},
        }
        for label, s in searches.items()
    }


def write_strongest(searches: dict[str, StrongestCurrent], out: Path, title: str) -> list[Path]:
    """Write ``strongest_current.json`` and its figure (``strongest_current.png``)."""
    from quadfloat_ros.analysis.plotting import draw_strongest_current, save

    out.mkdir(parents=True, exist_ok=True)
    path = out / 'strongest_current.json'
    path.write_text(json.dumps(strongest_record(searches), indent=2, allow_nan=True) + '\n')
    return [path, *save(draw_strongest_current(searches, title), out / 'strongest_current.png')]


def read_strongest(path: Path) -> dict[str, StrongestCurrent]:
    """The searches :func:`write_strongest` wrote (:func:`strongest_record`; to draw
    them again).

    :raises MonteCarloError: a file that is not such a record (naming what is missing).
    """
    from quadfloat_ros.analysis.errors import MonteCarloError

    try:
        data = json.loads(Path(path).read_text())
        return {
            label: StrongestCurrent(
                runs_per_speed=int(s['runs_per_speed']),
                min_share=float(s['min_share']),
                goals=tuple(s['goals']),
                current_spread_pct=float(s['current_spread_pct']),
                damping_spread_pct=float(s['damping_spread_pct']),
                tried=tuple((float(v), int(k)) for v, k in s['tried']),
                succeeds_m_s=float(s['succeeds_m_s']),
                fails_m_s=float(s['fails_m_s']),
                causes={float(v): dict(c) for v, c in s['causes'].items()},
            )
            for label, s in data.items()
        }
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise MonteCarloError(f'{path}: not a strongest-current record ({exc!r})') from None
