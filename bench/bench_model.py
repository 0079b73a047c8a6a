# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Speed of the plant model: single-vehicle steps and batched vehicle-steps per second.

Run: ``.venv/bin/python bench/bench_model.py [--rounds 7] [--no-write]``.

Cases (all at the plant rate of ``config/quadfloat.yaml``, 1 kHz physics, a sailing
wrench of 2 N thrust plus small torques, the state fed back step after step):

* ``PlantModel.step`` called in a Python loop (what the plant node does), for 5,000
  and for 20,000 steps: the two rates must agree within 20 % (cost linear in steps);
* ``PlantModel.simulate`` (whole trajectory returned as one array), same lengths;
* ``PlantModel.step_batch`` on 1,000 vehicles (and 10,000 for scale): vehicle-steps/s;
* with the wall contact on (``PlantModel(vehicle, environment)``): the ``step`` loop
  far from the wall (a 100 m pool: only the per-step reach test runs), the same loop in
  the configured pool (the sailing vehicle reaches the wall after 1,520 steps and
  slides along it for 90 % of the 20,000), and the batch in the configured pool (its
  random start positions put about 10 % of the vehicles into the wall).

The cases run interleaved, ``--rounds`` times, so that load on a shared machine hits
all of them alike; each cell is the median over the rounds (spread: min-max).  Before
each run the script waits (up to ``--quiet-wait`` seconds) until the other processes
leave both cores nearly idle (from ``/proc/stat``), and it reports the CPU-time rate
too, so a busy machine shows up in the table rather than silently in the numbers.  The
table is printed and written into the ``## Plant model`` section of
``docs/benchmarks.md`` (other sections of that file are left as they are).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import dataclasses
import os
from pathlib import Path
import platform
import re
import statistics
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadfloat_ros.model.dynamics import PlantModel  # noqa: E402
from quadfloat_ros.params import load_config  # noqa: E402

COMMAND = '.venv/bin/python bench/bench_model.py'
SECTION = '## Plant model'
TARGET_SINGLE = 50_000.0
TARGET_BATCH = 2_000_000.0
# Fossen's PythonVehicleSimulator, Otter USV, measured on this machine kind (brief).
PVS_OTTER = {5_000: 6_700.0, 20_000: 2_300.0}
SAILING_WRENCH = np.array([2.0, 0.01, 0.02, 0.002])


def _single_steps(model: PlantModel, n: int, dt: float) -> tuple[float, float]:
    """Wall and CPU seconds for ``n`` calls of ``model.step`` feeding the state back."""
    state = model.initial_state()
    wrench = SAILING_WRENCH.copy()
    step = model.step
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(n):
        state = step(state, wrench, dt)
    elapsed = time.perf_counter() - start, time.process_time() - cpu
    assert np.all(np.isfinite(state))
    return elapsed


def _simulate(model: PlantModel, n: int, dt: float) -> tuple[float, float]:
    """Wall and CPU seconds for one ``simulate`` call of ``n`` steps."""
    start, cpu = time.perf_counter(), time.process_time()
    traj = model.simulate(model.initial_state(), SAILING_WRENCH, dt, n)
    elapsed = time.perf_counter() - start, time.process_time() - cpu
    assert traj.shape == (n + 1, 12)
    return elapsed


def _batch(model: PlantModel, n_vehicles: int, n_steps: int, dt: float) -> tuple[float, float]:
    """Wall and CPU seconds for ``n_steps`` calls of ``step_batch`` on ``n_vehicles`` vehicles."""
    rng = np.random.default_rng(1)
    states = np.zeros((n_vehicles, 12))
    states[:, 0:2] = rng.uniform(-0.5, 0.5, (n_vehicles, 2))
    states[:, 3:5] = rng.uniform(-0.1, 0.1, (n_vehicles, 2))
    states[:, 5] = rng.uniform(-np.pi, np.pi, n_vehicles)
    wrenches = np.tile(SAILING_WRENCH, (n_vehicles, 1))
    wrenches[:, 1:] += rng.normal(0.0, 0.01, (n_vehicles, 3))
    model.step_batch(states, wrenches, dt)  # allocate the workspace first
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(n_steps):
        states = model.step_batch(states, wrenches, dt)
    elapsed = time.perf_counter() - start, time.process_time() - cpu
    assert np.all(np.isfinite(states))
    return elapsed


Stats = tuple[float, float, float, float]


