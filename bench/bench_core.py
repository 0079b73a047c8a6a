# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Per-call cost of the core functions one 10 ms control tick runs, before and after.

Run: ``.venv/bin/python bench/bench_core.py [--baseline REV_OR_DIR] [--rounds 5]
[--repeats 5]``.  Prints a markdown table of microseconds per call; exit status 1 if a
result differs from the baseline's.

Each side (the working tree, and optionally ``--baseline``: a git revision, whose
``quadfloat_ros`` is extracted with ``git archive``, or a directory holding a
``quadfloat_ros`` package) is measured in its own subprocess, so both can be the same
package name; both load the working tree's ``config/quadfloat.yaml``.  The
subprocesses alternate ``--rounds`` times so that load on a shared machine hits both
alike.  Each function is called once per prepared input (200 inputs from a seeded
random tick sequence near the paper's operating point: small tilts, any yaw, inside
the 1.5 m pool), ``--repeats`` passes, timed in batches of 10 calls; a cell is the
median over rounds of the median batch (a preempted batch is an outlier the median
drops), or with ``--stat min`` of the fastest batch.

With a baseline the run also checks that both sides give the same results: every
function is fed the same inputs (IMU and LiDAR noise from the same seeds, sample for
sample, over more than one block of buffered normals) and the outputs are compared:
"yes" when every number agrees to 1e-12 and every flag, string, infinity and NaN is
equal, with the largest absolute difference and how many outputs are not
bit-identical.  It also checks the property the block draws of the sensor models rest
on (:func:`block_draws_match`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from io import BytesIO
import json
import math
from pathlib import Path
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
N_INPUTS = 200
BATCH = 10
TOLERANCE = 1e-12

# Row order and labels of the table; the key is what the worker reports.
ROWS = [
    ('imu_sample', 'ImuModel.sample'),
    ('correct_imu', 'correct_imu'),
    ('lidar_sample', 'LidarModel.sample'),
    ('estimate', 'estimate_planar_position'),
    ('allocate', 'Mixer.allocate'),
    ('forward', 'Mixer.forward'),
    ('specific_force', 'PlantModel.specific_force_body'),
    ('body_rates', 'PlantModel.body_rates'),
    ('pose_update', 'PoseController.update'),
    ('control_step', 'ControlLoop.step'),
    ('plant_tick', 'Simulator.advance'),
    ('rotation_matrix', 'geometry.rotation_matrix'),
    ('quat_from_euler', 'geometry.quaternion_from_euler'),
    ('euler_from_quat', 'geometry.euler_from_quaternion'),
]


# --------------------------------------------------------------------------------------
# Worker: runs inside a subprocess whose sys.path starts with the tree under test.
# --------------------------------------------------------------------------------------


def _flatten(value: Any, out: list[Any]) -> None:
    """Append every number, flag and string inside ``value`` to ``out`` in order."""
    if isinstance(value, (bool, str)) or value is None:
        out.append(value)
    elif isinstance(value, (int, float)):
        out.append(float(value))
    elif hasattr(value, 'tolist') and not isinstance(value, tuple):
        _flatten(value.tolist(), out)
    elif hasattr(value, '__dataclass_fields__'):
        for name in value.__dataclass_fields__:
            _flatten(getattr(value, name), out)
    else:
        for item in value:
            _flatten(item, out)


def _inputs(n: int) -> list[dict[str, Any]]:
    """A seeded tick sequence: states, forces, rates, wrenches, setpoints."""
    import numpy as np

    rng = np.random.default_rng(20260101)
    ticks = []
    for _ in range(n):
        state = np.zeros(12)
        state[0:2] = rng.uniform(-0.3, 0.3, 2)
        state[2] = rng.uniform(-0.01, 0.01)
        state[3:5] = rng.uniform(-0.1, 0.1, 2)
        state[5] = rng.uniform(-math.pi, math.pi)
        state[6:12] = rng.normal(0.0, 0.05, 6)
        ticks.append(
            {
                'state': state,
                'f_b': np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.3, 3),
                'omega': tuple(float(v) for v in rng.normal(0.0, 0.2, 3)),
                'wrench': (float(rng.uniform(-1.0, 12.0)),)
                + tuple(float(v) for v in rng.normal(0.0, 0.3, 3)),
                'thrusts': tuple(float(v) for v in rng.uniform(0.0, 3.0, 4)),
                'setpoint': (
                    float(rng.uniform(-0.3, 0.3)),
                    float(rng.uniform(-0.3, 0.3)),
                    float(rng.uniform(-math.pi, math.pi)),
                ),
            }
        )
    return ticks


