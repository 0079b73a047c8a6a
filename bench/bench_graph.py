# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Speed of the node graph against the bare rclpy floor, optionally A/B against a revision.

Run: ``.venv/bin/python bench/bench_graph.py [--sim-s 30] [--realtime-s 20] [--repeats 3]
[--baseline REV] [--baseline-python PYTHON]``.  Prints markdown tables: medians of the
repeats, every variant run side by side (interleaved) in one invocation, on a ROS domain
of its own.

Every graph measurement is one run of a side's own command line, ``quadfloat sim
--scenario y-step --duration S [--single-process | --mode realtime] --stats FILE``
(the ``quadfloat`` entry point named in that side's ``setup.py``), so any two revisions
compare whatever their module layout:

- Lockstep real-time factor at 100 Hz control: sim seconds per wall second from the
  plant's first answered sample to the scenario's end (start-up excluded), with each
  node in its own process and with all nodes in one process.  The graph's cost per
  tick is the control period over that factor; in one process the plant also reports
  the process's CPU time per tick (every thread), which a loaded machine disturbs less
  than the wall clock.
- Real time (a process per node): latency from the plant's publication of a sample to
  its receipt of the command answering it (median, p99), deadline misses; and the CPU
  share of each node process (user + system time over wall time; 100 % = one core),
  read from ``/proc`` in the first repeat.
- The floor, in this tree's interpreter: a bare 4-hop rclpy chain in one process on the
  EventsExecutor (Imu -> Imu -> WrenchStamped -> JointState and back to the source,
  which sends the next Imu on receipt), with the graph's lockstep QoS and no work in
  the callbacks: once with rclpy's messages (each hop deserialises its input and
  publishes a reused message), once with ``raw=True`` subscriptions publishing CDR bytes
  (each hop copies the stamp into a CDR template), and that raw chain again with each
  hop in a process of its own (the floor of the graph with a process per node).

Every run's outcome is checked, not only its exit code: the stats file is complete
(every tick of the duration counted and answered) and the vehicle moved (y at the end
at least :data:`MOVED_FRACTION` of the step).  A run that fails the check is reported
and left out of the medians.

