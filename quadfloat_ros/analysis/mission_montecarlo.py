# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pipe mission's odds: N runs with drawn currents and damping, and the strongest current.

:func:`run_mission_montecarlo` runs the mission's pure closed loop
(:func:`~quadfloat_ros.mission.closed_loop.simulate_mission`, a black box here) N times,
each run with its own sensor seed, its own current speed and its own x and y damping
(the plant's; the positioning keeps believing the mission file's current and the
configured damping, unless ``damping_std_fraction`` tells it how well that damping is
known), and judges each with the mission report's goals
(:func:`~quadfloat_ros.mission.report.mission_report`).  :func:`strongest_current`
bisects on the current's speed for the largest one the mission still succeeds against.

Ours: the draws' bookkeeping (the factors are :mod:`~quadfloat_ros.analysis.montecarlo`'s
rule, ``uniform_factors``), the success rule, the bisection.  The success rate's
confidence interval is scipy's (``binomtest(...).proportion_ci``, Wilson's score
interval).  Each run draws from a generator of its own, seeded ``(seed, run)``, so a
run's draws do not depend on how many runs there are nor on how many processes run
them.  docs/mission.md (The odds).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import concurrent.futures
import dataclasses
from dataclasses import dataclass
import math
import time
from typing import Any

import numpy as np

from quadfloat_ros.analysis.errors import MonteCarloError
from quadfloat_ros.analysis.montecarlo import uniform_factors
from quadfloat_ros.mission.closed_loop import simulate_mission
from quadfloat_ros.mission.file import Mission
from quadfloat_ros.mission.report import mission_report
from quadfloat_ros.params import Config

__all__ = [
    'CONFIDENCE',
    'GOAL_NAMES',
    'MissionDraw',
    'MissionMonteCarloResult',
    'MissionOutcome',
    'StrongestCurrent',
    'draw_run',
    'goal_limits',
    'run_mission_montecarlo',
    'run_one',
    'strongest_current',
    'success_interval',
]

#: The confidence level of the success rate's interval.
CONFIDENCE = 0.95
#: Short names of the mission report's goals, in the report's order.
GOAL_NAMES = ('stations', 'lateral', 'heading', 'along', 'wall')
#: The x and y damping's indices in ``vehicle.damping_linear``.
DAMPING_XY = (0, 1)
#: The schema's largest current speed (``current.speed_m_s``), the bisection's ceiling.
MAX_CURRENT_M_S = 2.0


@dataclass(frozen=True)
class _MissionInDrawnWater(Mission):
    """The mission as its file expects it, sailed in water of another speed.

    The plant's environment (:meth:`environment_changes`, which ``apply_to`` writes)
    gets ``water_speed_m_s``; the positioning, which reads ``current``, starts from the
    file's speed and its ``estimate_std_m_s``, as it would on the day.
    """

    water_speed_m_s: float = 0.0

    def environment_changes(self) -> dict[str, Any]:
        """The mission's environment keys with the drawn current speed."""
        return {**super().environment_changes(), 'current_speed_m_s': self.water_speed_m_s}


@dataclass(frozen=True)
class MissionDraw:
    """One run's draws.

    :ivar run: its index (its generator is seeded ``(seed, run)``).
    :ivar sensor_seed: ``simulate_mission``'s seed (IMU, LiDAR, faces).
    :ivar current_factor: the factor on the mission file's current speed.
    :ivar current_speed_m_s: the plant's current speed.
    :ivar current_seed: the plant's ``environment.current_seed`` (its gusts, if any).
    :ivar damping_x_factor: the factor on the plant's x damping.
    :ivar damping_y_factor: the factor on the plant's y damping.
    """

    run: int
    sensor_seed: int
    current_factor: float
    current_speed_m_s: float
    current_seed: int
    damping_x_factor: float
    damping_y_factor: float