def make_inputs(path: str) -> None:
    """Write the tick sequence, with the sensor readings derived from it, to ``path``.

    Made once (by the working tree) and read by both sides, so the functions that
    take sensor outputs (``correct_imu``, the estimator) get bit-identical inputs.

    :param path: pickle file to write.
    """
    import pickle

    from quadfloat_ros.model.environment import Environment
    from quadfloat_ros.model.sensors import ImuModel, LidarModel

    config = _config()
    ticks = _inputs(N_INPUTS)
    env = Environment(config.environment)
    exact = LidarModel(
        dataclasses_replace(config.lidar, noise_std_m=0.0, quantum_m=0.0), env, seed=1
    )
    raw_model = ImuModel(config.imu, seed=3)
    for t in ticks:
        s = t['state']
        t['ranges'] = tuple(float(r) for r in exact.sample(s))
        raw = raw_model.sample(s, t['f_b'], t['omega'])
        # What messages.imu_arrays hands the driver: tuples of Python floats.
        t['raw'] = tuple(
            tuple(float(v) for v in a)
            for a in (raw.orientation, raw.angular_velocity, raw.linear_acceleration)
        )
        t['quat'] = t['raw'][0]
        t['achieved'] = t['wrench']
    with open(path, 'wb') as f:
        pickle.dump(ticks, f)


def _config() -> Any:
    """The working tree's configuration, loaded by the side under test's schema.

    Both sides use the same values, so a difference in results is the code's.
    """
    from quadfloat_ros.params import load_config

    return load_config(ROOT / 'config' / 'quadfloat.yaml')


def _cases(config: Any) -> dict[str, Callable[[], Callable[[dict[str, Any]], Any]]]:
    """Per row: a factory of a fresh callable (fresh noise streams and controller state)."""
    from quadfloat_ros.control.estimation import estimate_planar_position
    from quadfloat_ros.model import geometry
    from quadfloat_ros.model.environment import Environment
    from quadfloat_ros.model.sensors import ImuModel, LidarModel, correct_imu

    env = Environment(config.environment)
    lidar, imu, vehicle, ctl_params = config.lidar, config.imu, config.vehicle, config.controller

    def imu_sample() -> Callable[[dict[str, Any]], Any]:
        model = ImuModel(imu, seed=1)
        return lambda t: model.sample(t['state'], t['f_b'], t['omega'])

    def lidar_sample() -> Callable[[dict[str, Any]], Any]:
        model = LidarModel(lidar, env, seed=2)
        return lambda t: model.sample(t['state'])

    def estimate() -> Callable[[dict[str, Any]], Any]:
        return lambda t: estimate_planar_position(
            t['ranges'][0],
            t['ranges'][1],
            float(t['state'][3]),
            float(t['state'][4]),
            float(t['state'][5]),
            env,
            lidar,
            prior_xy=(0.0, 0.0),
        )

    def mixer(method: str) -> Callable[[], Callable[[dict[str, Any]], Any]]:
        def make() -> Callable[[dict[str, Any]], Any]:
            from quadfloat_ros.model.mixer import Mixer

            m = Mixer(vehicle, config.mixer.saturation_policy)
            if method == 'allocate':
                return lambda t: m.allocate(t['wrench'])
            return lambda t: m.forward(t['thrusts'])

        return make

    def pose_update() -> Callable[[dict[str, Any]], Any]:
        from quadfloat_ros.control.controllers import PoseController

        ctl = PoseController(ctl_params)
        return lambda t: ctl.update(
            t['setpoint'],
            (float(t['state'][0]), float(t['state'][1]), float(t['state'][5])),
            0.01,
            t['achieved'],
        )

    def control_step() -> Callable[[dict[str, Any]], Any]:
        # One controller answer: a LiDAR position and a setpoint lookup each tick.
        from quadfloat_ros.control.controllers import ControlLoop

        loop = ControlLoop(ctl_params)
        loop.add_setpoint(0, (0.1, 0.2, 0.3))
        tick = [0]

        def step(t: dict[str, Any]) -> Any:
            tick[0] += 10_000_000
            loop.add_pose(tick[0], float(t['state'][0]), float(t['state'][1]))
            return loop.step(tick[0], float(t['state'][5]), t['achieved'])

        return step

    def plant_tick() -> Callable[[dict[str, Any]], Any]:
        # One plant tick (10 RK4 steps at the default rates) with a new command each.
        from quadfloat_ros.model.dynamics import PlantModel
        from quadfloat_ros.model.mixer import Mixer
        from quadfloat_ros.sim.simulator import Simulator

        p = config.plant
        model = PlantModel(vehicle, config.environment)
        sim = Simulator(
            model,
            Mixer(vehicle),
            model.initial_state(),
            control_rate_hz=p.control_rate_hz,
            physics_rate_hz=p.physics_rate_hz,
            command_timeout_s=p.command_timeout_s,
        )

        def tick(t: dict[str, Any]) -> Any:
            sim.command(t['thrusts'], sim.t_ns)
            sim.advance()
            return sim.state

        return tick

    wrench0 = (vehicle.mass_kg * vehicle.gravity_m_s2, 0.0, 0.0, 0.0)

    def plant(method: str) -> Callable[[], Callable[[dict[str, Any]], Any]]:
        def make() -> Callable[[dict[str, Any]], Any]:
            from quadfloat_ros.model.dynamics import PlantModel

            model = PlantModel(vehicle)
            if method == 'specific_force_body':
                return lambda t: model.specific_force_body(t['state'], wrench0)
            return lambda t: model.body_rates(t['state'])

        return make

    return {
        'imu_sample': imu_sample,
        'correct_imu': lambda: lambda t: correct_imu(t['raw'], imu),
        'lidar_sample': lidar_sample,
        'estimate': estimate,
        'allocate': mixer('allocate'),
        'forward': mixer('forward'),
        'specific_force': plant('specific_force_body'),
        'body_rates': plant('body_rates'),
        'pose_update': pose_update,
        'control_step': control_step,
        'plant_tick': plant_tick,
        'rotation_matrix': lambda: (
            lambda t: geometry.rotation_matrix(*(float(v) for v in t['state'][3:6]))
        ),
        'quat_from_euler': lambda: (
            lambda t: geometry.quaternion_from_euler(*(float(v) for v in t['state'][3:6]))
        ),
        'euler_from_quat': lambda: lambda t: geometry.euler_from_quaternion(t['quat']),
    }


