# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Helper process of test_bag.py: writes bags the way the recorder node will.

Modes (``python bag_writer_child.py MODE --help``):

* ``record``: write an Imu on ``/imu`` at ``--rate-hz`` and a WrenchStamped on
  ``/wrench`` at half that rate, stamped with the wall clock, until killed; after
  each ``write`` returns print ``ack <seq> <topic> <stamp_ns>`` (the test SIGKILLs
  this process and then checks what survived).
* ``fill``: write as fast as possible under an ``RLIMIT_FSIZE`` file-size limit until
  the bag layer raises; print ``error <class> <message>`` (an honest "disk full").
* ``hot-journal``: open a closed SQLite bag, start rewriting every message in one
  transaction with a tiny page cache (so SQLite spills pages into the database file
  and keeps the old ones in a hot journal), then SIGKILL itself mid-transaction.
* ``bench``: write ``--count`` Imu messages as fast as possible and print the rates
  (``python test/bag_writer_child.py bench --storage mcap``).

The message contents are pure functions of the sequence number and the stamp, so the
test regenerates what each acknowledged message must decode to.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import resource
import signal
import sqlite3
import sys
import time
from typing import Any

import numpy as np

TOPIC_IMU = '/imu'
TOPIC_WRENCH = '/wrench'
TYPE_IMU = 'sensor_msgs/msg/Imu'
TYPE_WRENCH = 'geometry_msgs/msg/WrenchStamped'


def _store() -> Any:
    from quadfloat_ros.bag import kilted_typestore

    return kilted_typestore()


def _header(ts: Any, stamp_ns: int, frame_id: str) -> Any:
    time_t = ts.types['builtin_interfaces/msg/Time']
    return ts.types['std_msgs/msg/Header'](
        stamp=time_t(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000),
        frame_id=frame_id,
    )


def imu_msg(ts: Any, seq: int, stamp_ns: int) -> Any:
    """Return the Imu message number ``seq`` (a unit quaternion turning with seq).

    :param ts: rosbags typestore.
    :param seq: sequence number.
    :param stamp_ns: header stamp, ns.
    :return: a rosbags ``sensor_msgs/msg/Imu``.
    """
    vec = ts.types['geometry_msgs/msg/Vector3']
    half = 0.5 * (seq % 360) * math.pi / 180.0
    return ts.types[TYPE_IMU](
        header=_header(ts, stamp_ns, f'imu_link {seq}'),
        orientation=ts.types['geometry_msgs/msg/Quaternion'](
            x=0.0, y=0.0, z=math.sin(half), w=math.cos(half)
        ),
        orientation_covariance=np.diag([1e-4, 1e-4, 4e-4]).ravel(),
        angular_velocity=vec(x=seq * 1e-3, y=-seq * 2e-3, z=0.25),
        angular_velocity_covariance=np.full(9, 1e-6) + seq * 1e-9,
        linear_acceleration=vec(x=0.1, y=-0.2, z=9.81 + seq * 1e-6),
        linear_acceleration_covariance=np.arange(9, dtype=np.float64) * 1e-3,
    )


def wrench_msg(ts: Any, seq: int, stamp_ns: int) -> Any:
    """Return the WrenchStamped number ``seq``.

    :param ts: rosbags typestore.
    :param seq: sequence number.
    :param stamp_ns: header stamp, ns.
    :return: a rosbags ``geometry_msgs/msg/WrenchStamped``.
    """
    vec = ts.types['geometry_msgs/msg/Vector3']
    return ts.types[TYPE_WRENCH](
        header=_header(ts, stamp_ns, f'base_link {seq}'),
        wrench=ts.types['geometry_msgs/msg/Wrench'](
            force=vec(x=seq * 0.5, y=1.0, z=-2.0), torque=vec(x=0.01 * seq, y=0.0, z=-0.5)
        ),
    )


def message_for(ts: Any, topic: str, seq: int, stamp_ns: int) -> Any:
    """Return the message the ``record`` mode writes as (topic, seq, stamp).

    :param ts: rosbags typestore.
    :param topic: ``/imu`` or ``/wrench``.
    :param seq: sequence number.
    :param stamp_ns: stamp, ns.
    :return: the message.
    """
    return imu_msg(ts, seq, stamp_ns) if topic == TOPIC_IMU else wrench_msg(ts, seq, stamp_ns)


def _record(args: argparse.Namespace) -> int:
    from quadfloat_ros.bag import BagWriter, make_qos_yaml

    ts = _store()
    writer = BagWriter(args.bag, args.storage, args.compression)
    writer.add_topic(TOPIC_IMU, TYPE_IMU, make_qos_yaml(reliability='best_effort', depth=5))
    writer.add_topic(TOPIC_WRENCH, TYPE_WRENCH, make_qos_yaml())
    print('ready', flush=True)
    period_ns = int(1e9 / args.rate_hz)
    next_ns = time.monotonic_ns()
    seq = 0
    deadline = time.monotonic() + args.max_s
    while time.monotonic() < deadline:
        stamp = time.time_ns()
        topics = [TOPIC_IMU] + ([TOPIC_WRENCH] if seq % 2 == 0 else [])
        for topic in topics:
            cdr = bytes(
                ts.serialize_cdr(
                    message_for(ts, topic, seq, stamp),
                    TYPE_IMU if topic == TOPIC_IMU else TYPE_WRENCH,
                )
            )
            writer.write(topic, stamp, cdr)
            print(f'ack {seq} {topic} {stamp}', flush=True)
        seq += 1
        next_ns += period_ns
        delay = next_ns - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay * 1e-9)
    writer.close()
    print('closed', flush=True)
    return 0


