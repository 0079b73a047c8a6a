# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the bag layer: round trips, independent readers, SIGKILL, repair, bad input.

Ground truths: messages built from known values and serialised with rosbags'
typestore, read back and compared field by field (decoded values, never raw bytes);
the MCAP files are also decoded by the independent ``mcap`` + ``mcap_ros2`` reader
and the bags by rosbags' ``AnyReader``; crash tests kill a real writer process with
SIGKILL and compare with what it acknowledged.
"""

from __future__ import annotations

import array
import dataclasses
import hashlib
import importlib.util
import os
from pathlib import Path
import queue
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from typing import Any
import warnings

from mcap.records import Message as MessageRecord
import numpy as np
import pytest
import yaml

from quadfloat_ros.bag import (
    BagArgumentError,
    BagExistsError,
    BagNotFoundError,
    BagPathError,
    BagWriteError,
    BagWriter,
    CorruptBagError,
    ForeignBagError,
    ForeignBagWarning,
    IncompleteBagWarning,
    InsufficientSpaceError,
    MissingTopicError,
    NotABagError,
    UnknownMessageTypeError,
    kilted_typestore,
    make_qos_yaml,
    open_bag,
    repair_bag,
)
from quadfloat_ros.bag import writer as bag_module
from quadfloat_ros.bag.repair import McapScanner

HERE = Path(__file__).resolve().parent
CHILD = HERE / 'bag_writer_child.py'
REPO = HERE.parent
_spec = importlib.util.spec_from_file_location('bag_writer_child', CHILD)
assert _spec is not None and _spec.loader is not None
child = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(child)

TS = kilted_typestore()
T_IMU = 'sensor_msgs/msg/Imu'
T_WRENCH = 'geometry_msgs/msg/WrenchStamped'
T_JOINTS = 'sensor_msgs/msg/JointState'
T_CLOCK = 'rosgraph_msgs/msg/Clock'
QOS_IMU = make_qos_yaml(reliability='best_effort', durability='volatile', depth=5)
QOS_CLOCK = make_qos_yaml(reliability='reliable', durability='transient_local', depth=1)
STORAGES = [
    ('mcap', None),
    ('mcap', 'zstd'),
    ('mcap', 'lz4'),
    ('sqlite3', None),
    ('sqlite3', 'zstd'),
]
T0 = 1_700_000_000_000_000_000


def plain(obj: Any) -> Any:
    """Convert a decoded message (rosbags or mcap_ros2) into comparable python values."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            f.name: plain(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if not f.name.startswith('__')
        }
    if hasattr(obj, '__slots__') and not isinstance(obj, (str, bytes)):
        return {k: plain(getattr(obj, k)) for k in obj.__slots__}
    if isinstance(obj, (np.ndarray, list, tuple, array.array)):
        return [plain(x) for x in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def joints_msg(seq: int, stamp_ns: int) -> Any:
    """A JointState with names and three arrays (the rotor speeds of the Quad-float)."""
    return TS.types[T_JOINTS](
        header=child._header(TS, stamp_ns, 'base_link'),
        name=['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'],
        position=np.array([0.1, 0.2, 0.3, 0.4]) * seq,
        velocity=np.array([900.0, -900.0, 905.5, -905.5]) + seq,
        effort=np.array([], dtype=np.float64),
    )


def clock_msg(stamp_ns: int) -> Any:
    """A /clock message."""
    return TS.types[T_CLOCK](
        clock=TS.types['builtin_interfaces/msg/Time'](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9
        )
    )


def sample_messages(n: int = 60) -> list[tuple[str, str, int, Any]]:
    """(topic, type, stamp, message) in write order; /wrench lags a little, so the
    write order is not the time order (the reader must sort)."""
    out = []
    for i in range(n):
        t = T0 + i * 5_000_000
        out.append(('/imu', T_IMU, t, child.imu_msg(TS, i, t)))
        if i % 2 == 0:
            out.append(('/wrench', T_WRENCH, t - 7_000_000, child.wrench_msg(TS, i, t)))
        if i % 3 == 0:
            out.append(('/joint_states', T_JOINTS, t + 1_000_000, joints_msg(i, t)))
        if i % 10 == 0:
            out.append(('/clock', T_CLOCK, t, clock_msg(t)))
    return out


TOPICS = [
    ('/imu', T_IMU, QOS_IMU),
    ('/wrench', T_WRENCH, ''),
    ('/joint_states', T_JOINTS, make_qos_yaml()),
    ('/clock', T_CLOCK, QOS_CLOCK),
]


def write_bag(
    path: Path,
    storage: str = 'mcap',
    compression: str | None = None,
    messages: list[tuple[str, str, int, Any]] | None = None,
    **kwargs: Any,
) -> Any:
    """Write ``messages`` (default :func:`sample_messages`) and return the summary."""
    messages = sample_messages() if messages is None else messages
    with BagWriter(path, storage, compression, custom_data={'vehicle': 'qf1'}, **kwargs) as w:
        for topic, msgtype, qos in TOPICS:
            w.add_topic(topic, msgtype, qos)
        for topic, msgtype, t, msg in messages:
            w.write(topic, t, bytes(TS.serialize_cdr(msg, msgtype)))
    return w.close()


def read_all(path: Path, **kwargs: Any) -> list[tuple[str, str, int, Any]]:
    """Every message of a bag, decoded, in the reader's order."""
    with open_bag(path) as bag:
        return [
            (m.topic, m.msgtype, m.timestamp_ns, plain(bag.deserialize(m.data, m.msgtype)))
            for m in bag.messages(**kwargs)
        ]


def expected(messages: list[tuple[str, str, int, Any]]) -> list[tuple[str, str, int, Any]]:
    """The messages as the reader must return them: time order (stable for ties)."""
    return sorted(((tp, ty, t, plain(m)) for tp, ty, t, m in messages), key=lambda x: x[2])


def same_multiset(a: list[tuple[str, str, int, Any]], b: list[tuple[str, str, int, Any]]) -> bool:
    """Equal up to the order of messages with equal timestamps."""
    key = repr
    return sorted(map(key, a)) == sorted(map(key, b))


def file_digests(path: Path) -> dict[str, tuple[str, int]]:
    return {
        p.name: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
        for p in sorted(path.iterdir())
    }


# -- round trips -----------------------------------------------------------------------


@pytest.mark.parametrize('storage,compression', STORAGES)
def test_round_trip_values_times_counts_and_metadata(
    tmp_path: Path, storage: str, compression: str | None
) -> None:
    msgs = sample_messages()
    path = tmp_path / 'bag'
    summary = write_bag(path, storage, compression)

    got = read_all(path)
    want = expected(msgs)
    assert [x[2] for x in got] == sorted(x[2] for x in want)  # time order
    assert same_multiset(got, want)

    counts = {'/imu': 60, '/wrench': 30, '/joint_states': 20, '/clock': 6}
    assert dict(summary.message_counts) == counts
    assert summary.total_messages == len(msgs) == 116
    t_first, t_last = min(m[2] for m in msgs), max(m[2] for m in msgs)
    assert (summary.start_time_ns, summary.duration_ns) == (t_first, t_last - t_first)
    assert summary.bytes_written == sum(p.stat().st_size for p in path.iterdir())
    assert summary.write_rate_msgs_per_s > 0 and summary.write_rate_mb_per_s > 0
    assert sorted(p.name for p in path.iterdir()) == sorted(
        ['metadata.yaml', f'bag_0.{"mcap" if storage == "mcap" else "db3"}']
    )

    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == storage
    assert info['relative_file_paths'] == [f'bag_0.{"mcap" if storage == "mcap" else "db3"}']
    assert info['message_count'] == 116
    assert info['starting_time'] == {'nanoseconds_since_epoch': t_first}
    assert info['duration'] == {'nanoseconds': t_last - t_first}
    assert info['files'] == [
        {
            'path': info['relative_file_paths'][0],
            'starting_time': {'nanoseconds_since_epoch': t_first},
            'duration': {'nanoseconds': t_last - t_first},
            'message_count': 116,
        }
    ]
    sqlite_zstd = storage == 'sqlite3' and compression == 'zstd'
    assert info['compression_format'] == ('zstd' if sqlite_zstd else '')
    assert info['compression_mode'] == ('message' if sqlite_zstd else '')
    assert info['ros_distro'] == 'kilted'
    assert info['custom_data'] == {'vehicle': 'qf1'}
    by_name = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    for topic, msgtype, qos in TOPICS:
        meta = by_name[topic]['topic_metadata']
        assert by_name[topic]['message_count'] == counts[topic]
        assert meta['type'] == msgtype and meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'] == TS.hash_rihs01(msgtype)
        assert meta['offered_qos_profiles'] == (yaml.safe_load(qos) if qos else [])

    with open_bag(path) as bag:
        assert bag.storage == storage and bag.compression == compression
        assert bag.message_count == 116
        assert {k: (v.msgtype, v.message_count) for k, v in bag.topics.items()} == {
            t: (ty, counts[t]) for t, ty, _ in TOPICS
        }
        assert bag.topics['/clock'].offered_qos_profiles[0]['durability'] == 'transient_local'
        assert (bag.start_time_ns, bag.end_time_ns) == (t_first, t_last)
        # Topic filter and half-open time window [start, stop).
        lo, hi = T0 + 50_000_000, T0 + 150_000_000
        window = [(m.topic, m.timestamp_ns) for m in bag.messages(['/imu', '/clock'], lo, hi)]
    assert sorted(window) == sorted(
        (tp, t) for tp, _, t, _ in want if tp in ('/imu', '/clock') and lo <= t < hi
    )
    assert [t for _, t in window] == sorted(t for _, t in window)
    assert len(window) == 20 + 2  # /imu at i = 10..29, /clock at i = 10, 20


@pytest.mark.parametrize('storage,compression', STORAGES)
def test_rosbags_anyreader_reads_the_bag(
    tmp_path: Path, storage: str, compression: str | None
) -> None:
    from rosbags.highlevel import AnyReader

    msgs = sample_messages(30)
    write_bag(tmp_path / 'bag', storage, compression, messages=msgs)
    with AnyReader([tmp_path / 'bag']) as reader:  # embedded definitions, hashes checked
        got = [
            (c.topic, c.msgtype, t, plain(reader.deserialize(raw, c.msgtype)))
            for c, t, raw in reader.messages()
        ]
        assert {k: v.msgcount for k, v in reader.topics.items()} == {
            '/imu': 30,
            '/wrench': 15,
            '/joint_states': 10,
            '/clock': 3,
        }
    assert same_multiset(got, expected(msgs))


def test_empty_bag_is_valid_and_readable(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    for storage in ('mcap', 'sqlite3'):
        path = tmp_path / storage
        summary = write_bag(path, storage, messages=[])
        assert (summary.total_messages, summary.start_time_ns, summary.duration_ns) == (0, 0, 0)
        with open_bag(path) as bag:
            assert bag.message_count == 0 and list(bag.messages()) == []
            assert sorted(bag.topics) == sorted(t for t, _, _ in TOPICS)
        with AnyReader([path]) as reader:
            assert reader.message_count == 0
        assert repair_bag(path).was_healthy


@pytest.mark.parametrize('compression', [None, 'zstd', 'lz4'])
def test_mcap_decoded_by_independent_mcap_reader(tmp_path: Path, compression: str | None) -> None:
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    msgs = sample_messages(40)
    write_bag(tmp_path / 'bag', 'mcap', compression, messages=msgs, chunk_size=4096)
    file = tmp_path / 'bag' / 'bag_0.mcap'
    with open(file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(msgs)
        assert len(summary.chunk_indexes) > 3
        assert {c.compression for c in summary.chunk_indexes} == {compression or ''}
        channels = {c.topic: c for c in summary.channels.values()}
        assert {t: summary.schemas[c.schema_id].name for t, c in channels.items()} == {
            t: ty for t, ty, _ in TOPICS
        }
        assert all(summary.schemas[c.schema_id].encoding == 'ros2msg' for c in channels.values())
        assert yaml.safe_load(channels['/imu'].metadata['offered_qos_profiles']) == yaml.safe_load(
            QOS_IMU
        )
        got = [
            (ch.topic, sc.name, m.log_time, plain(dec))
            for sc, ch, m, dec in reader.iter_decoded_messages(log_time_order=True)
        ]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert same_multiset(got, expected(msgs))
    assert [g[2] for g in got] == sorted(g[2] for g in got)
    stored = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
    assert stored['message_count'] == len(msgs) and stored['storage_identifier'] == 'mcap'
    # Sequential read validating every chunk CRC and the data section.
    with open(file, 'rb') as f:
        n = sum(
            1 for r in StreamReader(f, validate_crcs=True).records if type(r).__name__ == 'Message'
        )
    assert n == len(msgs)


# -- crash safety ----------------------------------------------------------------------


class _Lines:
    """Read a child's stdout in a thread so the test can wait with a deadline."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.q: queue.Queue[str | None] = queue.Queue()
        self.thread = threading.Thread(target=self._pump, args=(proc,), daemon=True)
        self.thread.start()

    def _pump(self, proc: subprocess.Popen) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self.q.put(line)
        self.q.put(None)

    def next(self, deadline: float) -> str | None:
        try:
            return self.q.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            return None


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.mark.parametrize(
    'storage,compression', [('mcap', None), ('mcap', 'zstd'), ('sqlite3', None)]
)
def test_sigkill_loses_at_most_the_last_second(
    tmp_path: Path, storage: str, compression: str | None
) -> None:
    path = tmp_path / 'crash'
    cmd = [
        sys.executable,
        str(CHILD),
        'record',
        '--bag',
        str(path),
        '--storage',
        storage,
        '--rate-hz',
        '200',
    ]
    if compression:
        cmd += ['--compression', compression]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_child_env(),
        cwd=tmp_path,
    )
    lines = _Lines(proc)
    acks: list[tuple[int, str, int]] = []
    deadline = time.monotonic() + 20.0
    try:
        # Kill once the child has acknowledged 2 s worth of messages (its own stamps).
        while True:
            line = lines.next(deadline)
            assert line is not None, f'child stalled or died: {proc.stderr.read()}'
            if line.startswith('ack'):
                _, seq, topic, stamp = line.split()
                acks.append((int(seq), topic, int(stamp)))
                if acks[-1][2] - acks[0][2] >= 2_000_000_000:
                    break
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    while (line := lines.next(time.monotonic() + 5.0)) is not None:
        if line.startswith('ack'):  # printed before the kill, still in the pipe
            _, seq, topic, stamp = line.split()
            acks.append((int(seq), topic, int(stamp)))
    assert proc.returncode == -signal.SIGKILL
    last_ack = max(a[2] for a in acks)
    provisional = yaml.safe_load((path / 'metadata.yaml').read_text())
    provisional = provisional['rosbag2_bagfile_information']
    assert provisional['custom_data'] == {'quadfloat.bag_state': 'recording'}
    assert {t['topic_metadata']['name'] for t in provisional['topics_with_message_count']} == {
        '/imu',
        '/wrench',
    }

    report = repair_bag(path)
    assert not report.was_healthy and report.changed
    assert any('provisional' in p for p in report.problems)
    ext = 'mcap' if storage == 'mcap' else 'db3'
    assert sorted(p.name for p in path.iterdir()) == [f'crash_0.{ext}', 'metadata.yaml']
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata_complete(info)

    with warnings.catch_warnings():
        warnings.simplefilter('error')  # the repaired bag reads without any warning
        with open_bag(path) as bag:
            assert set(bag.topics) == {'/imu', '/wrench'}
            stored = [
                (m.topic, m.timestamp_ns, plain(bag.deserialize(m.data, m.msgtype)))
                for m in bag.messages()
            ]
    by_key = {(tp, t): msg for tp, t, msg in stored}
    assert len(by_key) == len(stored)
    acked = {(tp, t): seq for seq, tp, t in acks}
    # Nothing that was not written, and every value intact.
    for (tp, t), msg in by_key.items():
        seq = int(msg['header']['frame_id'].split()[1])
        assert (tp, t) in acked and acked[(tp, t)] == seq
        assert msg == plain(child.message_for(TS, tp, seq, t))
    must_have = {k for k, _ in acked.items() if k[1] <= last_ack - 1_000_000_000}
    assert len(must_have) > 250
    assert must_have <= set(by_key), f'lost {len(must_have - set(by_key))} old messages'
    assert report.total_messages == len(stored)
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:  # rosbags' own reader agrees with ours
        assert sorted((c.topic, t) for c, t, _ in reader.messages()) == sorted(by_key)
    assert report.messages_per_topic == {
        '/imu': sum(1 for k in by_key if k[0] == '/imu'),
        '/wrench': sum(1 for k in by_key if k[0] == '/wrench'),
    }
    assert info['message_count'] == len(stored)
    assert {
        t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']
    } == dict(report.messages_per_topic)
    assert info['topics_with_message_count'][0]['topic_metadata'][
        'offered_qos_profiles'
    ] == yaml.safe_load(make_qos_yaml(reliability='best_effort', depth=5))
    # Repair is idempotent: the second run finds a healthy bag and changes nothing.
    before = file_digests(path)
    again = repair_bag(path)
    assert again.was_healthy and not again.changed
    assert file_digests(path) == before


def metadata_complete(info: dict[str, Any]) -> bool:
    """A complete (not provisional) metadata mapping with every rosbag2 v9 key."""
    keys = {
        'version',
        'storage_identifier',
        'relative_file_paths',
        'duration',
        'starting_time',
        'message_count',
        'topics_with_message_count',
        'compression_format',
        'compression_mode',
        'files',
        'custom_data',
        'ros_distro',
    }
    return keys <= set(info) and not (info.get('custom_data') or {}).get('quadfloat.bag_state')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_background_flush_puts_idle_messages_on_disk(tmp_path: Path, storage: str) -> None:
    path = tmp_path / 'idle'
    w = BagWriter(path, storage, flush_period_s=0.1)
    try:
        w.add_topic('/imu', T_IMU)
        for i in range(10):
            w.write('/imu', T0 + i, bytes(TS.serialize_cdr(child.imu_msg(TS, i, T0 + i), T_IMU)))
        file = path / f'idle_0.{"mcap" if storage == "mcap" else "db3"}'

        def on_disk() -> int:
            if storage == 'mcap':
                return sum(isinstance(r, MessageRecord) for r in McapScanner(file).records())
            db = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
            try:
                return int(db.execute('SELECT COUNT(*) FROM messages').fetchone()[0])
            finally:
                db.close()

        deadline = time.monotonic() + 5.0
        while on_disk() < 10 and time.monotonic() < deadline:
            time.sleep(0.02)  # polling a condition with a deadline
        assert on_disk() == 10
    finally:
        w.close()


# -- repair ----------------------------------------------------------------------------


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_repair_of_a_healthy_bag_is_a_no_op(tmp_path: Path, storage: str) -> None:
    path = tmp_path / 'ok'
    write_bag(path, storage)
    before = file_digests(path)
    report = repair_bag(path)
    assert report.was_healthy and not report.changed and not report.dropped
    assert report.total_messages == 116
    assert file_digests(path) == before
    copy = repair_bag(path, tmp_path / 'copy')  # into a new path: a plain copy
    assert copy.was_healthy and copy.path == tmp_path / 'copy'
    assert read_all(tmp_path / 'copy') == read_all(path)
    assert file_digests(path) == before


def _chunk_spans(file: Path) -> list[tuple[int, int, int]]:
    """(start offset, end offset, message count) of each chunk, via the mcap library."""
    from mcap.reader import make_reader

    with open(file, 'rb') as f:
        summary = make_reader(f).get_summary()
        assert summary is not None
        spans = []
        for c in summary.chunk_indexes:
            n = (c.message_index_length - 15 * len(c.message_index_offsets)) // 16
            spans.append((c.chunk_start_offset, c.chunk_start_offset + c.chunk_length, n))
    return spans


@pytest.mark.parametrize('compression', [None, 'zstd'])
@pytest.mark.parametrize('where', ['mid_chunk', 'mid_summary', 'after_header'])
def test_truncated_mcap_is_read_with_warning_and_repaired(
    tmp_path: Path, where: str, compression: str | None
) -> None:
    msgs = sample_messages(60)
    path = tmp_path / 'cut'
    write_bag(path, 'mcap', compression, messages=msgs, chunk_size=4096)
    file = path / 'cut_0.mcap'
    spans = _chunk_spans(file)
    data = file.read_bytes()
    if where == 'mid_chunk':
        k = len(spans) // 2
        cut = (spans[k][0] + spans[k][1]) // 2
        complete = sum(n for _, end, n in spans if end <= cut)
    elif where == 'mid_summary':
        cut = len(data) - 100
        complete = len(msgs)
    else:
        cut = spans[0][0]  # header, schemas and channels only
        complete = 0
    file.write_bytes(data[:cut])
    # What the crashed writer's directory would also have: no final metadata.
    (path / 'metadata.yaml').unlink()

    with pytest.warns(IncompleteBagWarning, match=r'quadfloat bag repair'):
        with open_bag(path) as bag:
            early = [(m.topic, m.timestamp_ns) for m in bag.messages()]
    report = repair_bag(path)
    assert report.changed and not report.was_healthy
    got = read_all(path)
    assert [(tp, t) for tp, _, t, _ in got] == early
    # Write order is file order: the survivors are exactly a prefix of what was written.
    n = len(got)
    assert same_multiset(got, expected(msgs[:n]))
    if where == 'mid_chunk' and compression is None:
        assert complete < n < complete + spans[len(spans) // 2][2]  # torn chunk's prefix
        assert any('torn final record' in d for d in report.dropped)
    else:
        assert n == complete
    assert report.total_messages == n
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader

    with open(file, 'rb') as f:  # the rebuilt file passes mcap's CRC checks
        assert (
            sum(
                1
                for r in StreamReader(f, validate_crcs=True).records
                if type(r).__name__ == 'Message'
            )
            == n
        )
    with open(file, 'rb') as f:  # and carries the rebuilt rosbag2 metadata inside
        (inner,) = [m.metadata for m in make_reader(f).iter_metadata() if m.name == 'rosbag2']
    assert (
        yaml.safe_load(inner['serialized_metadata'])
        == yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    )
    assert sorted(p.name for p in path.iterdir()) == ['cut_0.mcap', 'metadata.yaml']
    with open_bag(path) as bag:  # topics known even when no message survived
        assert sorted(bag.topics) == sorted(t for t, _, _ in TOPICS)


def test_mcap_chunk_with_bad_crc_is_dropped_alone(tmp_path: Path) -> None:
    msgs = sample_messages(60)
    path = tmp_path / 'crc'
    write_bag(path, 'mcap', None, messages=msgs, chunk_size=4096)
    file = path / 'crc_0.mcap'
    spans = _chunk_spans(file)
    k = 2
    data = bytearray(file.read_bytes())
    data[spans[k][1] - 40] ^= 0xFF  # one flipped bit pattern inside chunk k's records
    file.write_bytes(bytes(data))
    # The footer is intact, so the damage shows only when reading reaches that chunk.
    with pytest.raises(CorruptBagError, match=r'quadfloat bag repair'):
        read_all(path)
    report = repair_bag(path)
    assert any('CRC' in d for d in report.dropped)
    got = read_all(path)
    assert len(got) == len(msgs) - spans[k][2]
    lost = {repr(x) for x in expected(msgs)} - {repr(x) for x in got}
    assert len(lost) == spans[k][2]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_missing_or_stale_metadata_is_rebuilt(tmp_path: Path, storage: str) -> None:
    path = tmp_path / 'meta'
    write_bag(path, storage)
    original = yaml.safe_load((path / 'metadata.yaml').read_text())
    (path / 'metadata.yaml').unlink()
    with pytest.warns(IncompleteBagWarning, match='metadata.yaml is missing'):
        assert len(read_all(path)) == 116
    report = repair_bag(path)
    assert report.total_messages == 116 and not report.dropped
    rebuilt = yaml.safe_load((path / 'metadata.yaml').read_text())
    assert rebuilt == original
    # Stale: counts that disagree with the storage.
    stale = yaml.safe_load((path / 'metadata.yaml').read_text())
    stale['rosbag2_bagfile_information']['message_count'] = 3
    (path / 'metadata.yaml').write_text(yaml.safe_dump(stale))
    with pytest.warns(IncompleteBagWarning, match='stale'):
        assert len(read_all(path)) == 116
    assert repair_bag(path).changed
    assert yaml.safe_load((path / 'metadata.yaml').read_text()) == original


def test_sqlite_hot_journal_is_rolled_back(tmp_path: Path) -> None:
    path = tmp_path / 'hot'
    msgs = sample_messages(40)
    write_bag(path, 'sqlite3', messages=msgs)
    db = path / 'hot_0.db3'
    out = subprocess.run(
        [sys.executable, str(CHILD), 'hot-journal', '--db', str(db)],
        capture_output=True,
        text=True,
        env=_child_env(),
        timeout=60,
    )
    assert out.returncode == -signal.SIGKILL, out.stderr
    assert out.stdout.startswith('journal True')
    assert (path / 'hot_0.db3-journal').stat().st_size > 0
    with pytest.warns(IncompleteBagWarning, match='journal'):
        got = read_all(path)  # through a rolled-back copy: the zeroed blobs are gone
    assert same_multiset(got, expected(msgs))
    report = repair_bag(path)
    assert any('rolled back' in a for a in report.actions)
    assert not (path / 'hot_0.db3-journal').exists()
    assert same_multiset(read_all(path), expected(msgs))


def test_damaged_sqlite_keeps_readable_rows_and_never_destroys_data(tmp_path: Path) -> None:
    msgs = [
        ('/imu', T_IMU, T0 + i * 1000, child.imu_msg(TS, i, T0 + i * 1000)) for i in range(3000)
    ]
    path = tmp_path / 'bad'
    write_bag(path, 'sqlite3', messages=msgs)
    db = path / 'bad_0.db3'
    data = bytearray(db.read_bytes())
    page = 4096
    middle = (len(data) // page // 2) * page
    data[middle : middle + page] = b'\x55' * page  # one page of garbage inside the table
    db.write_bytes(bytes(data))
    with pytest.warns(IncompleteBagWarning, match='malformed'):
        early = read_all(path)
    report = repair_bag(path)
    got = read_all(path)
    assert got == early and 0 < len(got) < len(msgs)
    assert report.total_messages == len(got) and report.dropped
    for _, _, t, msg in got:  # every survivor is intact
        seq = int(msg['header']['frame_id'].split()[1])
        assert msg == plain(child.imu_msg(TS, seq, t))
    assert (path / 'bad_0.db3.damaged').read_bytes() == bytes(data)  # original kept
    # A truncated file: SQLite reads nothing, so the file is left exactly as it was.
    cut = tmp_path / 'cut'
    write_bag(cut, 'sqlite3', messages=msgs[:500])
    (cut / 'cut_0.db3').write_bytes((cut / 'cut_0.db3').read_bytes()[:100_000])
    before = file_digests(cut)
    with pytest.raises(CorruptBagError, match='left untouched'):
        repair_bag(cut)
    assert file_digests(cut) == before


def test_write_error_names_the_bag_and_the_bag_is_repairable(tmp_path: Path) -> None:
    for storage in ('mcap', 'sqlite3'):
        path = tmp_path / f'full_{storage}'
        out = subprocess.run(
            [
                sys.executable,
                str(CHILD),
                'fill',
                '--bag',
                str(path),
                '--storage',
                storage,
                '--limit-bytes',
                str(200_000),
            ],
            capture_output=True,
            text=True,
            env=_child_env(),
            timeout=60,
        )
        assert out.returncode == 0, out.stderr
        lines = out.stdout.splitlines()
        error = next(x for x in lines if x.startswith('error '))
        assert error.startswith('error BagWriteError') and str(path) in error
        assert ('File too large' if storage == 'mcap' else 'SQLITE_') in error
        assert any(
            x.startswith('close-error BagWriteError') and 'quadfloat bag repair' in x
            for x in lines
        )
        report = repair_bag(path)
        assert report.total_messages > 100
        got = read_all(path)
        assert len(got) == report.total_messages
        for _, _, t, msg in got:
            seq = int(msg['header']['frame_id'].split()[1])
            assert msg == plain(child.imu_msg(TS, seq, t))


# -- bad input -------------------------------------------------------------------------


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(BagNotFoundError, match='does not exist'):
        open_bag(tmp_path / 'nope')
    with pytest.raises(BagNotFoundError):
        repair_bag(tmp_path / 'nope')


def test_random_bytes_and_empty_directories_are_not_bags(tmp_path: Path) -> None:
    junk = tmp_path / 'junk.bin'
    junk.write_bytes(np.random.default_rng(1).bytes(5000))
    with pytest.raises(NotABagError, match='not a bag'):
        open_bag(junk)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(NotABagError, match='no metadata.yaml'):
        open_bag(tmp_path / 'empty')
    with pytest.raises(NotABagError):
        repair_bag(tmp_path / 'empty')
    # Random bytes where the storage file should be: a corrupt bag, named as such.
    (tmp_path / 'rnd').mkdir()
    (tmp_path / 'rnd' / 'rnd_0.mcap').write_bytes(np.random.default_rng(2).bytes(5000))
    with pytest.raises(CorruptBagError, match='rnd_0.mcap'):
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            open_bag(tmp_path / 'rnd')
    (tmp_path / 'rnd2').mkdir()
    (tmp_path / 'rnd2' / 'rnd2_0.db3').write_bytes(np.random.default_rng(3).bytes(5000))
    with pytest.raises(CorruptBagError, match='rnd2_0.db3'):
        repair_bag(tmp_path / 'rnd2')


def test_ros1_bag_is_named_foreign(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer as Ros1Writer
    from rosbags.typesys import Stores, get_typestore

    ros1 = get_typestore(Stores.ROS1_NOETIC)
    bag1 = tmp_path / 'old.bag'
    with Ros1Writer(bag1) as w:
        conn = w.add_connection('/chatter', 'std_msgs/msg/String', typestore=ros1)
        w.write(
            conn,
            42,
            ros1.serialize_ros1(
                ros1.types['std_msgs/msg/String'](data='hi'), 'std_msgs/msg/String'
            ),
        )
    with pytest.raises(ForeignBagError, match=r'ROS 1 bag.*rosbags-convert'):
        open_bag(bag1)
    with pytest.raises(ForeignBagError, match='ROS 1'):
        repair_bag(bag1)
    (tmp_path / 'dir').mkdir()
    shutil.copy(bag1, tmp_path / 'dir' / 'old.bag')
    with pytest.raises(ForeignBagError, match='ROS 1'):
        open_bag(tmp_path / 'dir')


def test_bag_from_another_distro_warns_and_reads(tmp_path: Path) -> None:
    path = tmp_path / 'humble'
    write_bag(path, 'sqlite3')
    meta = path / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('ros_distro: kilted', 'ros_distro: humble'))
    with pytest.warns(ForeignBagWarning, match="'humble'"):
        assert same_multiset(read_all(path), expected(sample_messages()))
    meta.write_text(meta.read_text().replace('version: 9', 'version: 10'))
    with pytest.raises(ForeignBagError, match='version 10'):
        open_bag(path)


def test_unknown_message_type(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'w', 'mcap') as w:
        with pytest.raises(UnknownMessageTypeError, match=r"'/thing'.*'qf_msgs/msg/Thing'"):
            w.add_topic('/thing', 'qf_msgs/msg/Thing')
    # A custom type the bag defines is read with the bag's own definition ...
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_KILTED)
    store.register(get_types_from_msg('float64 depth_m\nstring note', 'qf_msgs/msg/Thing'))
    path = tmp_path / 'custom'
    with BagWriter(path, 'sqlite3', typestore=store) as w:
        w.add_topic('/thing', 'qf_msgs/msg/Thing')
        w.write(
            '/thing',
            T0,
            bytes(
                store.serialize_cdr(
                    store.types['qf_msgs/msg/Thing'](depth_m=0.35, note='pipe'),
                    'qf_msgs/msg/Thing',
                )
            ),
        )
    with open_bag(path) as bag:
        (m,) = list(bag.messages())
        decoded = bag.deserialize(m.data, m.msgtype)
        assert (decoded.depth_m, decoded.note) == (0.35, 'pipe')
    # ... but without the definition (older rosbag2 wrote none) it is unknown, by name.
    db = sqlite3.connect(path / 'custom_0.db3')
    db.execute('DELETE FROM message_definitions')
    db.commit()
    db.close()
    with open_bag(path) as bag:
        (m,) = list(bag.messages())
        with pytest.raises(UnknownMessageTypeError, match=r"'/thing'.*'qf_msgs/msg/Thing'"):
            bag.deserialize(m.data, m.msgtype)


def test_missing_topic_is_named(tmp_path: Path) -> None:
    write_bag(tmp_path / 'b', 'mcap')
    with open_bag(tmp_path / 'b') as bag:
        with pytest.raises(MissingTopicError, match=r"'/depth'.*/imu") as info:
            list(bag.messages(['/imu', '/depth']))
        assert info.value.topics == ('/depth',)


def test_existing_bag_is_never_overwritten(tmp_path: Path) -> None:
    write_bag(tmp_path / 'b', 'mcap')
    before = file_digests(tmp_path / 'b')
    with pytest.raises(BagExistsError, match='never overwritten'):
        BagWriter(tmp_path / 'b', 'sqlite3')
    with pytest.raises(BagExistsError, match='exists'):
        repair_bag(tmp_path / 'b', tmp_path / 'b')
    assert file_digests(tmp_path / 'b') == before


def test_unwritable_directory(tmp_path: Path) -> None:
    locked = tmp_path / 'locked'
    locked.mkdir()
    locked.chmod(0o555)
    immutable = False
    if os.geteuid() == 0:  # root ignores permissions; make the directory immutable
        immutable = (
            subprocess.run(['chattr', '+i', str(locked)], capture_output=True).returncode == 0
        )
        if not immutable:
            locked.chmod(0o755)
            pytest.skip('running as root without chattr: no way to lock a directory')
    try:
        with pytest.raises(BagPathError, match='cannot be created'):
            BagWriter(locked / 'bag', 'mcap')
        with pytest.raises(BagPathError):
            BagWriter(locked / 'sub' / 'bag', 'sqlite3')
    finally:
        if immutable:
            subprocess.run(['chattr', '-i', str(locked)], check=True)
        locked.chmod(0o755)
    (tmp_path / 'file').write_text('x')
    with pytest.raises(BagPathError, match='not a directory'):
        BagWriter(tmp_path / 'file' / 'bag', 'mcap')


def test_too_little_free_space(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(InsufficientSpaceError, match='MiB free'):
        BagWriter(tmp_path / 'b', 'mcap', min_free_bytes=2**62)
    assert not (tmp_path / 'b').exists()
    # The disk fills while recording: writing stops while the bag can still be closed.
    w = BagWriter(tmp_path / 'c', 'sqlite3', flush_period_s=0.05, background_flush=False)
    w.add_topic('/imu', T_IMU)
    cdr = bytes(TS.serialize_cdr(child.imu_msg(TS, 0, T0), T_IMU))
    w.write('/imu', T0, cdr)
    monkeypatch.setattr(bag_module, '_free_bytes', lambda path: 1024)
    w.flush()
    with pytest.raises(InsufficientSpaceError, match=str(tmp_path / 'c')):
        w.write('/imu', T0 + 1, cdr)
    summary = w.close()
    assert summary.total_messages == 1
    assert len(read_all(tmp_path / 'c')) == 1


@pytest.mark.parametrize(
    'storage,compression,match',
    [
        ('sqlite3', 'lz4', "'lz4' is not available for storage 'sqlite3'"),
        ('mcap', 'gzip', "'gzip' is not available for storage 'mcap'"),
        ('rosbag1', None, "storage 'rosbag1' is not supported"),
    ],
)
def test_unsupported_storage_or_compression(
    tmp_path: Path, storage: str, compression: str, match: str
) -> None:
    with pytest.raises(BagArgumentError, match=match):
        BagWriter(tmp_path / 'b', storage, compression)
    assert not (tmp_path / 'b').exists()


def test_writer_argument_checks(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'b', 'mcap') as w:
        w.add_topic('/imu', T_IMU, QOS_IMU)
        w.add_topic('/imu', T_IMU)  # idempotent
        with pytest.raises(BagArgumentError, match="'/imu' was added with type"):
            w.add_topic('/imu', T_WRENCH)
        with pytest.raises(BagArgumentError, match="topic '/x' was not added"):
            w.write('/x', T0, b'\x00\x01\x00\x00')
        with pytest.raises(BagArgumentError, match='timestamp_ns'):
            w.write('/imu', -1, b'\x00\x01\x00\x00')
        with pytest.raises(BagArgumentError, match='QoS'):
            w.add_topic('/bad', T_IMU, 'reliability: [')
        with pytest.raises(BagArgumentError, match="'relaible'"):
            w.add_topic('/bad', T_IMU, QOS_IMU.replace('best_effort', 'relaible'))
    with open_bag(tmp_path / 'b') as bag:
        assert set(bag.topics) == {'/imu'} and bag.message_count == 0
    with pytest.raises(BagWriteError, match='closed'):
        w.write('/imu', T0, b'')