def dataclasses_replace(obj: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` (imported lazily, like everything the worker uses)."""
    import dataclasses

    return dataclasses.replace(obj, **changes)


def worker(repeats: int, inputs: str) -> dict[str, Any]:
    """Time every case and record its outputs; return {key: {'us': .., 'out': [..]}}.

    :param repeats: passes over the inputs per function.
    :param inputs: pickle written by :func:`make_inputs`.
    """
    import pickle

    import quadfloat_ros

    with open(inputs, 'rb') as f:
        ticks = pickle.load(f)
    result: dict[str, Any] = {'_package': quadfloat_ros.__file__}
    for key, make in _cases(_config()).items():
        try:
            fn = make()
        except ImportError as exc:  # a module the baseline does not have yet
            result[key] = {'error': str(exc)}
            continue
        out: list[Any] = []
        for t in ticks:
            _flatten(fn(t), out)
        fn = make()
        times = []
        clock = time.perf_counter
        for _ in range(repeats):
            # Short batches: on a shared machine a preempted batch is an outlier the
            # median discards, instead of a slice of every long loop.
            for i in range(0, len(ticks), BATCH):
                batch = ticks[i : i + BATCH]
                start = clock()
                for t in batch:
                    fn(t)
                times.append((clock() - start) / len(batch))
        result[key] = {
            'us': 1e6 * statistics.median(times),
            'us_min': 1e6 * min(times),
            'out': out,
        }
    return result


# --------------------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------------------


def _extract(rev: str, into: Path) -> Path:
    """Write ``quadfloat_ros`` at git revision ``rev`` under ``into``; return ``into``."""
    data = subprocess.run(
        ['git', 'archive', rev, 'quadfloat_ros'], cwd=ROOT, check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(into, filter='data')
    return into


def _python(tree: Path, statement: str, *args: str) -> str:
    """Run ``statement`` in a fresh interpreter that imports ``quadfloat_ros`` from ``tree``."""
    code = f'import sys; sys.path[0:0] = sys.argv[1:3]; import bench_core; {statement}'
    proc = subprocess.run(
        [sys.executable, '-c', code, str(tree), str(Path(__file__).resolve().parent), *args],
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    return proc.stdout


def _run(tree: Path, repeats: int, inputs: Path) -> dict[str, Any]:
    out = _python(
        tree,
        'import json; print(json.dumps(bench_core.worker(int(sys.argv[3]), sys.argv[4])))',
        str(repeats),
        str(inputs),
    )
    result: dict[str, Any] = json.loads(out)
    # An installed quadfloat_ros must not shadow the tree under test.
    if not Path(result['_package']).resolve().is_relative_to(Path(tree).resolve()):
        raise RuntimeError(f'{tree}: imported {result["_package"]} instead')
    return result


def _max_diff(a: Sequence[Any], b: Sequence[Any]) -> tuple[float, bool, int]:
    """Compare two output lists.

    :return: largest |a - b| over the finite numbers, whether every flag, string,
        infinity and NaN agrees, and how many items are not bit-identical (``repr``
        tells -0.0 from 0.0).
    """
    if len(a) != len(b):
        return math.inf, False, max(len(a), len(b))
    worst, same, differ = 0.0, True, 0
    for x, y in zip(a, b):
        differ += repr(x) != repr(y)
        if isinstance(x, float) and isinstance(y, float):
            if math.isfinite(x) and math.isfinite(y):
                worst = max(worst, abs(x - y))
            elif not (x == y or (math.isnan(x) and math.isnan(y))):
                same = False
        elif x != y:
            same = False
    return worst, same, differ


def block_draws_match(
    seeds: Sequence[int] = tuple(range(8)), calls: Sequence[int] = (1, 2, 63, 64, 65, 1000)
) -> bool:
    """Whether ``standard_normal(n * k)`` is ``k`` successive ``standard_normal(n)``.

    What lets the sensor models draw their normals in blocks: checked for the IMU's
    and the LiDAR's draws per call (9 and 2), their seeding (``SeedSequence`` with a
    spawn key), and the generator's state after both ways of drawing.
    """
    import numpy as np

    for n, stream in ((9, 1), (2, 2)):
        for seed in seeds:
            for k in calls:

                def fresh(seed: Any = seed, stream: Any = stream) -> Any:
                    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream,)))

                block, single = fresh(), fresh()
                drawn = block.standard_normal(n * k)
                one_by_one = np.concatenate([single.standard_normal(n) for _ in range(k)])
                if (
                    drawn.tobytes() != one_by_one.tobytes()
                    or block.bit_generator.state != single.bit_generator.state
                ):
                    return False
    return True


def main(argv: Sequence[str] = ()) -> int:
    """Measure, compare and print the table.

    :param argv: command-line arguments.
    :return: 0, or 1 if a baseline was given and some result differs.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--baseline', help='git revision or directory to compare with')
    parser.add_argument('--rounds', type=int, default=5)
    parser.add_argument('--repeats', type=int, default=5, help='passes over the inputs per round')
    parser.add_argument(
        '--stat',
        choices=('median', 'min'),
        default='median',
        help='per round: the median batch (default) or the fastest one '
        '(less sensitive to a loaded machine)',
    )
    args = parser.parse_args(list(argv))
    with tempfile.TemporaryDirectory() as tmp:
        sides = {'after': ROOT}
        if args.baseline:
            base = Path(args.baseline)
            sides['before'] = (
                base if (base / 'quadfloat_ros').is_dir() else _extract(args.baseline, Path(tmp))
            )
        inputs = Path(tmp) / 'inputs.pickle'
        _python(ROOT, 'bench_core.make_inputs(sys.argv[3])', str(inputs))
        runs: dict[str, list[dict[str, Any]]] = {name: [] for name in sides}
        for _ in range(args.rounds):
            for name in sorted(sides, reverse=True):  # 'before' first in each round
                runs[name].append(_run(sides[name], args.repeats, inputs))

    field = 'us' if args.stat == 'median' else 'us_min'

    def cell(name: str, key: str) -> float:
        values = [r[key][field] for r in runs.get(name, []) if field in r.get(key, {})]
        return statistics.median(values) if values else math.nan

    lines = []
    if args.baseline:
        lines += [
            f'| function | before (us, {args.stat}) | after (us, {args.stat}) | speed-up '
            '| same results (max abs diff; outputs not bit-identical) |',
            '|---|---:|---:|---:|---|',
        ]
    else:
        lines += [f'| function | us per call ({args.stat}) |', '|---|---:|']
    all_same = True
    for key, label in ROWS:
        after = cell('after', key)
        if not args.baseline:
            lines.append(f'| {label} | {after:.1f} |')
            continue
        before = cell('before', key)
        a_out = runs['after'][0][key].get('out')
        b_out = runs['before'][0][key].get('out')
        if a_out is None or b_out is None:
            verdict = 'n/a (missing on one side)'
        else:
            worst, same, differ = _max_diff(b_out, a_out)
            ok = same and worst <= TOLERANCE
            all_same &= ok
            verdict = f'{"yes" if ok else "NO"} ({worst:.1e}; {differ} of {len(a_out)})'
        speed = before / after if math.isfinite(before) and math.isfinite(after) else math.nan
        lines.append(f'| {label} | {before:.1f} | {after:.1f} | {speed:.1f}x | {verdict} |')
    blocks = block_draws_match()
    lines += [
        '',
        'Generator.standard_normal(n * k) equals k successive standard_normal(n) '
        f'(n = 9, 2; k up to 1000; 8 seeds; same final state): {"yes" if blocks else "NO"}',
    ]
    print('\n'.join(lines))
    return 0 if all_same and blocks else 1


if __name__ == '__main__':
    raise SystemExit(main(sys.argv[1:]))