def _fill(args: argparse.Namespace) -> int:
    from quadfloat_ros.bag import BagError, BagWriter

    ts = _store()
    # Without SIG_IGN the kernel kills the process at the limit; ignored, write()
    # fails with EFBIG like it fails with ENOSPC on a full disk.
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (args.limit_bytes, args.limit_bytes))
    # Flush every few ms so the limit is hit after some flushes, not before the first.
    writer = BagWriter(
        args.bag,
        args.storage,
        None,
        chunk_size=16 * 1024,
        flush_period_s=0.002,
        background_flush=False,
    )
    writer.add_topic(TOPIC_IMU, TYPE_IMU)
    seq = 0
    try:
        while seq < 10_000_000:
            stamp = 1_000_000_000 + seq * 5_000_000
            writer.write(
                TOPIC_IMU, stamp, bytes(ts.serialize_cdr(imu_msg(ts, seq, stamp), TYPE_IMU))
            )
            seq += 1
    except BagError as exc:
        print(f'error {type(exc).__name__} {exc}', flush=True)
    print(f'written {seq}', flush=True)
    try:
        writer.close()
        print('closed', flush=True)
    except BagError as exc:
        print(f'close-error {type(exc).__name__} {exc}', flush=True)
    return 0


def _hot_journal(args: argparse.Namespace) -> int:
    db = sqlite3.connect(args.db, isolation_level=None)
    db.execute('PRAGMA journal_mode=DELETE')
    db.execute('PRAGMA cache_size=1')  # one page: changes spill into the file at once
    db.execute('BEGIN')
    db.execute('UPDATE messages SET data = zeroblob(length(data))')
    journal = Path(args.db + '-journal')
    print(
        f'journal {journal.exists()} {journal.stat().st_size if journal.exists() else 0}',
        flush=True,
    )
    os.kill(os.getpid(), signal.SIGKILL)
    return 1  # not reached


def _bench(args: argparse.Namespace) -> int:
    from quadfloat_ros.bag import BagWriter

    ts = _store()
    cdr = bytes(ts.serialize_cdr(imu_msg(ts, 1, 1_000_000_000), TYPE_IMU))
    results: list[dict[str, Any]] = []
    for storage in args.storage:
        bag = Path(args.bag) / f'bench_{storage}_{args.compression or "none"}'
        with BagWriter(bag, storage, args.compression) as writer:
            writer.add_topic(TOPIC_IMU, TYPE_IMU)
            for i in range(args.count):
                writer.write(TOPIC_IMU, 1_000_000_000 + i * 5_000_000, cdr)
        s = writer.close()
        results.append(
            {
                'storage': storage,
                'rate': s.write_rate_msgs_per_s,
                'mb': s.write_rate_mb_per_s,
                'size': s.bytes_written,
            }
        )
        print(
            f'{storage:8s} compression={args.compression or "none":5s} {args.count} Imu '
            f'({len(cdr)} B CDR): {s.write_rate_msgs_per_s:9.0f} msg/s, '
            f'{s.write_rate_mb_per_s:6.1f} MB/s CDR, {s.bytes_written} bytes on disk',
            flush=True,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run one mode; see the module docstring.

    :param argv: command line (default ``sys.argv[1:]``).
    :return: exit code.
    """
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='mode', required=True)
    p = sub.add_parser('record')
    p.add_argument('--bag', required=True)
    p.add_argument('--storage', default='mcap')
    p.add_argument('--compression', default=None)
    p.add_argument('--rate-hz', type=float, default=200.0)
    p.add_argument('--max-s', type=float, default=30.0)
    p = sub.add_parser('fill')
    p.add_argument('--bag', required=True)
    p.add_argument('--storage', default='mcap')
    p.add_argument('--limit-bytes', type=int, default=256 * 1024)
    p = sub.add_parser('hot-journal')
    p.add_argument('--db', required=True)
    p = sub.add_parser('bench')
    p.add_argument('--bag', default=None, help='directory for the bags (default: a temp dir)')
    p.add_argument('--storage', nargs='+', default=['mcap', 'sqlite3'])
    p.add_argument('--compression', default=None)
    p.add_argument('--count', type=int, default=100_000)
    args = parser.parse_args(argv)
    if args.mode == 'bench' and args.bag is None:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            args.bag = tmp
            return _bench(args)
    return {'record': _record, 'fill': _fill, 'hot-journal': _hot_journal, 'bench': _bench}[
        args.mode
    ](args)


if __name__ == '__main__':
    sys.exit(main())