@dataclass(frozen=True)
class MissionOutcome:
    """What one run did: how it ended and each goal's value.

    :ivar final_phase: the logic's last phase (``done``, ``stopped``, or another one
        when the run hit its time limit).
    :ivar trips: the failsafe causes that tripped, in order.
    :ivar values: goal name (:data:`GOAL_NAMES`) -> its value (NaN: not measured).
    :ivar met: goal name -> met.
    :ivar duration_s: the mission's length.
    :ivar current_estimate_m_s: the positioning's current at the end.
    :ivar wall_time_s: the run's wall time.
    :ivar report: the whole mission report (:func:`mission_report`).
    """

    final_phase: str
    trips: tuple[str, ...]
    values: dict[str, float]
    met: dict[str, bool]
    duration_s: float
    current_estimate_m_s: float
    wall_time_s: float
    report: dict[str, Any]

    @property
    def completed(self) -> bool:
        """The mission came to its end (not stopped, not cut at the time limit)."""
        return self.final_phase == 'done'

    @property
    def success(self) -> bool:
        """Completed, and every goal met."""
        return self.succeeds(GOAL_NAMES)

    def succeeds(self, goals: Sequence[str]) -> bool:
        """Completed, and each of ``goals`` met."""
        return self.completed and all(self.met[g] for g in goals)

    def worst_ratio(self, limits: dict[str, float]) -> float:
        """The largest value / limit over the goals with a limit above 0 (inf: a goal
        not measured, or a zero-limit goal missed)."""
        ratios = []
        for name in GOAL_NAMES:
            value, limit = self.values[name], limits[name]
            if limit > 0.0:
                ratios.append(value / limit if math.isfinite(value) else math.inf)
            elif not self.met[name]:
                ratios.append(math.inf)
        return max(ratios, default=0.0)


def _check_spread(name: str, spread_pct: float) -> None:
    uniform_factors(name, spread_pct, np.random.default_rng(0), 1)


def draw_run(
    mission: Mission, seed: int, run: int, current_spread_pct: float, damping_spread_pct: float
) -> MissionDraw:
    """One run's draws, from its own generator (seeded ``(seed, run)``).

    :raises MonteCarloError: a bad spread (naming it).
    """
    rng = np.random.default_rng([seed, run])
    sensor_seed = int(rng.integers(0, 2**31 - 4))
    current = float(uniform_factors('current spread', current_spread_pct, rng, 1)[0])
    damping = uniform_factors('damping spread', damping_spread_pct, rng, 2)
    return MissionDraw(
        run=run,
        sensor_seed=sensor_seed,
        current_factor=current,
        current_speed_m_s=mission.current.speed_m_s * current,
        current_seed=int(rng.integers(0, 2**31 - 2)),
        damping_x_factor=float(damping[0]),
        damping_y_factor=float(damping[1]),
    )


def _goal_values(report: dict[str, Any]) -> tuple[dict[str, float], dict[str, bool]]:
    goals = report['goals']
    if len(goals) != len(GOAL_NAMES):
        raise MonteCarloError(
            f'the mission report has {len(goals)} goals, expected {len(GOAL_NAMES)}: '
            f'{", ".join(GOAL_NAMES)}'
        )
    values = {n: float(g['value']) for n, g in zip(GOAL_NAMES, goals)}
    return values, {n: bool(g['met']) for n, g in zip(GOAL_NAMES, goals)}


def goal_limits(mission: Mission) -> dict[str, float]:
    """Each goal's limit (the mission report's), by :data:`GOAL_NAMES`."""
    tol = mission.tolerances
    return {
        'stations': 0.0,
        'lateral': tol.lateral_m,
        'heading': tol.heading_deg,
        'along': tol.along_error_fraction,
        'wall': 0.0,
    }


def run_one(
    mission: Mission,
    config: Config,
    draw: MissionDraw,
    *,
    damping_std_fraction: float = 0.0,
    max_duration_s: float = 600.0,
    keep_series: bool = False,
) -> tuple[MissionOutcome, Any]:
    """One run: the plant with the draw's current and damping, judged by the report.

    :param mission: the mission (its current section is what the positioning believes).
    :param config: the configuration (its vehicle is what the positioning believes).
    :param draw: the run's draws.
    :param damping_std_fraction: how well the positioning takes its damping to be known.
    :param max_duration_s: ``simulate_mission``'s limit.
    :param keep_series: return the run's series too (else None: a worker's answer
        stays small).
    :return: the outcome and the :class:`~quadfloat_ros.mission.MissionSeries` (or None).
    """
    damping = list(config.vehicle.damping_linear)
    for i, factor in zip(DAMPING_XY, (draw.damping_x_factor, draw.damping_y_factor)):
        damping[i] *= factor
    plant = config.replace('vehicle', damping_linear=tuple(damping)).replace(
        'environment', current_seed=draw.current_seed
    )
    fields = {f.name: getattr(mission, f.name) for f in dataclasses.fields(Mission)}
    sailed = _MissionInDrawnWater(**fields, water_speed_m_s=draw.current_speed_m_s)
    t0 = time.perf_counter()
    run = simulate_mission(
        sailed,
        plant,
        seed=draw.sensor_seed,
        max_duration_s=max_duration_s,
        believed=config,
        damping_std_fraction=damping_std_fraction,
    )
    wall = time.perf_counter() - t0
    report = mission_report(mission, run.series)
    values, met = _goal_values(report)
    outcome = MissionOutcome(
        final_phase=report['along_the_way']['final_phase'],
        trips=tuple(t.cause for t in run.trips),
        values=values,
        met=met,
        duration_s=report['along_the_way']['duration_s'],
        current_estimate_m_s=float(run.current_estimate_m_s[-1]),
        wall_time_s=wall,
        report=report,
    )
    return outcome, (run.series if keep_series else None)


