# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Speed of the node graph against the bare rclpy floor, optionally against a baseline.

Run: ``.venv/bin/python bench/bench_graph.py [--sim-s 30] [--realtime-s 20] [--repeats 3]
[--baseline REV]``.  Prints markdown tables: medians of the repeats, every variant run
side by side (interleaved) in one invocation, on a ROS domain of its own.

- Lockstep real-time factor at 100 Hz control (y step): sim seconds per wall second
  from the plant's first answered sample to the scenario's end (start-up excluded),
  with each node in its own process and with all nodes in one process.  The graph's
  cost per tick is the control period over that factor; in one process the plant also
  reports the process's CPU time per tick (every thread), which a loaded machine
  disturbs less than the wall clock.
- The floor: a bare 4-hop rclpy chain in one process on the EventsExecutor (Imu ->
  Imu -> WrenchStamped -> JointState and back to the source, which sends the next Imu
  on receipt), with the graph's lockstep QoS and no work in the callbacks: once with
  rclpy's messages (each hop deserialises its input and publishes a reused message),
  once with ``raw=True`` subscriptions publishing CDR bytes (each hop copies the stamp
  into a CDR template), and that raw chain again with each hop in a process of its own
  (the floor of the graph with a process per node).
- Real time: latency from the plant's publication of a sample to its receipt of the
  command answering it (median, p99), every node in its own process; deadline misses.
- CPU share of each node process at 100 Hz in real time (user + system time over wall
  time; 100 % = one core).

``--baseline REV`` runs the same graph measurements on the ``quadfloat_ros`` and
``config`` of git revision REV (extracted with ``git archive``), or of a directory
holding them, interleaved with this tree's, and prints both with their ratio (the
baseline must have ``quadfloat_ros/graph/description.py``).  Each measurement runs in a
fresh interpreter that imports the side's package (``PYTHONPATH``), node processes included.
"""

from __future__ import annotations

import argparse
from io import BytesIO
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
CONTROL_PERIOD_US = 10_000.0  # 100 Hz, the configuration's plant.control_rate_hz
CHAIN_TICKS = 3000
CHAIN_WARMUP = 200


# ------------------------------------------------------------------------------ workers
# Run in a child interpreter whose sys.path starts with the side's tree.


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def _graph(mode: str, sim_s: float, stats: Path):
    """The nodes ``quadfloat sim --scenario y-step`` starts, and its parameters file."""
    from quadfloat_ros.graph.description import GraphOptions, describe_graph

    graph = describe_graph(
        GraphOptions(scenario='y-step', duration_s=sim_s, mode=mode, stats=stats)
    )
    return graph.nodes, graph.params_file


def work_processes(mode: str, sim_s: float, measure_cpu: bool) -> dict[str, Any]:
    """One graph run with a process per node: the plant's stats and CPU per node."""
    from quadfloat_ros.graph.launcher import Supervisor, node_command, ros_args

    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / 'stats.json'
        nodes, params_file = _graph(mode, sim_s, stats)
        sup = Supervisor(log=lambda *_: None)
        for node in nodes:
            sup.start(
                node.name, node_command(node.name) + ros_args(params_file, '', node.overrides)
            )
        cpu = {}
        if measure_cpu:
            time.sleep(3.0)  # past start-up (imports, discovery): measure the steady state
            t0 = time.monotonic()
            c0 = {n: _cpu_s(p) for n, p in sup.pids.items()}
            time.sleep(max(1.0, sim_s - 6.0))
            c1 = {n: _cpu_s(p) for n, p in sup.pids.items()}
            wall = time.monotonic() - t0
            cpu = {n: 100.0 * (c1[n] - c0[n]) / wall for n in c0}
        code = sup.wait('scenario', timeout_s=600)
        if code != 0:
            raise RuntimeError(f'graph run failed ({mode}): exit {code}')
        return {'stats': json.loads(stats.read_text()), 'cpu': cpu}


