# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The job behind ``quadfloat paper``: the paper's experiments on the node graph, compared
with its Table 1.

Not the verb's options (:mod:`quadfloat_ros.cli.paper`), nor the metrics' definitions
(:mod:`quadfloat_ros.analysis.paper`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
import concurrent.futures
import contextlib
import csv
from dataclasses import dataclass
import math
import os
from pathlib import Path
import queue
import subprocess
import sys
import time

import numpy as np

from quadfloat_ros.analysis import paper, paper_sim, plotting
from quadfloat_ros.analysis.metrics import StepMetrics, StepMetricsError, segment_steps
from quadfloat_ros.analysis.series import read_series
from quadfloat_ros.bag import open_bag
from quadfloat_ros.cli.errors import ExitCode, JobError
from quadfloat_ros.graph.description import GraphOptions, describe_graph
from quadfloat_ros.graph.launcher import run_graph
from quadfloat_ros.params import Config, load_config
from quadfloat_ros.sim.closed_loop import Trajectory

CONTROL_RUNS = ('y-step', 'psi-staircase')
VALIDATION_RUNS = ('roll-impulse', 'pitch-impulse', 'yaw-impulse')
# Runs of the default configuration (motors on) against the experimental column.
EXP_PREFIX = 'exp-'
# A recorded run must begin with the plant's first sample (t = 0).
START_TOLERANCE_NS = 20_000_000
#: Topics with one message per tick in a lockstep run (the plant's, the drivers', the
#: controller's or the open-loop scenario's wrench, the mixer's): each must be whole.
PER_TICK_TOPICS = (
    '/imu/raw',
    '/imu/data',
    '/cmd_wrench',
    '/mixer/achieved_wrench',
    '/motors/thrust_cmd',
)


@dataclass(frozen=True)
class RunResult:
    """One scenario run: its bag and how long it took."""

    scenario: str
    bag: Path
    wall_s: float


def _progress(text: str) -> None:
    print(text, flush=True)


@contextlib.contextmanager
def _output_to(log: Path) -> Iterator[None]:
    """Send this process's stdout and stderr (file descriptors 1 and 2, which the
    graph's processes inherit and rclpy's logging writes to) into ``log``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(log, 'w') as out:
            os.dup2(out.fileno(), 1)
            os.dup2(out.fileno(), 2)
            yield
            sys.stdout.flush()
            sys.stderr.flush()
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)


def run_scenario(
    scenario: str,
    bag: Path,
    *,
    duration_s: float | None,
    config: Path | None,
    single_process: bool,
    timeout_s: float,
) -> RunResult:
    """Run one scenario on the node graph in lockstep, recording ``bag``; raise on failure.

    The graph is the one ``quadfloat sim --scenario S --record BAG`` starts
    (:func:`~quadfloat_ros.graph.description.describe_graph`, run by
    :func:`~quadfloat_ros.graph.launcher.run_graph`); its log goes to ``BAG.log``.
    """
    graph = describe_graph(
        GraphOptions(
            scenario=scenario,
            duration_s=duration_s,
            mode='lockstep',
            params_file=config,
            record=bag,
        )
    )
    log = bag.with_suffix('.log')
    t0 = time.monotonic()
    with _output_to(log):
        code = run_graph(graph, single_process=single_process, timeout_s=timeout_s)
    return _finished(scenario, bag, code, t0)


def _finished(scenario: str, bag: Path, code: int, t0: float) -> RunResult:
    """The run that exited with ``code``: its result, or its log's tail as a JobError."""
    log = bag.with_suffix('.log')
    if code != 0:
        tail = log.read_text().splitlines()[-15:]
        raise JobError(
            f'scenario {scenario} failed (exit {code}); log {log}:\n  ' + '\n  '.join(tail)
        )
    check_complete(bag)
    return RunResult(scenario, bag, time.monotonic() - t0)


def check_complete(bag: Path) -> None:
    """Raise unless every per-tick topic has a message for each tick of the run.

    The ground truth has one per tick (the run's first state to its last); the
    commands answer every tick but the last.  A bag short of that lost messages (the
    recorder's drop count sees only gaps between the sequence numbers it received).

    :raises JobError: naming the bag, the topic and how many messages are missing.
    """
    with open_bag(bag) as reader:
        counts = {t: info.message_count for t, info in reader.topics.items()}
    ticks = counts.get('/sim/ground_truth', 0)
    for topic in PER_TICK_TOPICS:
        if topic in counts and counts[topic] < ticks - 1:
            raise JobError(
                f'{bag}: {topic} has {counts[topic]} messages for the {ticks} ticks of '
                f'the run: the recording lost {ticks - 1 - counts[topic]}'
            )


def trajectory_from_bag(bag: Path, scenario: str) -> Trajectory:
    """Ground truth and setpoints of a recorded run, as a closed-loop Trajectory.

    States come from ``sim/ground_truth`` (pose columns; velocities are left NaN, they
    are not needed by the metrics); setpoints are held from each ``setpoint`` stamp.
    """
    with open_bag(bag) as reader:
        topics = [t for t in ('/sim/ground_truth', '/setpoint') if t in reader.topics]
        series = read_series(reader, topics)
    truth = series['/sim/ground_truth']
    t_ns = truth.t_ns
    if len(t_ns) == 0 or t_ns[0] > START_TOLERANCE_NS:
        first = f'{t_ns[0] / 1e9:.3f} s' if len(t_ns) else 'never'
        raise JobError(
            f'{bag}: /sim/ground_truth starts at {first}, not at 0: the '
            f'recording missed the start of the run'
        )
    states = np.full((len(t_ns), 12), math.nan)
    states[:, 0:6] = truth.values[:, 0:6]
    setpoints = np.full((len(t_ns), 3), math.nan)
    if '/setpoint' in series and len(series['/setpoint']):
        sp = series['/setpoint']
        idx = np.searchsorted(sp.t_ns, t_ns, side='right') - 1
        ok = idx >= 0
        setpoints[ok] = sp.values[idx[ok]][:, 0:3]
    nan4 = np.full((len(t_ns), 4), math.nan)
    return Trajectory(
        t_s=t_ns / 1e9,
        states=states,
        setpoints=setpoints,
        measured=np.full((len(t_ns), 3), math.nan),
        wrench_commanded=nan4,
        wrench_achieved=nan4,
        thrusts_n=nan4,
        lidar_ticks=(),
        scenario_name=scenario,
        sensors='models',
        physics_dt_s=math.nan,
    )


def write_csv(rows: Sequence[paper.ComparisonRow], path: Path) -> None:
    """Both calibrations beside both columns, one row per metric (:func:`paper.csv_rows`)."""
    with open(path, 'w', newline='') as f:
        csv.writer(f).writerows(paper.csv_rows(rows))


def _stair_metrics(traj: Trajectory) -> list[StepMetrics]:
    """Our metrics of every stair of the psi staircase that can be analysed."""
    stairs = []
    for k in range(len(segment_steps(traj.t_s, traj.setpoints[:, 2]))):
        try:
            stairs.append(paper.psi_stair_metrics(traj, k))
        except (paper.PaperError, StepMetricsError):
            break  # the last stair of a cut run may be too short to measure
    return stairs


def _plots(
    out: Path, trajs: dict[str, Trajectory], metrics: paper.Table1Metrics, config: Config
) -> list[Path]:
    """Draw every figure of the job (PNG and SVG twin each); return the PNG paths."""
    rows = {s: [r for r in paper.TABLE_1 if r.signal == s] for s in paper.SIGNALS}
    figures = [
        (
            'y_step',
            plotting.draw_y_step(
                trajs['y-step'], metrics.y, rows['y'], tilt_limit_rad=paper.TILT_LIMIT_RAD
            ),
        )
    ]
    p = trajs['psi-staircase']
    figures.append(
        ('psi_staircase', plotting.draw_psi_staircase(p, _stair_metrics(p), rows['psi']))
    )
    y_exp, p_exp = trajs.get(f'{EXP_PREFIX}y-step'), trajs.get(f'{EXP_PREFIX}psi-staircase')
    if y_exp is not None and p_exp is not None:  # the default file, motors on
        m_exp = paper.table1_metrics(y_exp, p_exp).y
        y_fig = plotting.draw_y_step(y_exp, m_exp, rows['y'], tilt_limit_rad=paper.TILT_LIMIT_RAD)
        y_fig.figure.suptitle('0.1 m y step, default configuration (motors on), with Table 1')
        figures.append((f'{EXP_PREFIX}y_step', y_fig))
        p_fig = plotting.draw_psi_staircase(p_exp, _stair_metrics(p_exp), rows['psi'])
        p_fig.figure.suptitle('ψ staircase, default configuration (motors on), with Table 1')
        figures.append((f'{EXP_PREFIX}psi_staircase', p_fig))
    wall = plotting.wall_limit_m(config.environment.pool_diameter_m, config.vehicle.hull_radius_m)
    for name in VALIDATION_RUNS:
        if name in trajs:
            figures.append((name, plotting.draw_impulse(trajs[name], name, wall_m=wall)))
    return [plotting.save(drawn, out / f'{name}.png')[0] for name, drawn in figures]


def run_scenario_process(
    scenario: str,
    bag: Path,
    *,
    duration_s: float | None,
    config: Path | None,
    single_process: bool,
    timeout_s: float,
    domain: int,
) -> RunResult:
    """:func:`run_scenario` as ``quadfloat sim --scenario S --record BAG`` in a process of
    its own on ``domain`` (so that runs can go at once); its output goes to ``BAG.log``."""
    command = [sys.executable, '-m', 'quadfloat_ros.cli.main', 'sim', '--scenario', scenario]
    command += ['--mode', 'lockstep', '--record', str(bag), '--timeout', f'{timeout_s:g}']
    if duration_s is not None:
        command += ['--duration', f'{duration_s:g}']
    if config is not None:
        command += ['--config', str(config)]
    if single_process:
        command.append('--single-process')
    t0 = time.monotonic()
    with open(bag.with_suffix('.log'), 'w') as out:
        code = subprocess.run(
            command,
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env={**os.environ, 'ROS_DOMAIN_ID': str(domain)},
            check=False,
        ).returncode
    return _finished(scenario, bag, code, t0)


def _run_all(
    runs: Sequence[str],
    bags: Path,
    durations: dict[str, float | None],
    *,
    config: Path,
    single_process: bool,
    timeout_s: float,
    domains: Sequence[int] = (),
) -> dict[str, Trajectory]:
    """Run each scenario of ``runs`` into ``bags/NAME`` (an ``exp-`` run on the default
    file), saying how each went; return each run's trajectory, read from its bag.

    With two or more ``domains``, as many runs go at once, each a process of its own on
    one of them, the longest first; with fewer, one after the other in this process.
    """
    if len(domains) > 1:
        return _run_at_once(
            runs, bags, durations, config=config, single_process=single_process,
            timeout_s=timeout_s, domains=domains,
        )  # fmt: skip
    trajs: dict[str, Trajectory] = {}
    for i, name in enumerate(runs, 1):
        _progress(f'[{i}/{len(runs)}] {name}: running the node graph (lockstep) ...')
        scenario = name.removeprefix(EXP_PREFIX)
        res = run_scenario(
            scenario,
            bags / name,
            duration_s=durations.get(scenario),
            config=None if name.startswith(EXP_PREFIX) else config,
            single_process=single_process,
            timeout_s=timeout_s,
        )
        trajs[name] = trajectory_from_bag(res.bag, scenario)
        sim_s = trajs[name].t_s[-1]
        _progress(
            f'      {sim_s:.0f} s simulated in {res.wall_s:.1f} s wall '
            f'({sim_s / res.wall_s:.1f}x real time); bag {res.bag}'
        )
    return trajs


def _run_at_once(
    runs: Sequence[str],
    bags: Path,
    durations: dict[str, float | None],
    *,
    config: Path,
    single_process: bool,
    timeout_s: float,
    domains: Sequence[int],
) -> dict[str, Trajectory]:
    """:func:`_run_all` with ``len(domains)`` runs at once (see there)."""
    free: queue.Queue[int] = queue.Queue()
    for d in domains:
        free.put(d)

    def one(name: str) -> tuple[str, RunResult]:
        scenario = name.removeprefix(EXP_PREFIX)
        domain = free.get()
        try:
            return name, run_scenario_process(
                scenario,
                bags / name,
                duration_s=durations.get(scenario),
                config=None if name.startswith(EXP_PREFIX) else config,
                single_process=single_process,
                timeout_s=timeout_s,
                domain=domain,
            )
        finally:
            free.put(domain)

    # The long y steps first, so that the short runs fill in beside them.
    order = sorted(runs, key=lambda name: not name.endswith('y-step'))
    _progress(
        f'{len(runs)} runs of the node graph (lockstep), {len(domains)} at once, each on '
        f'ROS_DOMAIN_ID {", ".join(map(str, domains))} as it frees ...'
    )
    trajs: dict[str, Trajectory] = {}
    with concurrent.futures.ThreadPoolExecutor(len(domains)) as pool:
        futures = [pool.submit(one, name) for name in order]
        for i, future in enumerate(concurrent.futures.as_completed(futures), 1):
            name, res = future.result()  # a failed run raises its JobError here
            scenario = name.removeprefix(EXP_PREFIX)
            trajs[name] = trajectory_from_bag(res.bag, scenario)
            sim_s = trajs[name].t_s[-1]
            _progress(
                f'[{i}/{len(runs)}] {name}: {sim_s:.0f} s simulated in {res.wall_s:.1f} s '
                f'wall ({sim_s / res.wall_s:.1f}x real time); bag {res.bag}'
            )
    return trajs


def _out_of_tolerance(rows: Sequence[paper.ComparisonRow], tilt_rad: float) -> list[str]:
    """One line per metric out of tolerance, and the tilt if it reached the design limit."""
    failed = [
        f'{r.signal} {r.metric}: ours {r.ours:.4g}, paper {r.paper_sim} '
        f'({r.deviation_pct:.1f} % off)'
        for r in rows
        if not r.passed
    ]
    if tilt_rad >= paper.TILT_LIMIT_RAD:
        failed.append(f'tilt {tilt_rad:.4f} rad >= {paper.TILT_LIMIT_RAD} rad during the y step')
    return failed


def run_paper(
    out: Path,
    *,
    config: Path | None = None,
    y_duration_s: float | None = None,
    psi_duration_s: float | None = None,
    validation: bool = True,
    single_process: bool = False,
    tolerance_pct: float = paper.TOLERANCE_PCT,
    timeout_s: float = 900.0,
    domains: Sequence[int] = (),
) -> int:
    """The whole job; return the exit code (0: every metric within tolerance).

    1. Runs the two control scenarios (0.1 m y step, psi staircase) and the three
       open-loop model-validation impulses on the node graph in lockstep, recording a
       bag of each (the graph ``quadfloat sim --record`` starts; each run's log is the
       ``.log`` file beside its bag).
    2. Reads the bags back (not in-memory state) and computes the Table 1 metrics with
       the paper's definitions (:mod:`quadfloat_ros.analysis.paper`).
    3. Writes ``DIR/table1.csv`` (signal, metric, paper_sim, paper_exp, ours,
       deviation_pct, and the second calibration's ours_exp, deviation_exp_pct), prints
       the same table, saves the figures like the paper's (PNG and SVG,
       :mod:`quadfloat_ros.analysis.plotting`).  Without ``config`` the runs use
       ``DIR/paper-sim.yaml`` (the default file with ``config/paper-sim.yaml`` applied:
       no motor dynamics) and the two control runs are repeated on the default file
       (motors on) for the experimental column.
    4. Returns 1 when a metric is out of tolerance (naming it on stderr), 0 otherwise.

    ``domains``: two or more run that many graphs at once, each in a process of its own
    on one of these ROS domains (the results are the same: each run is lockstep).

    :raises FileExistsError: ``DIR/bags`` holds bags of an earlier run.
    :raises JobError: a run failed or its recording is incomplete.
    """
    out = Path(out)
    bags = out / 'bags'
    if bags.exists() and any(bags.iterdir()):
        raise FileExistsError(
            f'{bags} holds bags of an earlier run; choose another --out '
            f'or remove it (bags are never overwritten)'
        )
    bags.mkdir(parents=True, exist_ok=True)
    # The simulation column is run on the paper-sim overlay of the default file (motors
    # off), the experimental one on the default file itself (docs/calibration.md).
    experiment = config is None
    config = paper_sim.paper_sim_config_file(out) if config is None else config
    runs = list(CONTROL_RUNS) + (list(VALIDATION_RUNS) if validation else [])
    runs += [f'{EXP_PREFIX}{name}' for name in CONTROL_RUNS] if experiment else []
    t_start = time.monotonic()
    trajs = _run_all(
        runs,
        bags,
        {'y-step': y_duration_s, 'psi-staircase': psi_duration_s},
        config=config,
        single_process=single_process,
        timeout_s=timeout_s,
        domains=domains,
    )
    metrics = paper.table1_metrics(trajs['y-step'], trajs['psi-staircase'])
    exp_metrics = None
    if experiment:
        exp_metrics = paper.table1_metrics(
            trajs[f'{EXP_PREFIX}y-step'], trajs[f'{EXP_PREFIX}psi-staircase']
        )
    rows = paper.compare(metrics, tolerance_pct, experiment=exp_metrics)
    write_csv(rows, out / 'table1.csv')
    print()
    print(paper.format_table(rows))
    tilt = metrics.max_tilt_y_step_rad
    print(
        f'\nlargest |phi|, |theta| during the y step: {tilt:.4f} rad '
        f'(design limit {paper.TILT_LIMIT_RAD} rad)'
    )
    plots = _plots(out, trajs, metrics, load_config(config))
    print(
        f'\nwrote {out / "table1.csv"} and {len(plots)} plots in {out} '
        f'({time.monotonic() - t_start:.0f} s in all)'
    )
    failed = _out_of_tolerance(rows, tilt)
    if failed:
        print(
            f"\nout of tolerance (+-{tolerance_pct:g} % of the paper's simulation):",
            file=sys.stderr,
        )
        for f in failed:
            print(f'  {f}', file=sys.stderr)
        return ExitCode.FAILURE
    print(f"\nevery metric within +-{tolerance_pct:g} % of the paper's simulation column")
    return ExitCode.OK