def _run_outcome(
    mission: Mission, config: Config, draw: MissionDraw, damping_std_fraction: float
) -> MissionOutcome:
    return run_one(mission, config, draw, damping_std_fraction=damping_std_fraction)[0]


def _run_all(
    mission: Mission,
    config: Config,
    draws: Sequence[MissionDraw],
    damping_std_fraction: float,
    jobs: int,
) -> list[MissionOutcome]:
    """Every draw's outcome, in the draws' order, over ``jobs`` processes."""
    if jobs == 1 or len(draws) == 1:
        return [_run_outcome(mission, config, d, damping_std_fraction) for d in draws]
    n = len(draws)
    with concurrent.futures.ProcessPoolExecutor(min(jobs, n)) as pool:
        # One run a task: they take 1-10 s each, so the load spreads evenly; each run
        # depends on its own draw only, so the split changes nothing.
        return list(
            pool.map(_run_outcome, [mission] * n, [config] * n, draws, [damping_std_fraction] * n)
        )


def success_interval(successes: int, runs: int) -> tuple[float, float]:
    """The success rate's :data:`CONFIDENCE` interval (Wilson's score interval, scipy's).

    :raises MonteCarloError: no runs, or more successes than runs.
    """
    if runs < 1 or not 0 <= successes <= runs:
        raise MonteCarloError(f'{successes} successes in {runs} runs: must be 0 <= k <= n, n >= 1')
    from scipy.stats import binomtest

    ci = binomtest(successes, runs).proportion_ci(confidence_level=CONFIDENCE, method='wilson')
    return float(ci.low), float(ci.high)


def _check_common(seed: int, jobs: int, damping_std_fraction: float) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise MonteCarloError(f'seed = {seed!r}: must be an integer >= 0')
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise MonteCarloError(f'jobs = {jobs!r}: must be an integer >= 1')
    if not (math.isfinite(damping_std_fraction) and 0.0 <= damping_std_fraction < 1.0):
        raise MonteCarloError(
            f'damping_std_fraction = {damping_std_fraction!r}: must be in [0, 1)'
        )


def _check_goals(goals: Sequence[str]) -> tuple[str, ...]:
    unknown = [g for g in goals if g not in GOAL_NAMES]
    if unknown or isinstance(goals, str):
        raise MonteCarloError(
            f'goals = {list(goals)!r}: each must be one of {", ".join(GOAL_NAMES)}'
        )
    return tuple(goals)


def _check_runs(name: str, n: int) -> None:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise MonteCarloError(f'{name} = {n!r}: must be an integer >= 1')


