# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Monte-Carlo run time: N vehicles x the 200 s y step, batched (target: 1,000 in < 2 min).

Run: ``.venv/bin/python bench/bench_montecarlo.py [--n 1000] [--repeats 3] [--spread 10]
[--jobs 1]``.

Each repeat is one whole :func:`quadfloat_ros.analysis.montecarlo.run_montecarlo` (the
draws, the batched closed loop with the sensor models, the Table 1 metrics of every
vehicle), the same seed each time.  Printed (markdown): per repeat the simulation, the
metrics and the total wall time, then the medians and the load average, and the time
per tick and vehicle.  ``--jobs J`` splits the fleet over J processes (the loop itself
uses one thread: OpenBLAS is not called); on a shared machine the load average says how
shared it was.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import statistics
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadfloat_ros.analysis.montecarlo import run_montecarlo  # noqa: E402
from quadfloat_ros.analysis.paper_sim import paper_sim_config  # noqa: E402
from quadfloat_ros.params import load_config  # noqa: E402

TARGET_S = 120.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--n', type=int, default=1000)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--spread', type=float, default=10.0)
    parser.add_argument('--duration', type=float, default=None, help='default: 200 s')
    parser.add_argument('--column', choices=('sim', 'exp'), default='sim')
    parser.add_argument(
        '--jobs', type=int, default=1, help='processes (quadfloat montecarlo --jobs)'
    )
    args = parser.parse_args()
    # As quadfloat montecarlo: the paper-sim configuration for the simulation column.
    config = paper_sim_config() if args.column == 'sim' else load_config()
    rows = []
    print(
        f'N = {args.n}, spread ±{args.spread:g} %, y step, sensors on, '
        f'column {args.column}, jobs {args.jobs}\n'
    )
    print('| repeat | simulation s | metrics s | total s | load average (1 min) |')
    print('|---|---|---|---|---|')
    for k in range(args.repeats):
        t0 = time.perf_counter()
        result = run_montecarlo(
            config,
            args.n,
            args.spread,
            seed=0,
            duration_s=args.duration,
            jobs=args.jobs,
            column=args.column,
        )
        total = time.perf_counter() - t0
        load = os.getloadavg()[0]
        rows.append((result.run_time_s, result.metrics_time_s, total, load))
        print(
            f'| {k + 1} | {result.run_time_s:.1f} | {result.metrics_time_s:.1f} | '
            f'{total:.1f} | {load:.2f} |'
        )
    sim, met, total, load = (statistics.median(c) for c in zip(*rows))
    ticks = (args.duration or config.scenario.y_step_duration_s) * config.plant.control_rate_hz
    verdict = 'met' if total < TARGET_S else 'MISSED'
    print(
        f'\nmedian: simulation {sim:.1f} s, metrics {met:.1f} s, total {total:.1f} s '
        f'(target < {TARGET_S:.0f} s: {verdict}); {1e6 * sim / (ticks * args.n):.2f} us '
        f'per vehicle-tick; load average {load:.2f} on {os.cpu_count()} cores'
    )
    print(f'fraction within ±20 % on every metric: {result.all_passed.mean():.1%}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
