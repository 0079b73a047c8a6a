# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What composing the graph's nodes into fewer processes buys: a measured prototype.

Run: ``.venv/bin/python bench/bench_compose.py [--sim-s 30] [--realtime-s 20]
[--repeats 3]``.  The y step of ``quadfloat sim`` (``graph.describe_graph``), run three
ways, interleaved, medians of the repeats, on a ROS domain of its own:

- ``one``: every node in one process on one EventsExecutor (``--single-process``);
- ``vehicle``: the plant in a process of its own, every other node (scenario, mixer,
  controller, the drivers: what would run on the vehicle's computer) composed in a
  second one, as a bridge and the composed vehicle process would run;
- ``per node``: a process per node (``quadfloat sim``'s default).

Each in lockstep (real-time factor) and in real time (latency from the plant's sample
to the command answering it, median and p99, deadline misses).  Every run's stats are
checked as ``bench_graph`` checks them (complete, the vehicle moved).  This uses this
tree's launcher API: it is a prototype of a layout, not an A/B of revisions.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path[0:0] = [str(ROOT), str(Path(__file__).resolve().parent)]

from bench_graph import check_run  # noqa: E402

LAYOUTS = ('one', 'vehicle', 'per node')


def run(layout: str, mode: str, duration_s: float) -> dict[str, Any]:
    """One y step in ``layout`` and ``mode``; the plant's stats (``_error`` if bad)."""
    from quadfloat_ros.graph import launcher
    from quadfloat_ros.graph.description import GraphOptions, describe_graph

    quiet = lambda *_: None  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        stats_path = Path(tmp) / 'stats.json'
        graph = describe_graph(
            GraphOptions(scenario='y-step', duration_s=duration_s, mode=mode, stats=stats_path)
        )
        nodes, params = list(graph.nodes), graph.params_file
        if layout == 'one':
            code = launcher.run_graph_in_process(nodes, params, '', timeout_s=600, log=quiet)
        elif layout == 'per node':
            code = launcher.run_graph_processes(nodes, params, '', timeout_s=600, log=quiet)
        else:
            code = _vehicle(nodes, params, quiet)
        if code != 0 or not stats_path.is_file():
            return {'_error': f'exit {code}'}
        stats: dict[str, Any] = json.loads(stats_path.read_text())
    error = check_run(stats, duration_s)
    if error is not None:
        stats['_error'] = error
    return stats


def _vehicle(nodes, params, log) -> int:
    """The plant in its own process, the rest composed in a child interpreter."""
    from quadfloat_ros.graph import launcher

    sup = launcher.Supervisor(log=log)
    plant = next(n for n in nodes if n.name == 'plant')
    rest = [n for n in nodes if n.name != 'plant']
    spec = json.dumps([[n.name, n.overrides] for n in rest])
    code = (
        'import json, sys; from quadfloat_ros.graph.launcher import NodeLaunch, '
        'run_graph_in_process; from pathlib import Path; '
        f'nodes = [NodeLaunch(n, o) for n, o in json.loads({spec!r})]; '
        f'sys.exit(run_graph_in_process(nodes, Path({str(params)!r}), "", timeout_s=600))'
    )
    sup.start('vehicle', [sys.executable, '-c', code])
    sup.start(
        'plant', launcher.node_command('plant') + launcher.ros_args(params, '', plant.overrides)
    )
    return sup.wait('vehicle', timeout_s=600)


def _child(layout: str, mode: str, seconds: float) -> dict[str, Any]:
    """One run in a fresh interpreter (rclpy initialised once per process)."""
    out = subprocess.run(
        [sys.executable, __file__, '--child', layout, mode, str(seconds)],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    try:
        result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return {'_error': f'exit {out.returncode}: {out.stderr[-1500:]}'}
    return result


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['--child']:
        print(json.dumps(run(argv[1], argv[2], float(argv[3]))))
        return 0
    parser = argparse.ArgumentParser(description=(__doc__ or '').splitlines()[0])
    parser.add_argument('--sim-s', type=float, default=30.0)
    parser.add_argument('--realtime-s', type=float, default=20.0)
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args(argv)
    from quadfloat_ros.ros.domains import claim_domain

    domain, _lock = claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_LOG_DIR'] = tempfile.mkdtemp(prefix='bench_compose_logs_')
    runs: dict[tuple[str, str], list[dict[str, Any]]] = {}
    failures = []
    load = [os.getloadavg()[0]]
    for k in range(args.repeats):
        for layout in LAYOUTS:
            for mode, seconds in (('lockstep', args.sim_s), ('realtime', args.realtime_s)):
                stats = _child(layout, mode, seconds)
                if '_error' in stats:
                    failures.append(f'{layout}, {mode}, repeat {k + 1}: {stats["_error"]}')
                    continue
                runs.setdefault((layout, mode), []).append(stats)
        load.append(os.getloadavg()[0])

    def med(layout: str, mode: str, key) -> float:
        values = [key(s) for s in runs.get((layout, mode), [])]
        return statistics.median(values) if values else float('nan')

    print(
        f'y step, {args.sim_s:g} s sim per lockstep run, {args.realtime_s:g} s per real-time '
        f'run; medians of {args.repeats} interleaved repeats; load average '
        f'{min(load):.1f}-{max(load):.1f}.\n'
    )
    print('| layout | lockstep real-time factor | real time: median | p99 | deadline misses |')
    print('|---|---|---|---|---|')
    for layout in LAYOUTS:
        rt = runs.get((layout, 'realtime'), [])
        misses = f'{sum(s["deadline_misses"] for s in rt)} / {sum(s["ticks"] for s in rt)}'
        rtf = med(layout, 'lockstep', lambda s: s['sim_time_s'] / s['wall_time_s'])
        print(
            f'| {layout} | {rtf:.1f}x'
            f' | {med(layout, "realtime", lambda s: 1e3 * s["latency_median_s"]):.2f} ms'
            f' | {med(layout, "realtime", lambda s: 1e3 * s["latency_p99_s"]):.2f} ms'
            f' | {misses} |'
        )
    print(f'\nFailed runs (left out): {len(failures) or "none"}')
    for failure in failures:
        print(f'- {failure}')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