@dataclass(frozen=True)
class MissionMonteCarloResult:
    """N runs of a mission and their outcomes.

    :ivar mission: the mission (as its file says).
    :ivar seed: the draws' seed.
    :ivar current_spread_pct: the current speed's half-width, percent.
    :ivar damping_spread_pct: the x and y damping's half-width, percent.
    :ivar damping_std_fraction: what the positioning was told of its damping.
    :ivar draws: each run's draws.
    :ivar outcomes: each run's outcome.
    :ivar wall_time_s: the whole Monte-Carlo's wall time.
    :ivar goals: the goals a run must meet to succeed (besides completing).
    """

    mission: Mission
    seed: int
    current_spread_pct: float
    damping_spread_pct: float
    damping_std_fraction: float
    draws: tuple[MissionDraw, ...]
    outcomes: tuple[MissionOutcome, ...]
    wall_time_s: float
    goals: tuple[str, ...] = GOAL_NAMES

    @property
    def n(self) -> int:
        """Number of runs."""
        return len(self.outcomes)

    @property
    def success(self) -> list[bool]:
        """Per run: completed, and each of :attr:`goals` met."""
        return [o.succeeds(self.goals) for o in self.outcomes]

    @property
    def successes(self) -> int:
        """Runs that succeeded."""
        return sum(self.success)

    def rate_without(self, goal: str) -> float:
        """The success rate were one goal dropped from :attr:`goals`."""
        goals = [g for g in self.goals if g != goal]
        return float(np.mean([o.succeeds(goals) for o in self.outcomes]))

    @property
    def success_rate(self) -> float:
        """Successes / runs."""
        return self.successes / self.n

    @property
    def interval(self) -> tuple[float, float]:
        """The success rate's :data:`CONFIDENCE` interval."""
        return success_interval(self.successes, self.n)

    @property
    def limits(self) -> dict[str, float]:
        """Each goal's limit."""
        return goal_limits(self.mission)

    def pass_rate(self, goal: str) -> float:
        """The share of runs that met one goal (``completed`` for the end)."""
        if goal == 'completed':
            return float(np.mean([o.completed for o in self.outcomes]))
        return float(np.mean([o.met[goal] for o in self.outcomes]))

    def distribution(self, goal: str) -> tuple[int, float, float, float]:
        """One goal's measured values: how many, p5, median, p95 (NaN: none)."""
        v = np.array([o.values[goal] for o in self.outcomes])
        v = v[np.isfinite(v)]
        if not v.size:
            return 0, math.nan, math.nan, math.nan
        p5, p50, p95 = np.percentile(v, [5, 50, 95])
        return int(v.size), float(p5), float(p50), float(p95)

    def worst(self, count: int = 10) -> list[int]:
        """The ``count`` worst runs: failures first, those that did not complete first
        among them, then by the largest value / limit over the goals."""
        limits = self.limits
        keys = [
            (ok, o.completed, -o.worst_ratio(limits), i)
            for i, (ok, o) in enumerate(zip(self.success, self.outcomes))
        ]
        return [k[-1] for k in sorted(keys)[:count]]

    def failure_causes(self) -> dict[str, int]:
        """Why runs failed: per failed run its first reason (a trip's cause when it was
        stopped, else the first goal missed), counted."""
        counts: dict[str, int] = {}
        for ok, o in zip(self.success, self.outcomes):
            if ok:
                continue
            if not o.completed:
                why = f'stopped: {o.trips[0]}' if o.trips else f'ended in {o.final_phase}'
            else:
                why = 'missed: ' + ', '.join(g for g in self.goals if not o.met[g])
            counts[why] = counts.get(why, 0) + 1
        return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


def run_mission_montecarlo(
    mission: Mission,
    config: Config,
    runs: int,
    *,
    current_spread_pct: float,
    damping_spread_pct: float,
    seed: int = 0,
    damping_std_fraction: float = 0.0,
    jobs: int = 1,
    first_run: int = 0,
    goals: Sequence[str] = GOAL_NAMES,
) -> MissionMonteCarloResult:
    """N runs of the mission, each with its own seed, current speed and x/y damping.

    :param mission: the mission (its current is the nominal one, and what the
        positioning believes).
    :param config: the configuration (its vehicle is the nominal one, and what the
        positioning believes).
    :param runs: how many runs.
    :param current_spread_pct: each run's current speed within +-this % of the file's.
    :param damping_spread_pct: each run's plant x and y damping (each its own factor)
        within +-this % of the configured.
    :param seed: the draws' seed (run i draws from a generator seeded ``(seed, i)``).
    :param damping_std_fraction: the positioning's damping uncertainty (0: taken as exact).
    :param jobs: processes (the same result for any count).
    :param first_run: the index of the first run (to rerun run I alone: I and 1 run).
    :param goals: the goals a run must meet to succeed (default: all of
        :data:`GOAL_NAMES`); each goal's pass rate is reported whatever they are.
    :return: the result.
    :raises MonteCarloError: on a bad argument, naming it.
    """
    _check_runs('runs', runs)
    _check_common(seed, jobs, damping_std_fraction)
    goals = _check_goals(goals)
    if isinstance(first_run, bool) or not isinstance(first_run, int) or first_run < 0:
        raise MonteCarloError(f'first_run = {first_run!r}: must be an integer >= 0')
    draws = [
        draw_run(mission, seed, i, current_spread_pct, damping_spread_pct)
        for i in range(first_run, first_run + runs)
    ]
    t0 = time.perf_counter()
    outcomes = _run_all(mission, config, draws, damping_std_fraction, jobs)
    return MissionMonteCarloResult(
        mission=mission,
        seed=seed,
        current_spread_pct=float(current_spread_pct),
        damping_spread_pct=float(damping_spread_pct),
        damping_std_fraction=float(damping_std_fraction),
        draws=tuple(draws),
        outcomes=tuple(outcomes),
        wall_time_s=time.perf_counter() - t0,
        goals=goals,
    )


