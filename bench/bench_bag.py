# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Recorder throughput: the graph's topics at 10x their rates, recorded with no drop?

Run: ``.venv/bin/python bench/bench_bag.py [--duration 10] [--factor 10]
[--storage mcap|sqlite3] [--compression zstd|lz4]``.

A publisher process publishes every topic of the Quad-float graph (same names, types,
QoS and message sizes as the real nodes) at ``factor`` times its normal rate (IMU,
ground truth, commands, /clock at 100 Hz; LiDAR ranges and pose at 33 Hz; the setpoint
sequence once, transient local) under the namespace ``/bench`` for ``duration``
seconds; a recorder process (``python -m quadfloat_ros.nodes.recorder``, default
parameters: every topic of its namespace plus /clock) records them.  Every message
carries a sequence number in its header stamp, so the bag itself says what arrived.
Printed (markdown): per topic the rate, messages sent, recorded and missing, and the
recorder's drop count (gaps in the middleware's sequence numbers); the recorder's
write rate (messages/s, MB/s of CDR) and CPU share (100 % = one core).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadfloat_ros.ros.domains import claim_domain  # noqa: E402

NS = '/bench'
#: (relative topic, normal rate Hz) of the graph; types and QoS come from the recorder's
#: table of graph topics, so the benchmark publishes what the graph publishes.
RATES: dict[str, float] = {
    'imu/raw': 100.0,
    'imu/data': 100.0,
    'sim/ground_truth': 100.0,
    'cmd_wrench': 100.0,
    'mixer/achieved_wrench': 100.0,
    'motors/thrust_cmd': 100.0,
    'lidar/front/range': 33.0,
    'lidar/left/range': 33.0,
    'lidar/pose': 33.0,
}
CLOCK_HZ = 100.0


def _sample(topic: str) -> Any:
    """A message of the topic's type with realistic content (as the nodes send)."""

    from quadfloat_ros.model.geometry import quaternion_from_euler
    from quadfloat_ros.ros import messages

    q = tuple(float(v) for v in quaternion_from_euler(0.01, -0.02, 0.3))
    if topic.startswith('imu/'):
        return messages.imu_msg(
            0,
            'imu_link',
            q,
            (0.01, 0.02, 0.03),
            (0.1, 0.2, 9.8),
            (1e-6,) * 3,
            (1e-6,) * 3,
            (1e-4,) * 3,
        )
    if topic.endswith('/range'):
        return messages.range_msg(0, 'lidar_front', 0.7, 0.44, 0.03, 2.0)
    if topic == 'lidar/pose':
        return messages.planar_pose_msg(0, 0.01, 0.1, q, 1e-6, 1e-6)
    if topic == 'sim/ground_truth':
        return messages.odometry_msg(
            0, [0.01 * k for k in range(12)], (0.1, 0.2, 0.3), (0.0, 0.1, 0.0)
        )
    if topic == 'motors/thrust_cmd':
        return messages.thrust_cmd_msg(0, (0.5, 0.5, 0.5, 0.5))
    return messages.wrench_msg(0, (2.0, 0.01, -0.01, 0.001))


