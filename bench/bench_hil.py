#!/usr/bin/env python3
# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Does the hardware-in-the-loop y step close the loop, run after run, at default timeouts?

Each run: the emulated Teensy (``Emulator``, the C++ firmware built with g++) on a pty,
``quadfloat sim --scenario y-step --bridge DEVICE`` against it with the package's default
staleness limits (0.1 s), armed through the mixer's ``arm`` service as a user would.  A
run closes the loop when it was armed, no failsafe or stale line was logged after it was
armed (the lines before, all zero thrust, are counted apart), the graph exited 0 and y at
the end is within [0.03, 0.2] m.  Prints one line per run and a summary.

``--fifo PRIORITY`` runs the emulator and the graph under SCHED_FIFO (as ``chrt -f``
would: set on this process before the run, inherited by the emulator's threads and
firmware and by every node process).  ``--ab fifo`` alternates that with default
scheduling run by run, ``--ab gc`` the collector frozen after start-up (what every node
process does) with ``QUADFLOAT_GC_FREEZE=0``, so both sides see the same machine; each
node process that paused 10 ms or more for the collector says so (``gc:`` lines).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

from quadfloat_ros.bridge.emulator import Emulator
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros.gc_pauses import GC_FREEZE_ENV

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
# The tests' harness (test/rosprobe.py): the bench arms as the HIL test does.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from rosprobe import RosHarness  # type: ignore[import-not-found]  # noqa: E402


