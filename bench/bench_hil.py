#!/usr/bin/env python3
# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Does the hardware-in-the-loop y step close the loop, run after run, at default timeouts?

Each run: the emulated Teensy (``Emulator``, the C++ firmware built with g++) on a pty,
``quadfloat sim --scenario y-step --bridge DEVICE`` against it with the package's default
staleness limits (0.1 s), armed through the mixer's ``arm`` service as a user would.  A
run closes the loop when it was armed, no failsafe or stale line was logged, the graph
exited 0 and y at the end is within [0.03, 0.2] m.  Prints one line per run and a summary.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile

import numpy as np
import yaml

from quadfloat_ros.bridge.emulator import Emulator
from quadfloat_ros.params import default_config_path, load_config

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
# The tests' harness (test/rosprobe.py): the bench arms as the HIL test does.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from rosprobe import RosHarness  # type: ignore[import-not-found]  # noqa: E402


def one_run(index: int, duration_s: float, domain: int, work: Path) -> dict:
    doc = yaml.safe_load(default_config_path().read_text())
    doc['/**']['ros__parameters']['scenario']['y_step_time_s'] = 1.0
    config = work / f'step{index}.yaml'
    config.write_text(yaml.safe_dump(doc))
    cfg = load_config(config)
    emu = Emulator(cfg, esc_arming_s=0.2).start()
    link = work / f'tty{index}'
    link.symlink_to(emu.device)
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'ROS_LOG_DIR': str(work / f'log{index}')}
    log = work / f'sim{index}.log'
    ros = RosHarness(domain)
    try:
        proc = subprocess.Popen(
            [str(QUADFLOAT), 'sim', '--scenario', 'y-step', '--bridge', str(link),
             '--duration', str(duration_s), '--config', str(config), '--timeout', '60'],
            env=env, stdout=log.open('w'), stderr=subprocess.STDOUT,
        )  # fmt: skip
        accepted = ros.arm_when_ready(lambda: proc.poll() is None)
        try:
            proc.wait(timeout=duration_s + 60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    finally:
        stats = emu.stop()
        ros.close()
    out = log.read_text()
    trips = [line for line in out.splitlines() if 'failsafe' in line or 'stale' in line]
    armed = [e[0] for e in emu.esc_events if e[3]]
    y_end = float('nan')
    if armed:
        traj = np.array(emu.trajectory)
        y_end = float(np.interp(armed[-1], traj[:, 0], traj[:, 2]))
    closed = accepted is not None and proc.returncode == 0 and not trips and 0.03 < y_end < 0.2
    return {
        'run': index,
        'closed': closed,
        'armed': accepted is not None,
        'exit': proc.returncode,
        'trips': trips[:3],
        'y_end_m': y_end,
        'late_ticks': stats.get('late_ticks'),
        'log_tail': '' if closed else out[-1500:],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=10)
    ap.add_argument('--duration', type=float, default=12.0, help='seconds of each run')
    ap.add_argument('--domain', type=int, default=61, help='first ROS domain (one per run)')
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory(prefix='bench_hil_') as tmp:
        for k in range(args.runs):
            r = one_run(k, args.duration, args.domain + k % 10, Path(tmp))
            results.append(r)
            print(
                f'run {k + 1}: {"closed" if r["closed"] else "FAILED"}; armed {r["armed"]}, '
                f'exit {r["exit"]}, y at the end {r["y_end_m"]:.3f} m, late emulator ticks '
                f'{r["late_ticks"]}, trips {r["trips"] or "none"}',
                flush=True,
            )
            if r['log_tail']:
                print(r['log_tail'], flush=True)
    closed = sum(r['closed'] for r in results)
    load = os.getloadavg()[0]
    print(f'closed the loop in {closed} of {len(results)} runs (load average now {load:.1f})')
    return 0 if closed == len(results) else 1


if __name__ == '__main__':
    raise SystemExit(main())