def work_in_process(sim_s: float) -> dict[str, Any]:
    """One lockstep graph run with every node in this process: the plant's stats."""
    from quadfloat_ros.graph.launcher import run_graph_in_process

    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / 'stats.json'
        nodes, params_file = _graph('lockstep', sim_s, stats)
        code = run_graph_in_process(nodes, params_file, '', timeout_s=600, log=lambda *_: None)
        if code != 0:
            raise RuntimeError(f'in-process graph run failed: exit {code}')
        return {'stats': json.loads(stats.read_text())}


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


# ------------------------------------------------------------------------------ driver
def _extract(rev: str, into: Path) -> Path:
    """Write ``quadfloat_ros`` and ``config`` at git revision ``rev`` under ``into``."""
    data = subprocess.run(
        ['git', 'archive', rev, 'quadfloat_ros', 'config'],
        cwd=ROOT,
        check=True,
        capture_output=True,
    ).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(into, filter='data')
    if not (into / 'quadfloat_ros' / 'graph.py').is_file():
        raise SystemExit(f'--baseline {rev}: has no quadfloat_ros/graph/description.py')
    return into


def _child(tree: Path, env: dict[str, str], call: str) -> dict[str, Any]:
    """Run ``bench_graph.<call>`` in a fresh interpreter importing ``tree``'s package."""
    code = (
        f'import json, sys; sys.path[0:0] = [{str(tree)!r}, '
        f'{str(Path(__file__).resolve().parent)!r}]; import bench_graph, quadfloat_ros; '
        f'r = bench_graph.{call}; r["_package"] = quadfloat_ros.__file__; '
        f'print(json.dumps(r))'
    )
    env = dict(
        env,
        PYTHONPATH=os.pathsep.join(
            [str(tree)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
        ),
    )
    out = subprocess.run(
        [sys.executable, '-c', code],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        cwd=tree,
    )
    if out.returncode != 0:
        raise RuntimeError(f'{call} on {tree} failed:\n{out.stderr[-3000:]}')
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    # An installed quadfloat_ros must not shadow the tree under test.
    if not Path(result['_package']).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f'{tree}: imported {result["_package"]} instead')
    return result


def _med(values: list[float]) -> float:
    return statistics.median(values) if values else float('nan')