class EmulatorProcess:
    """``quadfloat teensy emulate`` in a process of its own (its plant thread then
    shares no interpreter lock with this process's rclpy), read back from its stats."""

    def __init__(self, config: Path, link: Path, stats: Path, duration_s: float) -> None:
        self._stats = stats
        self._proc = subprocess.Popen(
            [str(QUADFLOAT), 'teensy', 'emulate', '--config', str(config), '--link', str(link),
             '--stats', str(stats), '--esc-arming', '0.2', '--duration', str(duration_s)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        deadline = time.monotonic() + 60.0
        while not link.exists():
            if time.monotonic() > deadline or self._proc.poll() is not None:
                raise RuntimeError(
                    f'quadfloat teensy emulate: no {link} (exit {self._proc.poll()})'
                )
            time.sleep(0.05)

    def stop(self) -> dict:
        self._proc.send_signal(signal.SIGINT)
        self._proc.wait(30)
        return json.loads(self._stats.read_text())


def one_run(
    index: int,
    duration_s: float,
    domain: int,
    work: Path,
    extra_env: dict[str, str],
    emulator: str = 'thread',
) -> dict:
    doc = yaml.safe_load(default_config_path().read_text())
    doc['/**']['ros__parameters']['scenario']['y_step_time_s'] = 1.0
    config = work / f'step{index}.yaml'
    config.write_text(yaml.safe_dump(doc))
    cfg = load_config(config)
    link = work / f'tty{index}'
    emu: Emulator | EmulatorProcess
    if emulator == 'process':
        emu = EmulatorProcess(config, link, work / f'emu{index}.json', duration_s + 120.0)
    else:
        emu = Emulator(cfg, esc_arming_s=0.2).start()
        link.symlink_to(emu.device)
    env = {
        **os.environ,
        **extra_env,
        'ROS_DOMAIN_ID': str(domain),
        'ROS_LOG_DIR': str(work / f'log{index}'),
    }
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
    # A stall counts once the vehicle is armed; before, every command is zero thrust
    # anyway, and the first ones of a start-up can come late (counted apart).
    lines = out.splitlines()
    armed_at = next((i for i, line in enumerate(lines) if 'supervisor: armed' in line), len(lines))
    stalls = [i for i, line in enumerate(lines) if 'failsafe' in line or 'stale' in line]
    trips = [lines[i] for i in stalls if i > armed_at]
    before_arming = sum(i < armed_at for i in stalls)
    gc_lines = [line for line in out.splitlines() if ' gc: ' in line]
    y_end = float('nan')
    if isinstance(emu, EmulatorProcess):  # its state when it stopped, after the graph
        if stats['max_thrust_n'] > 0.0:
            y_end = float(stats['final_state'][1])
    else:
        armed = [e[0] for e in emu.esc_events if e[3]]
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
        'stale_before_arming': before_arming,
        'gc': gc_lines,
        'y_end_m': y_end,
        'late_ticks': stats.get('late_ticks'),
        'log_tail': '' if closed else out[-1500:],
    }


def _scheduling(fifo_priority: int) -> None:
    """Set this process's policy (0: default) for what it starts next."""
    if fifo_priority:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
    else:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=10)
    ap.add_argument('--duration', type=float, default=12.0, help='seconds of each run')
    ap.add_argument('--domain', type=int, default=61, help='first ROS domain (one per run)')
    ap.add_argument(
        '--fifo',
        type=int,
        default=0,
        metavar='PRIORITY',
        help='run under SCHED_FIFO at this priority (1-99; needs the right)',
    )
    ap.add_argument(
        '--emulator',
        choices=('thread', 'process'),
        default='thread',
        help="the emulated Teensy's plant in this process's thread (as test_hil.py runs "
        'it) or in a process of its own (quadfloat teensy emulate)',
    )
    ap.add_argument(
        '--ab',
        choices=('fifo', 'gc', 'emulator'),
        default=None,
        help='alternate run by run: fifo = --fifo against default scheduling; '
        'gc = the collector frozen after start-up (the default) against '
        f'{GC_FREEZE_ENV}=0; emulator = its own process against a thread',
    )
    ap.add_argument(
        '--logs',
        type=Path,
        default=None,
        metavar='DIR',
        help="copy each failed run's graph log (simN.log) into DIR",
    )
    args = ap.parse_args()  # fmt: skip
    # (name, SCHED_FIFO priority or 0, environment, emulator) of each variant, in turn.
    em = args.emulator
    variants: list[tuple[str, int, dict[str, str], str]]
    if args.ab == 'fifo':
        variants = [(f'fifo {args.fifo or 10}', args.fifo or 10, {}, em), ('default', 0, {}, em)]
    elif args.ab == 'gc':
        variants = [
            ('gc frozen', args.fifo, {}, em),
            ('gc unfrozen', args.fifo, {GC_FREEZE_ENV: '0'}, em),
        ]
    elif args.ab == 'emulator':
        variants = [
            ('emulator process', args.fifo, {}, 'process'),
            ('emulator thread', args.fifo, {}, 'thread'),
        ]
    else:
        variants = [(f'fifo {args.fifo}' if args.fifo else 'default', args.fifo, {}, em)]
    results: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix='bench_hil_') as tmp:
        for k in range(args.runs):
            name, fifo, extra_env, emulator = variants[k % len(variants)]
            _scheduling(fifo)
            try:
                r = one_run(k, args.duration, args.domain + k % 10, Path(tmp), extra_env, emulator)
            finally:
                _scheduling(0)
            results.setdefault(name, []).append(r)
            print(
                f'run {k + 1} ({name}): {"closed" if r["closed"] else "FAILED"}; armed '
                f'{r["armed"]}, exit {r["exit"]}, y at the end {r["y_end_m"]:.3f} m, late '
                f'emulator ticks {r["late_ticks"]}, stale lines before arming '
                f'{r["stale_before_arming"]}, trips {r["trips"] or "none"}',
                flush=True,
            )
            for line in r['gc']:
                print(f'  {line}', flush=True)
            if r['log_tail']:
                print(r['log_tail'], flush=True)
                if args.logs is not None:
                    args.logs.mkdir(parents=True, exist_ok=True)
                    shutil.copy(Path(tmp) / f'sim{k}.log', args.logs / f'sim{k}.log')
    load = os.getloadavg()[0]
    for name, runs in results.items():
        closed = sum(r['closed'] for r in runs)
        print(f'{name}: closed the loop in {closed} of {len(runs)} runs')
    print(f'load average now {load:.1f}')
    return 0 if all(r['closed'] for runs in results.values() for r in runs) else 1


if __name__ == '__main__':
    raise SystemExit(main())