@dataclass(frozen=True)
class StrongestCurrent:
    """The bisection on the current's speed.

    :ivar runs_per_speed: the runs at each speed tried (draws 0..K-1 of the seed).
    :ivar min_share: a speed succeeds when at least this share of its runs do.
    :ivar goals: the goals a run must meet to succeed (besides completing).
    :ivar current_spread_pct: the current's spread around each speed tried.
    :ivar damping_spread_pct: the damping's spread.
    :ivar tried: (speed m/s, successes) in the order tried.
    :ivar succeeds_m_s: the largest speed tried that succeeded (NaN: none).
    :ivar fails_m_s: the smallest speed tried above it that did not (NaN: none up to
        :data:`MAX_CURRENT_M_S`).
    :ivar causes: speed -> the failed runs' causes there (:meth:`failure_causes`).
    """

    runs_per_speed: int
    min_share: float
    goals: tuple[str, ...]
    current_spread_pct: float
    damping_spread_pct: float
    tried: tuple[tuple[float, int], ...]
    succeeds_m_s: float
    fails_m_s: float
    causes: dict[float, dict[str, int]]


def strongest_current(
    mission: Mission,
    config: Config,
    runs_per_speed: int,
    *,
    current_spread_pct: float = 0.0,
    damping_spread_pct: float = 0.0,
    seed: int = 0,
    damping_std_fraction: float = 0.0,
    jobs: int = 1,
    resolution_m_s: float = 0.01,
    min_share: float = 1.0,
    goals: Sequence[str] = GOAL_NAMES,
    progress: Callable[[float, int, int], None] | None = None,
) -> StrongestCurrent:
    """The largest current speed (the mission file's direction) the mission still
    succeeds against: bisection on the speed, a speed succeeding when at least
    ``min_share`` of its ``runs_per_speed`` runs succeed (default 1: all of them; a run
    succeeds when it completes and meets ``goals``).

    At each speed the mission is planned for that speed (its file's current set to it)
    and run with draws 0..K-1 of ``seed`` around it (the same sensor seeds and factors
    at every speed).  The bracket starts at [0, the file's speed] and doubles upward
    while the top succeeds (up to :data:`MAX_CURRENT_M_S`); a failure in still water
    ends it there.  It assumes one crossing (more current, no better odds).

    :param resolution_m_s: stop when the bracket is this narrow.
    :param progress: called with (speed, successes, runs) after each speed.
    :raises MonteCarloError: on a bad argument.
    """
    _check_runs('runs_per_speed', runs_per_speed)
    _check_common(seed, jobs, damping_std_fraction)
    _check_spread('current spread', current_spread_pct)
    _check_spread('damping spread', damping_spread_pct)
    goals = _check_goals(goals)
    if not (math.isfinite(min_share) and 0.0 < min_share <= 1.0):
        raise MonteCarloError(f'min_share = {min_share!r}: must be in (0, 1]')
    needed = math.ceil(min_share * runs_per_speed - 1e-9)
    if not (math.isfinite(resolution_m_s) and resolution_m_s > 0.0):
        raise MonteCarloError(f'resolution_m_s = {resolution_m_s!r}: must be > 0')
    tried: list[tuple[float, int]] = []
    causes: dict[float, dict[str, int]] = {}

    def succeeds(speed: float) -> bool:
        planned = dataclasses.replace(
            mission, current=dataclasses.replace(mission.current, speed_m_s=speed)
        )
        result = run_mission_montecarlo(
            planned,
            config,
            runs_per_speed,
            current_spread_pct=current_spread_pct,
            damping_spread_pct=damping_spread_pct,
            seed=seed,
            damping_std_fraction=damping_std_fraction,
            jobs=jobs,
            goals=goals,
        )
        tried.append((speed, result.successes))
        causes[speed] = result.failure_causes()
        if progress is not None:
            progress(speed, result.successes, runs_per_speed)
        return result.successes >= needed

    lo, hi = math.nan, math.nan
    top = mission.current.speed_m_s if mission.current.speed_m_s > 0.0 else 0.1
    while True:
        if succeeds(top):
            lo = top
            if top >= MAX_CURRENT_M_S:
                break
            top = min(2.0 * top, MAX_CURRENT_M_S)
        else:
            hi = top
            break
    if math.isnan(lo):  # the first speed tried fails: is still water any better?
        if succeeds(0.0):
            lo = 0.0
        else:
            hi = 0.0
    while math.isfinite(hi) and hi - lo > resolution_m_s:
        mid = round(0.5 * (lo + hi), 6)
        if succeeds(mid):
            lo = mid
        else:
            hi = mid
    return StrongestCurrent(
        runs_per_speed,
        float(min_share),
        goals,
        float(current_spread_pct),
        float(damping_spread_pct),
        tuple(tried),
        lo,
        hi,
        causes,
    )