``--config`` / ``--baseline-config`` give a side's ``quadfloat sim --config`` (the same
tree against itself with one setting changed: ``--baseline HEAD --baseline-config F``).
``--baseline REV`` checks out git revision REV (``git worktree add --detach`` into a
temporary directory, removed at the end), or takes a directory holding a checkout, and
runs the same measurements with its command line (``PYTHONPATH`` = the checkout, this
virtualenv's packages unless ``--baseline-python`` names another interpreter),
interleaved with this tree's, and prints both with their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
CONTROL_PERIOD_US = 10_000.0  # 100 Hz, the configuration's plant.control_rate_hz
CHAIN_TICKS = 3000
CHAIN_WARMUP = 200
#: y-step size [m] (config scenario.y_step_size_m) and the share of it a run must reach.
Y_STEP_M = 0.1
MOVED_FRACTION = 0.2
#: y at the end of a y step of this many sim seconds must be past MOVED_FRACTION.
MOVED_AFTER_S = 15.0


# ------------------------------------------------------------------------------ floor
# Run in a child interpreter of this tree.


CHAIN_HOPS = ('chain_imu', 'chain_control', 'chain_mix')


def _chain(raw: bool, names):
    """rclpy up and the named nodes of the bare chain (``chain_source`` and the hops)."""
    from geometry_msgs.msg import WrenchStamped
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from rclpy.task import Future
    from sensor_msgs.msg import Imu, JointState

    # The graph's lockstep QoS on every edge (quadfloat_ros.ros.qos.PUBLISHER, LOCKSTEP_SUB).
    qos = QoSProfile(
        depth=100,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    rclpy.init(args=[])
    imu_raw, imu_data, wrench, cmd = Imu(), Imu(), WrenchStamped(), JointState()
    imu_raw.header.frame_id, imu_data.header.frame_id = 'imu_link', 'base_link'
    imu_raw.orientation.w = imu_data.orientation.w = 1.0
    imu_raw.linear_acceleration.z = imu_data.linear_acceleration.z = 9.81
    wrench.header.frame_id = 'base_link'
    wrench.wrench.force.z = 2.0
    cmd.name = ['motor_1', 'motor_2', 'motor_3', 'motor_4']
    cmd.effort = [0.5] * 4

    class Hop(Node):
        def __init__(self, name, in_type, in_topic, out_type, out_topic, out_msg) -> None:
            super().__init__(name)
            self.out = out_msg
            self.template = bytearray(serialize_message(out_msg))
            self.pub = self.create_publisher(out_type, out_topic, qos)
            self.create_subscription(
                in_type, in_topic, self.on_raw if raw else self.on_msg, qos, raw=raw
            )

        def on_msg(self, msg) -> None:
            self.out.header.stamp = msg.header.stamp
            self.pub.publish(self.out)

        def on_raw(self, data: bytes) -> None:
            # The stamp (sec, nanosec) follows the 4-byte CDR encapsulation header.
            self.template[4:12] = data[4:12]
            self.pub.publish(bytes(self.template))

    class Source(Node):
        def __init__(self) -> None:
            super().__init__('chain_source')
            self.pub = self.create_publisher(Imu, 'chain/imu_raw', qos)
            self.create_subscription(JointState, 'chain/cmd', self.on_cmd, qos, raw=raw)
            self.k = 0
            self.ticks = CHAIN_TICKS
            self.done: Future = Future()
            self.t0 = self.c0 = 0.0

        def send(self) -> None:
            imu_raw.header.stamp.sec, imu_raw.header.stamp.nanosec = divmod(
                self.k * 10_000_000, 1_000_000_000
            )
            self.pub.publish(imu_raw)

        def on_cmd(self, _msg) -> None:
            self.k += 1
            if self.k == CHAIN_WARMUP:
                self.t0, self.c0 = time.perf_counter(), time.process_time()
            if self.k == CHAIN_WARMUP + self.ticks:
                self.done.set_result(
                    (time.perf_counter() - self.t0, time.process_time() - self.c0)
                )
                return
            self.send()

    make = {
        'chain_source': Source,
        'chain_imu': lambda: Hop(
            'chain_imu', Imu, 'chain/imu_raw', Imu, 'chain/imu_data', imu_data
        ),
        'chain_control': lambda: Hop(
            'chain_control', Imu, 'chain/imu_data', WrenchStamped, 'chain/wrench', wrench
        ),
        'chain_mix': lambda: Hop(
            'chain_mix', WrenchStamped, 'chain/wrench', JointState, 'chain/cmd', cmd
        ),
    }
    return [make[name]() for name in names]


def work_chain_hop(raw: bool, name: str) -> dict[str, Any]:
    """One hop of the bare chain in this process, until SIGTERM."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.task import Future

    nodes = _chain(raw, [name])
    executor = EventsExecutor()
    executor.add_node(nodes[0])
    never: Future = Future()
    try:
        while rclpy.ok():
            executor.spin_until_future_complete(never, timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException, RuntimeError):
        pass
    return {}


def work_chain(raw: bool, processes: bool = False) -> dict[str, Any]:
    """The bare 4-hop chain (in this process, or with each hop in a process of its own);
    wall and CPU microseconds per tick (CPU: this process's)."""
    import rclpy
    from rclpy.experimental.events_executor import EventsExecutor

    hops = []
    if processes:
        code = (
            f'import sys; sys.path[0:0] = [{str(Path(__file__).resolve().parent)!r}]; '
            f'import bench_graph; bench_graph.work_chain_hop({raw}, sys.argv[1])'
        )
        hops = [subprocess.Popen([sys.executable, '-c', code, name]) for name in CHAIN_HOPS]
    nodes = _chain(raw, ['chain_source'] + ([] if processes else list(CHAIN_HOPS)))
    source = nodes[0]
    executor = EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        # Transient local: the first sample reaches the chain even before it matched.
        source.send()
        deadline = time.monotonic() + 300.0
        while not source.done.done() and time.monotonic() < deadline:
            executor.spin_until_future_complete(source.done, timeout_sec=0.5)
        if not source.done.done():
            raise RuntimeError(f'bare chain stuck at tick {source.k}')
        wall, cpu = source.done.result()
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        for hop in hops:
            hop.terminate()
        for hop in hops:
            try:
                hop.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                hop.kill()
                hop.wait()
    return {'wall_us': 1e6 * wall / source.ticks, 'cpu_us': 1e6 * cpu / source.ticks}


# ------------------------------------------------------------------------------ sides
class Side:
    """One revision under test: its checkout, the interpreter and its ``quadfloat`` argv."""

    def __init__(self, name: str, tree: Path, python: str, config: Path | None = None) -> None:
        self.name = name
        #: ``quadfloat sim --config`` of this side (None: its default file).
        self.config = config.resolve() if config is not None else None
        self.tree = tree.resolve()
        self.python = python
        setup = (self.tree / 'setup.py').read_text()
        found = re.search(r"['\"]quadfloat\s*=\s*([\w.]+):(\w+)['\"]", setup)
        if found is None:
            raise SystemExit(f'{tree}: setup.py names no quadfloat entry point')
        module, func = found.groups()
        self.argv = [python, '-c', f'import sys; from {module} import {func}; sys.exit({func}())']

    def env(self, env: dict[str, str]) -> dict[str, str]:
        """``env`` with this side's checkout first on the import path."""
        rest = [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
        return dict(env, PYTHONPATH=os.pathsep.join([str(self.tree), *rest]))

    def check_import(self, env: dict[str, str]) -> None:
        """The package this side's interpreter imports must be its checkout's (an
        installed or editable quadfloat_ros must not shadow it)."""
        out = subprocess.run(
            [self.python, '-c', 'import quadfloat_ros; print(quadfloat_ros.__file__)'],
            env=self.env(env),
            cwd=self.tree,
            capture_output=True,
            text=True,
            check=False,
        )
        where = Path(out.stdout.strip() or '.').resolve()
        if out.returncode != 0 or not where.is_relative_to(self.tree):
            raise SystemExit(
                f'{self.name} ({self.tree}): imports {where} instead of its checkout'
                f'{out.stderr[-2000:]}'
            )


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f'/proc/{pid}/task').glob('*'):
        try:
            out += [int(c) for c in (task / 'children').read_text().split()]
        except OSError:
            pass
    return out


def _node_pids(pid: int) -> dict[str, int]:
    """The node processes under ``pid``: ``python -m quadfloat_ros.nodes.NAME``."""
    found: dict[str, int] = {}
    todo = _children(pid)
    while todo:
        child = todo.pop()
        try:
            argv = Path(f'/proc/{child}/cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        for arg in argv:
            if arg.startswith(b'quadfloat_ros.nodes.'):
                found[arg.decode().rsplit('.', 1)[1]] = child
        todo += _children(child)
    return found


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def check_run(stats: dict[str, Any], duration_s: float) -> str | None:
    """What is wrong with a run's stats (None: complete, and the vehicle moved)."""
    ticks = int(round(duration_s * 1e9 / (CONTROL_PERIOD_US * 1e3)))
    if abs(stats.get('sim_time_s', 0.0) - duration_s) > 1e-6:
        return f'stopped at {stats.get("sim_time_s")} s of {duration_s} s'
    if stats.get('ticks') != ticks:
        return f'{stats.get("ticks")} ticks of {ticks}'
    if stats.get('latency_samples', 0) < ticks - 1 and stats.get('mode') == 'lockstep':
        return f'{stats.get("latency_samples")} answered samples of {ticks}'
    y = stats['final_state'][1]
    if duration_s >= MOVED_AFTER_S and y < MOVED_FRACTION * Y_STEP_M:
        return f'the vehicle did not move: y = {y:.4f} m at the end of the y step'
    return None


def run_sim(
    side: Side, env: dict[str, str], how: str, duration_s: float, measure_cpu: bool = False
) -> dict[str, Any]:
    """One ``quadfloat sim`` y step of ``side``: ``how`` is ``one`` (lockstep, one
    process), ``proc`` (lockstep, a process per node) or ``rt`` (real time, a process
    per node).  Returns the plant's stats (``_error`` set when the run failed its
    check) and, with ``measure_cpu``, the CPU share of each node."""
    flags = {'one': ['--single-process'], 'proc': [], 'rt': ['--mode', 'realtime']}[how]
    with tempfile.TemporaryDirectory() as tmp:
        stats_path = Path(tmp) / 'stats.json'
        argv = side.argv + [
            'sim',
            '--scenario',
            'y-step',
            '--duration',
            f'{duration_s:g}',
            *flags,
            *(['--config', str(side.config)] if side.config is not None else []),
            '--stats',
            str(stats_path),
        ]
        log = Path(tmp) / 'log.txt'
        with log.open('w') as out:
            proc = subprocess.Popen(
                argv, env=side.env(env), cwd=side.tree, stdout=out, stderr=subprocess.STDOUT
            )
            cpu: dict[str, float] = {}
            if measure_cpu:
                time.sleep(3.0)  # past start-up (imports, discovery): the steady state
                pids = _node_pids(proc.pid)
                t0 = time.monotonic()
                c0 = {n: _cpu_s(p) for n, p in pids.items()}
                time.sleep(max(1.0, duration_s - 6.0))
                c1 = {n: _cpu_s(p) for n, p in pids.items()}
                wall = time.monotonic() - t0
                cpu = {n: 100.0 * (c1[n] - c0[n]) / wall for n in c0}
            try:
                code = proc.wait(timeout=900)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
        if code != 0 or not stats_path.is_file():
            tail = log.read_text()[-2000:]
            return {'_error': f'exit {code}, no stats' if code else 'no stats', '_log': tail}
        stats: dict[str, Any] = json.loads(stats_path.read_text())
        error = check_run(stats, duration_s)
        if error is not None:
            stats['_error'] = error
            stats['_log'] = log.read_text()[-2000:]
        stats['_cpu'] = cpu
        return stats


def _chain_child(env: dict[str, str], raw: bool, processes: bool) -> dict[str, Any]:
    """The bare chain in a fresh interpreter of this tree."""
    code = (
        f'import json, sys; sys.path[0:0] = [{str(Path(__file__).resolve().parent)!r}]; '
        f'import bench_graph; print(json.dumps(bench_graph.work_chain({raw}, {processes})))'
    )
    out = subprocess.run(
        [sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=900
    )
    if out.returncode != 0:
        raise RuntimeError(f'bare chain failed:\n{out.stderr[-3000:]}')
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def _med(values: list[float]) -> float:
    return statistics.median(values) if values else float('nan')


def _rtf(stats: dict[str, Any]) -> float:
    return float(stats['sim_time_s'] / stats['wall_time_s'])


def _worktree(rev: str, into: Path) -> Path:
    """A detached checkout of ``rev`` at ``into`` (``git worktree add``)."""
    subprocess.run(
        ['git', 'worktree', 'add', '--detach', '--quiet', str(into), rev],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
    return into


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or '').splitlines()[0])
    parser.add_argument('--sim-s', type=float, default=30.0, help='sim seconds per run')
    parser.add_argument(
        '--realtime-s', type=float, default=20.0, help='seconds of each real-time run'
    )
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument(
        '--baseline', help='git revision, or directory of a checkout, to compare with'
    )
    parser.add_argument(
        '--baseline-python',
        default=sys.executable,
        help="the baseline's interpreter (default: this one; its packages must import)",
    )
    parser.add_argument(
        '--config', type=Path, help="this tree's configuration file (default: its own)"
    )
    parser.add_argument(
        '--baseline-config',
        type=Path,
        help="the baseline's configuration file (e.g. this tree with another setting)",
    )
    parser.add_argument(
        '--only',
        default='one,proc,rt',
        help='comma-separated measurements: one, proc, rt (default: all three)',
    )
    args = parser.parse_args(argv)
    kinds = [k for k in ('one', 'proc', 'rt') if k in args.only.split(',')]
    sys.path.insert(0, str(ROOT))
    from quadfloat_ros.ros.domains import claim_domain

    domain, _lock = claim_domain()
    log_dir = tempfile.mkdtemp(prefix='bench_graph_logs_')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=log_dir)
    env.pop('PYTHONPATH', None)
    tmp = tempfile.TemporaryDirectory(prefix='bench_graph_')
    worktree: Path | None = None
    sides = [Side('after', ROOT, sys.executable, args.config)]
    try:
        if args.baseline:
            base = Path(args.baseline)
            if not (base / 'setup.py').is_file():
                worktree = base = _worktree(args.baseline, Path(tmp.name) / 'baseline')
            sides.insert(0, Side('before', base, args.baseline_python, args.baseline_config))
        for side in sides:
            side.check_import(env)
        return _measure(args, kinds, sides, env)
    finally:
        if worktree is not None:
            subprocess.run(
                ['git', 'worktree', 'remove', '--force', str(worktree)],
                cwd=ROOT,
                check=False,
                capture_output=True,
            )
        tmp.cleanup()


def _measure(
    args: argparse.Namespace, kinds: list[str], sides: list[Side], env: dict[str, str]
) -> int:
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {
        s.name: {k: [] for k in kinds} for s in sides
    }
    cpu: dict[str, dict[str, float]] = {s.name: {} for s in sides}
    failures: list[str] = []
    chain: dict[str, list[dict[str, float]]] = {'msg': [], 'raw': [], 'raw_proc': []}
    load = [os.getloadavg()[0]]
    for k in range(args.repeats):
        for side in sides:
            for kind in kinds:
                seconds = args.realtime_s if kind == 'rt' else args.sim_s
                stats = run_sim(side, env, kind, seconds, measure_cpu=kind == 'rt' and k == 0)
                if '_error' in stats:
                    failures.append(f'{side.name}, {kind}, repeat {k + 1}: {stats["_error"]}')
                    print(f'FAILED {failures[-1]}\n{stats.get("_log", "")}', file=sys.stderr)
                    continue
                runs[side.name][kind].append(stats)
                if stats['_cpu']:
                    cpu[side.name] = stats['_cpu']
        for kind in chain:
            chain[kind].append(_chain_child(env, kind != 'msg', kind == 'raw_proc'))
        load.append(os.getloadavg()[0])
    _report(args, kinds, sides, runs, cpu, chain, load, failures)
    return 1 if failures else 0


def _report(args, kinds, sides, runs, cpu, chain, load, failures) -> None:
    floor_us = _med([c['wall_us'] for c in chain['msg']])
    floor_cpu_us = _med([c['cpu_us'] for c in chain['msg']])
    raw_us = _med([c['wall_us'] for c in chain['raw']])
    raw_cpu_us = _med([c['cpu_us'] for c in chain['raw']])
    raw_proc_us = _med([c['wall_us'] for c in chain['raw_proc']])
    nan = float('nan')
    figures: dict[str, dict[str, float]] = {}
    for side in sides:
        r = {k: runs[side.name].get(k, []) for k in ('one', 'proc', 'rt')}
        figures[side.name] = {
            'one': _med([_rtf(s) for s in r['one']]),
            'one_tick_us': _med([1e6 * s['wall_time_s'] / s['ticks'] for s in r['one']]),
            'one_cpu_us': _med([1e6 * s['cpu_time_s'] / s['ticks'] for s in r['one']]),
            'proc': _med([_rtf(s) for s in r['proc']]),
            'proc_tick_us': _med([1e6 * s['wall_time_s'] / s['ticks'] for s in r['proc']]),
            'rt_median_ms': _med([1e3 * s['latency_median_s'] for s in r['rt']]),
            'rt_p99_ms': _med([1e3 * s['latency_p99_s'] for s in r['rt']]),
            'misses': sum(s['deadline_misses'] for s in r['rt']) if r['rt'] else nan,
            'rt_ticks': sum(s['ticks'] for s in r['rt']) if r['rt'] else nan,
        }
    print(
        f'Node graph, 100 Hz control, y step (`quadfloat sim` of each side): {args.sim_s:g} s '
        f'sim per lockstep run, {args.realtime_s:g} s per real-time run; medians of '
        f'{args.repeats} interleaved repeats; load average {min(load):.1f}-{max(load):.1f}.\n'
    )
    names = [s.name for s in sides]
    ab = len(names) == 2
    head = ' | '.join(names) + (' | after / before' if ab else '')
    print(f'| measure | {head} | target |')
    print('|---|' + '---|' * (len(names) + (1 if ab else 0)) + '---|')

    def row(label: str, key: str, fmt: str, target: str, higher_better: bool = True) -> None:
        cells = [fmt.format(figures[s][key]) for s in names]
        if ab:
            a, b = figures['after'][key], figures['before'][key]
            cells.append(f'{(a / b if higher_better else b / a):.2f}x')
        print(f'| {label} | {" | ".join(cells)} | {target} |')

    if 'one' in kinds:
        row('lockstep real-time factor, all nodes in one process', 'one', '{:.1f}x', '>= 30x')
    if 'proc' in kinds:
        row('lockstep real-time factor, a process per node', 'proc', '{:.1f}x', '>= 10x')
    if 'rt' in kinds:
        row('real time: sample -> command, median', 'rt_median_ms', '{:.2f} ms', '<= 1 ms', False)
        row('real time: sample -> command, p99', 'rt_p99_ms', '{:.2f} ms', '<= 3 ms', False)
        misses = [f'{figures[s]["misses"]:.0f} / {figures[s]["rt_ticks"]:.0f}' for s in names]
        print(
            f'| real time: deadline misses / ticks | {" | ".join(misses)} |'
            f'{" |" if ab else ""} 0 |'
        )
    print(
        "\nCost per tick against the floor (wall; CPU = the process's CPU time, every thread):\n"
    )
    print('| per tick | wall | CPU | / floor (wall) |')
    print('|---|---|---|---|')
    print(
        f'| floor: bare 4-hop chain, one process, rclpy messages | {floor_us:.0f} us | '
        f'{floor_cpu_us:.0f} us | 1.00 |'
    )
    print(
        f'| bare 4-hop chain, one process, raw CDR bytes | {raw_us:.0f} us | '
        f'{raw_cpu_us:.0f} us | {raw_us / floor_us:.2f} |'
    )
    print(
        f'| bare 4-hop chain, raw CDR bytes, a process per hop | {raw_proc_us:.0f} us | | '
        f'{raw_proc_us / floor_us:.2f} |'
    )
    for name in names:
        f = figures[name]
        label = f' ({name})' if ab else ''
        if 'one' in kinds:
            print(
                f'| graph, one process{label} | {f["one_tick_us"]:.0f} us | '
                f'{f["one_cpu_us"]:.0f} us | {f["one_tick_us"] / floor_us:.2f} |'
            )
        if 'proc' in kinds:
            print(
                f'| graph, a process per node{label} | {f["proc_tick_us"]:.0f} us | | '
                f'{f["proc_tick_us"] / floor_us:.2f} |'
            )
    for name in names:
        if not cpu[name]:
            continue
        print(f'\nCPU share per node at 100 Hz, real time ({name}; 100 % = one core):\n')
        print('| node | CPU |')
        print('|---|---|')
        for node, share in sorted(cpu[name].items()):
            print(f'| {node} | {share:.1f} % |')
    print(f'\nFailed runs (left out of the medians): {len(failures) or "none"}')
    for failure in failures:
        print(f'- {failure}')


if __name__ == '__main__':
    sys.exit(main())