def _rtf(stats: dict[str, Any]) -> float:
    return stats['sim_time_s'] / stats['wall_time_s']


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sim-s', type=float, default=30.0, help='sim seconds per run')
    parser.add_argument(
        '--realtime-s', type=float, default=20.0, help='seconds of each real-time run'
    )
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument(
        '--baseline',
        help='git revision, or directory holding quadfloat_ros and config, to compare with',
    )
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from quadfloat_ros.ros.domains import claim_domain

    domain, _lock = claim_domain()
    log_dir = tempfile.mkdtemp(prefix='bench_graph_logs_')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=log_dir)
    tmp = tempfile.TemporaryDirectory()
    sides = {'after': ROOT}
    if args.baseline:
        base = Path(args.baseline)
        if not (base / 'quadfloat_ros' / 'graph.py').is_file():
            base = _extract(args.baseline, Path(tmp.name))
        sides = {'before': base, 'after': ROOT}
    runs: dict[str, dict[str, Any]] = {
        side: {'proc': [], 'one': [], 'rt': [], 'cpu': []} for side in sides
    }
    chain: dict[str, list[dict[str, float]]] = {'msg': [], 'raw': [], 'raw_proc': []}
    load = [os.getloadavg()[0]]
    for k in range(args.repeats):
        for side, tree in sides.items():
            r = runs[side]
            r['proc'].append(
                _child(tree, env, f'work_processes("lockstep", {args.sim_s}, False)')['stats']
            )
            r['one'].append(_child(tree, env, f'work_in_process({args.sim_s})')['stats'])
            rt = _child(tree, env, f'work_processes("realtime", {args.realtime_s}, {k == 0})')
            r['rt'].append(rt['stats'])
            if rt['cpu']:
                r['cpu'] = rt['cpu']
        for kind in chain:
            chain[kind].append(
                _child(ROOT, env, f'work_chain({kind != "msg"}, {kind == "raw_proc"})')
            )
        load.append(os.getloadavg()[0])
    tmp.cleanup()

    floor_us = _med([c['wall_us'] for c in chain['msg']])
    floor_cpu_us = _med([c['cpu_us'] for c in chain['msg']])
    raw_us = _med([c['wall_us'] for c in chain['raw']])
    raw_cpu_us = _med([c['cpu_us'] for c in chain['raw']])
    raw_proc_us = _med([c['wall_us'] for c in chain['raw_proc']])
    figures: dict[str, dict[str, float]] = {}
    for side, r in runs.items():
        one_tick = [1e6 * s['wall_time_s'] / s['ticks'] for s in r['one']]
        one_cpu = [1e6 * s['cpu_time_s'] / s['ticks'] for s in r['one'] if 'cpu_time_s' in s]
        figures[side] = {
            'proc': _med([_rtf(s) for s in r['proc']]),
            'one': _med([_rtf(s) for s in r['one']]),
            'one_tick_us': _med(one_tick),
            'one_cpu_us': _med(one_cpu),
            'proc_tick_us': _med([1e6 * s['wall_time_s'] / s['ticks'] for s in r['proc']]),
            'rt_median_ms': _med([1e3 * s['latency_median_s'] for s in r['rt']]),
            'rt_p99_ms': _med([1e3 * s['latency_p99_s'] for s in r['rt']]),
            'misses': sum(s['deadline_misses'] for s in r['rt']),
            'rt_ticks': sum(s['ticks'] for s in r['rt']),
        }
    print(
        f'Node graph, 100 Hz control, y step: {args.sim_s:.0f} s sim per lockstep run, '
        f'{args.realtime_s:.0f} s per real-time run; medians of {args.repeats} '
        f'interleaved repeats; load average {min(load):.1f}-{max(load):.1f}.\n'
    )
    names = list(sides)
    head = ' | '.join(names) + (' | after / before' if args.baseline else '')
    print(f'| measure | {head} | target |')
    print('|---|' + '---|' * (len(names) + (1 if args.baseline else 0)) + '---|')

    def row(label: str, key: str, fmt: str, target: str, higher_better: bool = True) -> None:
        cells = [fmt.format(figures[s][key]) for s in names]
        if args.baseline:
            a, b = figures['after'][key], figures['before'][key]
            cells.append(f'{(a / b if higher_better else b / a):.2f}x')
        print(f'| {label} | {" | ".join(cells)} | {target} |')

    row('lockstep real-time factor, all nodes in one process', 'one', '{:.1f}x', '>= 20x')
    row('lockstep real-time factor, a process per node', 'proc', '{:.1f}x', '>= 10x')
    row(
        'real time: sample -> answering command, median',
        'rt_median_ms',
        '{:.2f} ms',
        '<= 1 ms',
        higher_better=False,
    )
    row(
        'real time: sample -> answering command, p99',
        'rt_p99_ms',
        '{:.2f} ms',
        '<= 3 ms',
        higher_better=False,
    )
    misses = [f'{figures[s]["misses"]} / {figures[s]["rt_ticks"]}' for s in names]
    print(
        f'| real time: deadline misses / ticks | {" | ".join(misses)} |'
        f'{" |" if args.baseline else ""} 0 |'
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
    for side in names:
        f = figures[side]
        label = f' ({side})' if args.baseline else ''
        print(
            f'| graph, one process{label} | {f["one_tick_us"]:.0f} us | '
            f'{f["one_cpu_us"]:.0f} us | {f["one_tick_us"] / floor_us:.2f} |'
        )
        print(
            f'| graph, a process per node{label} | {f["proc_tick_us"]:.0f} us | | '
            f'{f["proc_tick_us"] / floor_us:.2f} |'
        )

    for side in names:
        print(f'\nCPU share per node at 100 Hz, real time ({side}; 100 % = one core):\n')
        print('| node | CPU |')
        print('|---|---|')
        for name, share in runs[side]['cpu'].items():
            print(f'| {name} | {share:.1f} % |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