def blast(duration_s: float, factor: float) -> int:
    """Publisher process: every graph topic at ``factor`` x its rate; print the counts."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from quadfloat_ros.ros import messages, qos
    from quadfloat_ros.ros.types import GRAPH_TOPICS, import_message_type

    rclpy.init()
    node = Node('bench_publisher', namespace=NS)
    pubs: list[tuple[str, Any, Any, float]] = []
    for topic, rate in RATES.items():
        msgtype, profile = GRAPH_TOPICS[topic]
        pubs.append(
            (
                topic,
                node.create_publisher(import_message_type(msgtype), topic, profile),
                _sample(topic),
                rate * factor,
            )
        )
    clock_pub = node.create_publisher(Clock, '/clock', qos.CLOCK)
    setpoints: Any = node.create_publisher(
        import_message_type(GRAPH_TOPICS['setpoint'][0]), 'setpoint', GRAPH_TOPICS['setpoint'][1]
    )
    every = [clock_pub] + [p for _, p, _, _ in pubs]
    deadline = time.monotonic() + 30.0
    while min(p.get_subscription_count() for p in every + [setpoints]) < 1:
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'the recorder did not subscribe within 30 s'}))
            return 1
        time.sleep(0.02)
    time.sleep(0.5)  # let every reliable writer finish matching its reader
    for k in range(3):
        setpoints.publish(messages.setpoint_msg(k * 1_000_000_000, 0.0, 0.1 * k, 0.0))
    sent = dict.fromkeys(RATES, 0)
    sent['/clock'] = 0
    periods = [1.0 / r for *_, r in pubs]
    clock_period = 1.0 / (CLOCK_HZ * factor)
    start = time.perf_counter()
    due = [start] * len(pubs)
    clock_due = start
    end = start + duration_s
    clock = messages.clock_msg(0)
    while True:
        now = time.perf_counter()
        if now >= end:
            break
        # Publish everything that is due (bursts catch up if this process was late), so
        # the totals are exactly rate x duration whatever the scheduler did.
        while clock_due <= now:
            n = sent['/clock']
            clock.clock.sec, clock.clock.nanosec = divmod(n, 1_000_000_000)
            clock_pub.publish(clock)
            sent['/clock'] = n + 1
            clock_due += clock_period
        for i, (topic, pub, msg, _) in enumerate(pubs):
            while due[i] <= now:
                n = sent[topic]
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(n, 1_000_000_000)
                pub.publish(msg)
                sent[topic] = n + 1
                due[i] += periods[i]
        time.sleep(max(0.0, min(min(due), clock_due) - time.perf_counter()))
    wall = time.perf_counter() - start
    acked = all(p.wait_for_all_acked(Duration(seconds=10)) for p in every)
    print(json.dumps({'sent': sent, 'setpoints': 3, 'wall_s': wall, 'acked': acked}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _wait(proc: subprocess.Popen, timeout_s: float) -> tuple[int, float]:
    """Wait for a child; return (exit code, its CPU seconds)."""
    deadline = time.monotonic() + timeout_s
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return proc.returncode, usage.ru_utime + usage.ru_stime
        if time.monotonic() > deadline:
            proc.kill()
            timeout_s += 10.0
        time.sleep(0.05)


def run(
    duration_s: float, factor: float, storage: str, compression: str, keep: Any = None
) -> dict[str, Any]:
    """One benchmark run; return the figures (``keep``: leave the bag in this directory)."""
    from quadfloat_ros.bag import open_bag

    domain, lock = claim_domain()
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = str(keep) if keep is not None else tmp_dir
        Path(tmp).mkdir(parents=True, exist_ok=True)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=f'{tmp}/log')
        bag, summary = Path(tmp) / 'bag', Path(tmp) / 'summary.json'
        recorder = subprocess.Popen(
            [
                sys.executable,
                '-m',
                'quadfloat_ros.nodes.recorder',
                '--ros-args',
                '-r',
                f'__ns:={NS}',
                '-p',
                f'output:={bag}',
                '-p',
                f'storage:={storage}',
                '-p',
                f'compression:="{compression}"',
                '-p',
                f'summary_path:={summary}',
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        blaster = subprocess.run(
            [
                sys.executable,
                __file__,
                '--blast',
                '--duration',
                str(duration_s),
                '--factor',
                str(factor),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=duration_s + 120,
        )
        recorder.send_signal(signal.SIGINT)
        code, cpu_s = _wait(recorder, 60.0)
        lock.close()
        lines = [line for line in blaster.stdout.splitlines() if line.startswith('{')]
        if blaster.returncode != 0 or not lines:
            raise SystemExit(
                f'publisher failed: {blaster.stdout[-2000:]} {blaster.stderr[-2000:]}'
            )
        pub = json.loads(lines[-1])
        if code != 0 or not summary.exists():
            err = recorder.stderr.read()[-2000:] if recorder.stderr else ''
            raise SystemExit(f'recorder failed ({code}): {err}')
        rep = json.loads(summary.read_text())
        recorded: dict[str, int] = {}
        with open_bag(bag) as b:
            for name, info in b.topics.items():
                recorded[name] = info.message_count
            size = sum(p.stat().st_size for p in bag.iterdir())
    rows = []
    for topic, n in pub['sent'].items():
        full = topic if topic.startswith('/') else f'{NS}/{topic}'
        rate = (CLOCK_HZ if topic == '/clock' else RATES[topic]) * factor
        rows.append(
            {
                'topic': full,
                'rate_hz': rate,
                'sent': n,
                'recorded': recorded.get(full, 0),
                'missing': n - recorded.get(full, 0),
                'drops_counted': rep['drops'].get(full, 0),
            }
        )
    total_sent = sum(r['sent'] for r in rows) + pub['setpoints']
    total_rec = sum(r['recorded'] for r in rows) + recorded.get(f'{NS}/setpoint', 0)
    return {
        'storage': storage,
        'compression': compression or None,
        'factor': factor,
        'duration_s': duration_s,
        'publish_wall_s': pub['wall_s'],
        'rows': rows,
        'setpoints': (pub['setpoints'], recorded.get(f'{NS}/setpoint', 0)),
        'total_sent': total_sent,
        'total_recorded': total_rec,
        'recorder_drops_counted': rep['total_drops'],
        'offered_rate_msgs_per_s': total_sent / pub['wall_s'],
        'write_rate_msgs_per_s': rep['write_rate_msgs_per_s'],
        'write_rate_mb_per_s': rep['write_rate_mb_per_s'],
        'recorder_wall_s': rep['wall_time_s'],
        'recorder_cpu_s': cpu_s,
        'bag_bytes': size,
    }


def report(r: dict[str, Any]) -> str:
    """Return the figures as markdown."""
    lines = [
        f'Recorder, {r["storage"]}{" + " + r["compression"] if r["compression"] else ""}, '
        f'graph topics at {r["factor"]:g}x their rates for {r["duration_s"]:g} s '
        f'({r["offered_rate_msgs_per_s"]:.0f} msg/s offered):',
        '',
        '| topic | rate Hz | sent | recorded | missing | drops counted |',
        '|---|---:|---:|---:|---:|---:|',
    ]
    for row in r['rows']:
        lines.append(
            f'| {row["topic"]} | {row["rate_hz"]:g} | {row["sent"]} | '
            f'{row["recorded"]} | {row["missing"]} | {row["drops_counted"]} |'
        )
    sp_sent, sp_rec = r['setpoints']
    lines.append(
        f'| {NS}/setpoint (transient local) | once | {sp_sent} | {sp_rec} | '
        f'{sp_sent - sp_rec} | 0 |'
    )
    cpu = 100.0 * r['recorder_cpu_s'] / r['recorder_wall_s']
    lines += [
        '',
        f'Total: {r["total_sent"]} sent, {r["total_recorded"]} recorded, '
        f'{r["total_sent"] - r["total_recorded"]} missing; recorder write rate '
        f'{r["write_rate_msgs_per_s"]:.0f} msg/s, {r["write_rate_mb_per_s"]:.2f} MB/s '
        f'(averaged over its whole life, start-up included); recorder CPU '
        f'{cpu:.0f} % of one core; bag {r["bag_bytes"] / 1e6:.1f} MB.',
    ]
    return '\n'.join(lines)


def main() -> int:
    """Parse the options, run, print."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--duration', type=float, default=10.0, help='seconds of publishing')
    p.add_argument('--factor', type=float, default=10.0, help="times the graph's rates")
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p.add_argument('--compression', default='', help="'' , zstd or lz4")
    p.add_argument('--json', type=Path, default=None, help='also write the figures here')
    p.add_argument(
        '--keep',
        type=Path,
        default=None,
        metavar='DIR',
        help='keep the bag and logs in DIR (must not hold a bag already)',
    )
    p.add_argument('--blast', action='store_true', help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.blast:
        return blast(args.duration, args.factor)
    result = run(args.duration, args.factor, args.storage, args.compression, args.keep)
    print(report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2))
    return 0 if result['total_sent'] == result['total_recorded'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