def _busy_cores(interval: float = 0.3) -> float:
    """Cores' worth of CPU used by anything over ``interval`` s (Linux; 0 elsewhere)."""

    def sample() -> tuple[int, int]:
        fields = [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
        return sum(fields), fields[3] + fields[4]  # total, idle + iowait

    try:
        t0, i0 = sample()
        time.sleep(interval)
        t1, i1 = sample()
    except (OSError, ValueError, IndexError):
        return 0.0
    total = max(t1 - t0, 1)
    return (os.cpu_count() or 1) * (1.0 - (i1 - i0) / total)


def wait_until_quiet(max_wait_s: float, busy_limit: float = 0.15) -> bool:
    """Wait until under ``busy_limit`` cores are busy; False if ``max_wait_s`` passed."""
    deadline = time.monotonic() + max_wait_s
    while True:
        if _busy_cores() <= busy_limit:
            return True
        if time.monotonic() >= deadline:
            return False


def measure(rounds: int, quiet_wait_s: float = 0.0) -> tuple[dict[str, Stats], int, int]:
    """Return ({case: (median, min, max, median by CPU time)}, runs, runs not quiet)."""
    cfg = load_config()
    model = PlantModel(cfg.vehicle)
    walled = PlantModel(cfg.vehicle, cfg.environment)
    far = PlantModel(cfg.vehicle, dataclasses.replace(cfg.environment, pool_diameter_m=100.0))
    dt = 1.0 / cfg.plant.physics_rate_hz
    # (case, work units per run, runner); units are steps or vehicle-steps.
    cases: list[tuple[str, float, Callable[[], tuple[float, float]]]] = [
        ('step_5000', 5_000, lambda: _single_steps(model, 5_000, dt)),
        ('step_20000', 20_000, lambda: _single_steps(model, 20_000, dt)),
        ('simulate_5000', 5_000, lambda: _simulate(model, 5_000, dt)),
        ('simulate_20000', 20_000, lambda: _simulate(model, 20_000, dt)),
        ('batch_1000', 1_000 * 100, lambda: _batch(model, 1_000, 100, dt)),
        ('batch_10000', 10_000 * 10, lambda: _batch(model, 10_000, 10, dt)),
        ('step_20000_far', 20_000, lambda: _single_steps(far, 20_000, dt)),
        ('step_20000_wall', 20_000, lambda: _single_steps(walled, 20_000, dt)),
        ('batch_1000_wall', 1_000 * 100, lambda: _batch(walled, 1_000, 100, dt)),
    ]
    for _, _, run in cases:  # warm-up: imports, caches
        run()
    rates: dict[str, list[float]] = {name: [] for name, _, _ in cases}
    cpu_rates: dict[str, list[float]] = {name: [] for name, _, _ in cases}
    runs = noisy = 0
    for r in range(rounds):
        # Rotate the order each round so no case always runs first or last.
        for name, units, run in cases[r % len(cases) :] + cases[: r % len(cases)]:
            if quiet_wait_s > 0 and not wait_until_quiet(quiet_wait_s):
                noisy += 1
            runs += 1
            wall, cpu = run()
            rates[name].append(units / wall)
            cpu_rates[name].append(units / max(cpu, 1e-9))
    stats = {
        k: (statistics.median(v), min(v), max(v), statistics.median(cpu_rates[k]))
        for k, v in rates.items()
    }
    return stats, runs, noisy


def machine() -> str:
    """One line: CPU model, core count, Python and numpy versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f'{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}, '
        f'CPython {platform.python_version()}, numpy {np.__version__}'
    )


def _fmt(rate: Stats) -> str:
    med, lo, hi, _ = rate
    return f'{med:,.0f} ({lo:,.0f}-{hi:,.0f})'


def _cpu(rate: Stats) -> str:
    return f'{rate[3]:,.0f}'


def table(res: dict[str, Stats], rounds: int, load: tuple[float, float], quiet: str) -> str:
    """The markdown section (heading, command, machine, table, verdicts)."""
    single_ok = min(res['step_5000'][0], res['step_20000'][0]) >= TARGET_SINGLE
    batch_ok = res['batch_1000'][0] >= TARGET_BATCH
    ratio = res['step_5000'][0] / res['step_20000'][0]
    sim_ratio = res['simulate_5000'][0] / res['simulate_20000'][0]
    lines = [
        SECTION,
        '',
        f'Command: `{COMMAND}` ({rounds} interleaved rounds; median, with min-max over '
        'the rounds in brackets).',
        '',
        f'Machine: {machine()}; load average {load[0]:.2f} before, {load[1]:.2f} after. '
        f'{quiet} "By CPU time" divides by this process\'s CPU time instead of the wall '
        'clock.',
        '',
        'One vehicle at the plant rate (1 kHz physics, fixed-step RK4, sailing wrench '
        '2 N + small torques, state fed back each step); a batch steps N vehicles per '
        'call.',
        '',
        '| case | rate (wall clock) | by CPU time | target | Fossen PVS Otter (brief) |',
        '|---|---|---|---|---|',
        f'| `step` loop, 5,000 steps | {_fmt(res["step_5000"])} steps/s | '
        f'{_cpu(res["step_5000"])} | >= {TARGET_SINGLE:,.0f} | {PVS_OTTER[5_000]:,.0f} steps/s |',
        f'| `step` loop, 20,000 steps | {_fmt(res["step_20000"])} steps/s | '
        f'{_cpu(res["step_20000"])} | >= {TARGET_SINGLE:,.0f} | '
        f'{PVS_OTTER[20_000]:,.0f} steps/s |',
        f'| `simulate`, 5,000 steps | {_fmt(res["simulate_5000"])} steps/s | '
        f'{_cpu(res["simulate_5000"])} | | |',
        f'| `simulate`, 20,000 steps | {_fmt(res["simulate_20000"])} steps/s | '
        f'{_cpu(res["simulate_20000"])} | | |',
        f'| `step_batch`, 1,000 vehicles | {_fmt(res["batch_1000"])} vehicle-steps/s | '
        f'{_cpu(res["batch_1000"])} | >= {TARGET_BATCH:,.0f} | |',
        f'| `step_batch`, 10,000 vehicles (scale) | {_fmt(res["batch_10000"])} '
        f'vehicle-steps/s | {_cpu(res["batch_10000"])} | | |',
        f'| walls on, `step` loop far from the wall, 20,000 steps | '
        f'{_fmt(res["step_20000_far"])} steps/s | {_cpu(res["step_20000_far"])} | | |',
        f'| walls on, `step` loop, 90 % of 20,000 steps sliding along the wall | '
        f'{_fmt(res["step_20000_wall"])} steps/s | {_cpu(res["step_20000_wall"])} | | |',
        f'| walls on, `step_batch`, 1,000 vehicles, ~10 % in the wall | '
        f'{_fmt(res["batch_1000_wall"])} vehicle-steps/s | {_cpu(res["batch_1000_wall"])} '
        '| | |',
        '',
        f'- Wall contact: far from the wall a step costs '
        f'{res["step_20000"][0] / res["step_20000_far"][0] - 1:+.1%} against open water '
        f'(the per-step reach test); sliding along it '
        f'{res["step_20000"][0] / res["step_20000_wall"][0] - 1:+.1%}; the batch with '
        f'vehicles in the wall {res["batch_1000"][0] / res["batch_1000_wall"][0] - 1:+.1%}.',
        f'- Linear cost: `step` rate at 5,000 / at 20,000 steps = {ratio:.2f} '
        f'({"within" if abs(ratio - 1) <= 0.2 else "OUTSIDE"} 20 %); `simulate`: '
        f'{sim_ratio:.2f}.',
        f'- Single-vehicle target (>= {TARGET_SINGLE:,.0f} steps/s): '
        f'{"met" if single_ok else "MISSED"}.',
        f'- Batch target (>= {TARGET_BATCH:,.0f} vehicle-steps/s at 1,000 vehicles): '
        f'{"met" if batch_ok else "MISSED"}.',
        '- Where the time goes: one RK4 step of the batch path is about 290 numpy calls '
        '(about 70 per derivative evaluation, all `out=` into preallocated rows, no '
        'broadcasting); at 1,000 vehicles a call costs about as much in fixed overhead '
        'as in arithmetic, which is why 10,000 vehicles per call run faster per vehicle. '
        'The single-vehicle path is scalar `math` code: four derivative evaluations of '
        'about 100 floating-point operations each per step.',
        '',
    ]
    return '\n'.join(lines)


def write_section(path: Path, section: str) -> None:
    """Replace (or append) the ``## Plant model`` section of ``path``."""
    text = path.read_text() if path.is_file() else '# Benchmarks\n\n'
    pattern = re.compile(rf'^{re.escape(SECTION)}\n.*?(?=^## |\Z)', re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: section + '\n', text, count=1)
    else:
        text = text.rstrip('\n') + '\n\n' + section + '\n'
    path.write_text(text.rstrip('\n') + '\n')


def main(argv: list[str] | None = None) -> int:
    """Measure, print the table and write it into docs/benchmarks.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=7, help='interleaved rounds')
    parser.add_argument(
        '--quiet-wait',
        type=float,
        default=120.0,
        help='seconds to wait for idle cores before each run (0: never)',
    )
    parser.add_argument(
        '--no-write', action='store_true', help='print only; leave docs/benchmarks.md alone'
    )
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error('--rounds must be >= 1')
    before = os.getloadavg()[0]
    res, runs, noisy = measure(args.rounds, args.quiet_wait)
    if args.quiet_wait > 0:
        quiet = (
            f'Each run waited for idle cores (other processes using < 0.15 core, up to '
            f'{args.quiet_wait:.0f} s): {runs - noisy} of {runs} runs started quiet.'
        )
    else:
        quiet = 'Runs did not wait for idle cores.'
    section = table(res, args.rounds, (before, os.getloadavg()[0]), quiet)
    print(section)
    if not args.no_write:
        write_section(ROOT / 'docs' / 'benchmarks.md', section)
    return 0


if __name__ == '__main__':
    sys.exit(main())
