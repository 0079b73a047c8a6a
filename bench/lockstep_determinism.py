# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Back-to-back lockstep runs in one ROS domain beside a CPU hog: how many outcomes?

    .venv/bin/python bench/lockstep_determinism.py --runs 50 [--duration 8] [--no-hog]

Each run is ``quadfloat sim --scenario y-step --duration D --seed 1 --stats F`` with a
process per node (every ``--single-every``-th run in one process); a second Python
process spins on one core the whole time.  Prints one line a run and the number of
distinct (ticks, final state) outcomes; exit 1 if there is more than one.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from quadfloat_ros.ros.domains import claim_domain  # noqa: E402
from quadfloat_ros.ros.process import die_with_parent  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=50)
    parser.add_argument('--duration', type=float, default=8.0, help='sim seconds a run')
    parser.add_argument(
        '--single-every',
        type=int,
        default=0,
        help='every Nth run with --single-process (0: never)',
    )
    parser.add_argument('--no-hog', action='store_true', help='no CPU hog')
    args = parser.parse_args()
    quadfloat = Path(sys.executable).with_name('quadfloat')
    domain, lock = claim_domain()
    tmp = Path(tempfile.mkdtemp(prefix='lockstep_det_'))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(tmp / 'log'))
    hog = (
        None
        if args.no_hog
        else subprocess.Popen(
            [sys.executable, '-c', 'while True: pass'], preexec_fn=die_with_parent
        )
    )
    outcomes: dict[tuple[Any, ...], list[int]] = {}
    t0 = time.monotonic()
    try:
        for k in range(args.runs):
            single = args.single_every > 0 and k % args.single_every == args.single_every - 1
            stats = tmp / f'run{k}.json'
            cmd = [
                str(quadfloat),
                'sim',
                '--scenario',
                'y-step',
                '--duration',
                str(args.duration),
                '--seed',
                '1',
                '--stats',
                str(stats),
                '--timeout',
                '300',
            ]
            if single:
                cmd.append('--single-process')
            t = time.monotonic()
            rc = subprocess.run(
                cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
            ).returncode
            if rc != 0:
                print(f'run {k}: exit {rc} (logs in {tmp})')
                return 1
            s = json.loads(stats.read_text())
            key = (s['ticks'], tuple(s['final_state']))
            outcomes.setdefault(key, []).append(k)
            print(
                f'run {k:2d} {"single" if single else "multi "} {time.monotonic() - t:5.1f} s '
                f'ticks {s["ticks"]} x {s["final_state"][0]!r} y {s["final_state"][1]!r} '
                f'outcome #{list(outcomes).index(key) + 1}',
                flush=True,
            )
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
        lock.close()
    print(
        f'{args.runs} runs of {args.duration} s sim in {time.monotonic() - t0:.0f} s wall, '
        f'{"with" if hog else "without"} a CPU hog: {len(outcomes)} distinct outcome(s)'
    )
    return 0 if len(outcomes) == 1 else 1


if __name__ == '__main__':
    raise SystemExit(main())
