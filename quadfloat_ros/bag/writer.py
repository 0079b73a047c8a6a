# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Crash-safe rosbag2 writing: a SIGKILL loses at most about one flush period.

From the libraries: ``mcap.Writer`` writes the MCAP file, and its ``flush()``, closing
the chunk in progress, *is* the crash safety; ``rosbags`` gives definitions, hashes, QoS
format and SQLite schema.  Ours: that flush every ``flush_period_s`` (rosbag2 and rosbags
keep a chunk in memory until it holds 1 MiB), schema and channel records on disk as soon
as a topic is added, a provisional ``metadata.yaml``, SQLite commits, free-space checks.
"""

from __future__ import annotations

from collections.abc import Mapping
import contextlib
from dataclasses import dataclass
import math
import operator
import os
from pathlib import Path
import shutil
import sqlite3
import sys
import threading
import time
from types import MappingProxyType
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.records import Channel, McapRecord, Schema
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from . import errors as err
from . import metadata as md
from .errors import BagArgumentError, BagError, BagWriteError, repair_hint
from .sqlite import SqliteStorage

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

#: Free space below which a bag is not started and recording stops, bytes: room for a
#: few seconds of a busy recording plus the summary written at close.
DEFAULT_MIN_FREE_BYTES = 64 * 2**20
DEFAULT_CHUNK_SIZE = 2**20
_MAX_TIMESTAMP_NS = 2**63 - 1
_STORAGE_ERRORS = (OSError, sqlite3.Error)


def _free_bytes(path: Path) -> int:
    return shutil.disk_usage(path).free


def create_bag_dir(path: Path, what: str, min_free_bytes: int = 0) -> None:
    """Create the new directory ``path`` (``what`` names it in errors), or raise
    :class:`~.errors.BagExistsError`, ``BagPathError`` or ``InsufficientSpaceError``."""
    if path.exists() or path.is_symlink():
        raise err.BagExistsError(
            f'{what} {path} exists already; rosbag2 bags are never overwritten: choose a '
            f'new path or remove the old bag',
            path=path,
        )
    anchor = path.parent
    while not anchor.exists():
        anchor = anchor.parent
    if not anchor.is_dir():
        raise err.BagPathError(
            f'{what} {path} cannot be created: {anchor} is not a directory', path=path
        )
    if (free := _free_bytes(anchor)) < min_free_bytes:
        raise err.InsufficientSpaceError(
            f'{what} {path}: only {free / 2**20:.1f} MiB free on {anchor}, '
            f'{min_free_bytes / 2**20:.1f} MiB required (min_free_bytes)',
            path=path,
        )
    try:
        path.mkdir(parents=True)
    except OSError as exc:
        raise err.BagPathError(
            f'{what} {path} cannot be created: {exc.strerror or exc}', path=path
        ) from exc


class McapStorage:
    """One rosbag2 MCAP file written by ``mcap.Writer`` (not thread safe); ``write`` and
    ``flush`` *are* ``mcap.Writer.add_message`` and ``flush`` (no wrapper on the hot path)."""

    def __init__(self, path: Path, compression: str | None, library: str, chunk_size: int) -> None:
        self._file = open(path, 'xb')
        kind = CompressionType[(compression or 'none').upper()]
        self._mcap = McapWriter(self._file, chunk_size=chunk_size, compression=kind)
        self._mcap.start(profile='ros2', library=library)
        self._file.flush()
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self.write = self._mcap.add_message
        self.flush = self._mcap.flush

    def _ahead(self, record: McapRecord) -> None:
        """Write ``record`` now, between chunks (after closing the open one)."""
        self._mcap.flush()
        builder = RecordBuilder()
        record.write(builder)
        self._file.write(builder.end())
        self._file.flush()

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema once per definition, write it ahead, return its id."""
        if (key := (name, encoding, data)) not in self._schemas:
            sid = self._schemas[key] = self._mcap.register_schema(name, encoding, data)
            self._ahead(Schema(id=sid, data=data, encoding=encoding, name=name))
        return self._schemas[key]

    def add_channel(self, topic: str, schema_id: int, encoding: str, meta: dict[str, str]) -> int:
        cid = self._mcap.register_channel(topic, encoding, schema_id, meta)
        self._ahead(Channel(cid, topic, encoding, meta, schema_id))
        return cid

    def add_topic(
        self, topic: str, msgtype: str, fmt: str, qos_text: str, definition: tuple[str, str, str]
    ) -> int:
        sid = self.add_schema(msgtype, definition[1], definition[0].encode())
        meta = {'offered_qos_profiles': qos_text, 'topic_type_hash': definition[2]}
        return self.add_channel(topic, sid, fmt, meta)

    def close(self, version: int, metadata: str) -> None:
        """Write the rosbag2 metadata record and the summary, fsync, close (the
        signature of rosbags' storage writers)."""
        self._mcap.flush()
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': metadata})
        self._mcap.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()

    def abort(self) -> None:
        """Close the file as it is (what a crash leaves); never raises."""
        with contextlib.suppress(OSError):
            self._file.close()


@dataclass(frozen=True)
class BagSummary:
    """What :meth:`BagWriter.close` reports: rates over the wall time from opening to
    the end of closing, MB/s of the CDR bytes written (``bytes_written``: on disk)."""

    path: Path
    storage: str
    compression: str | None
    message_counts: Mapping[str, int]
    total_messages: int
    start_time_ns: int
    duration_ns: int
    bytes_written: int
    payload_bytes: int
    wall_time_s: float
    write_rate_msgs_per_s: float
    write_rate_mb_per_s: float

    @property
    def duration_s(self) -> float:
        return self.duration_ns * 1e-9


class BagWriter:
    """Write a rosbag2 bag so that a killed process loses at most ~one flush period.

    ``compression``: ``'zstd'`` or ``'lz4'`` chunks (MCAP), ``'zstd'`` messages (SQLite).
    Messages go to the OS every ``flush_period_s`` of wall time (from a thread when none
    comes, with ``background_flush``); below ``min_free_bytes`` free the bag is not
    started, or takes no more.  A context manager; one thread at a time may ``write``.
    """

    def __init__(
        self,
        path: str | Path,
        storage: str = 'mcap',
        compression: str | None = None,
        *,
        flush_period_s: float = 0.5,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        min_free_bytes: int = DEFAULT_MIN_FREE_BYTES,
        typestore: Any = None,
        custom_data: Mapping[str, str] | None = None,
        background_flush: bool = True,
    ) -> None:
        self._compression = md.check_compression(storage, compression)
        self._custom = dict(custom_data or {})
        period_ok = isinstance(flush_period_s, (int, float)) and math.isfinite(flush_period_s)
        for name, bad in (
            ('flush_period_s', not period_ok or flush_period_s <= 0),
            ('chunk_size', type(chunk_size) is not int or chunk_size < 1),
            ('min_free_bytes', type(min_free_bytes) is not int or min_free_bytes < 0),
            ('custom_data', any(type(x) is not str for kv in self._custom.items() for x in kv)),
        ):
            if bad:
                raise BagArgumentError(
                    f'{name} = {locals()[name]!r} is invalid (flush_period_s: s > 0; '
                    f'chunk_size, min_free_bytes: integer bytes >= 1, >= 0; custom_data: '
                    f'str: str)'
                )
        self.path, self.storage = Path(path), storage
        self.flush_period_s, self.min_free_bytes = float(flush_period_s), min_free_bytes
        self._typestore = typestore if typestore is not None else md.kilted_typestore()
        self._file = md.StorageFile(f'{self.path.name}_0{md.STORAGE_SUFFIX[storage]}')
        self._file.start, self._payload = _MAX_TIMESTAMP_NS, 0
        self._topics: dict[str, tuple[Any, md.TopicRecord]] = {}  # storage handle, record
        self._blocked = False  # closed, failed or refused: check before writing
        self._failure: BagError | None = None
        self._refusal: err.InsufficientSpaceError | None = None
        self._summary: BagSummary | None = None
        self._lock, self._stop = threading.Lock(), threading.Event()
        self._t0 = time.monotonic()
        self._flush_due = self._t0 + self.flush_period_s
        create_bag_dir(self.path, 'bag', min_free_bytes)
        file, self._mcap = self.path / self._file.name, storage == 'mcap'
        try:
            if self._mcap:
                library = 'quadfloat_ros bag writer'
                self._storage: McapStorage | SqliteStorage = McapStorage(
                    file, self._compression, library, chunk_size
                )
            else:
                self._storage = SqliteStorage(file)
            self._put = self._storage.write
            self._metadata(provisional=True)
        except _STORAGE_ERRORS as exc:
            shutil.rmtree(self.path, ignore_errors=True)
            raise err.BagPathError(
                f'bag {self.path} cannot be written: {exc}', path=self.path
            ) from exc
        self._thread = threading.Thread(
            target=self._flush_loop, daemon=True, name=f'bag-flush {self.path.name}'
        )
        if background_flush:
            self._thread.start()

    def _metadata(self, provisional: bool) -> dict[str, Any]:
        """The metadata mapping; a provisional one also goes to disk at once."""
        msg_zstd = self.storage == 'sqlite3' and self._compression == 'zstd'
        info = md.build_metadata(
            storage=self.storage,
            topics=self._file.topics,
            files=[self._file],
            compression_format='zstd' if msg_zstd else '',
            compression_mode='message' if msg_zstd else '',
            custom_data={**self._custom, md.STATE_KEY: md.STATE_RECORDING}
            if provisional
            else self._custom,
        )
        if provisional:
            md.write_metadata_file(self.path, info, durable=False)
        return info

    def _check_writable(self) -> None:
        if self._summary is not None:
            raise BagWriteError(f'bag {self.path} is closed', path=self.path)
        if self._failure is not None:
            raise BagWriteError(
                f'bag {self.path} stopped after an earlier write error: {self._failure}',
                path=self.path,
            ) from self._failure
        if self._refusal is not None:
            raise self._refusal

    def _fail(self, exc: BaseException, doing: str) -> BagWriteError:
        name, self._blocked = getattr(exc, 'sqlite_errorname', ''), True
        self._failure = failure = BagWriteError(
            f'bag {self.path}: {doing} failed: {exc}{f" ({name})" if name else ""}; the '
            f'messages flushed before are on disk: free space, then {repair_hint(self.path)}',
            path=self.path,
        )
        failure.__cause__ = exc
        return failure

    def add_topic(self, topic: str, msgtype: str, qos_profiles: Any = '') -> None:
        """Declare a topic (CDR) before writing to it; again with the same type: a no-op.

        ``msgtype``: e.g. ``'sensor_msgs/msg/Imu'``, defined by the typestore;
        ``qos_profiles``: the publishers' offered QoS as rosbag2 YAML (see
        :func:`~.metadata.make_qos_yaml`) or a list of dicts, ``''`` when unknown.
        """
        if not isinstance(topic, str) or not topic.strip():
            raise BagArgumentError(f'topic {topic!r}: must be a non-empty name')
        with self._lock:
            self._check_writable()
            if topic in self._topics:
                if (known := self._topics[topic][1].msgtype) != msgtype:
                    raise BagArgumentError(
                        f'topic {topic!r} was added with type {known!r}; it cannot also '
                        f'carry {msgtype!r}'
                    )
                return
            qos, qos_text = md.normalize_qos(qos_profiles, topic)
            definition = md.type_definition(self._typestore, msgtype, topic)
            record = md.TopicRecord(topic, msgtype, 'cdr', qos, definition[2])
            try:
                handle = self._storage.add_topic(topic, msgtype, 'cdr', qos_text, definition)
                self._topics[topic] = (handle, record)
                self._file.topics.append(record)
                self._metadata(provisional=True)
            except _STORAGE_ERRORS as exc:
                raise self._fail(exc, f'adding topic {topic!r}') from exc

    def write(self, topic: str, timestamp_ns: int, data: bytes | bytearray | memoryview) -> None:
        """Record ``data`` (CDR bytes) on an added ``topic``, received at ``timestamp_ns``
        (ns since the epoch, or sim time)."""
        if type(timestamp_ns) is not int:
            try:
                timestamp_ns = operator.index(timestamp_ns)
            except TypeError:
                raise BagArgumentError(
                    f'topic {topic!r}: timestamp_ns = {timestamp_ns!r} must be an integer '
                    f'number of ns'
                ) from None
        if not 0 <= timestamp_ns <= _MAX_TIMESTAMP_NS:
            raise BagArgumentError(
                f'topic {topic!r}: timestamp_ns = {timestamp_ns} is outside 0..2**63-1'
            )
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise BagArgumentError(
                f'topic {topic!r}: data must be bytes (serialised CDR), got {type(data).__name__}'
            )
        size, file = len(data), self._file
        if self._compression and not self._mcap:
            data = zstd.compress(data)
        with self._lock:
            if self._blocked:
                self._check_writable()
            if (entry := self._topics.get(topic)) is None:
                raise BagArgumentError(
                    f'bag {self.path}: topic {topic!r} was not added; call '
                    f'add_topic({topic!r}, msgtype) first'
                )
            try:  # mcap.Writer.add_message (log and publish time) or rosbags' write
                args = (timestamp_ns, data, timestamp_ns) if self._mcap else (timestamp_ns, data)
                self._put(entry[0], *args)
            except _STORAGE_ERRORS as exc:
                raise self._fail(exc, 'writing') from exc
            entry[1].message_count += 1
            file.start, file.end = min(file.start, timestamp_ns), max(file.end, timestamp_ns)
            file.count, self._payload = file.count + 1, self._payload + size
            if time.monotonic() >= self._flush_due:
                self._flush_locked()

    def flush(self) -> None:
        """Hand every message written so far to the operating system now."""
        with self._lock:
            if self._summary is None:
                self._check_writable()
                self._flush_locked()

    def _flush_locked(self) -> None:
        try:
            self._storage.flush()
        except _STORAGE_ERRORS as exc:
            raise self._fail(exc, 'flushing') from exc
        self._flush_due = time.monotonic() + self.flush_period_s
        with contextlib.suppress(OSError):
            if (free := _free_bytes(self.path)) < self.min_free_bytes and not self._refusal:
                self._blocked = True
                self._refusal = err.InsufficientSpaceError(
                    f'bag {self.path}: free space fell to {free / 2**20:.1f} MiB, below '
                    f'min_free_bytes ({self.min_free_bytes / 2**20:.1f} MiB); recording '
                    f'stopped so the bag can still be closed properly',
                    path=self.path,
                )

    def _flush_loop(self) -> None:
        while not self._stop.wait(max(self._flush_due - time.monotonic(), 0.01)):
            with self._lock:
                if self._summary is not None or self._failure is not None:
                    return
                if time.monotonic() >= self._flush_due:
                    try:
                        self._flush_locked()
                    except BagWriteError:
                        return  # kept in self._failure; the next call raises it

    @property
    def message_counts(self) -> Mapping[str, int]:
        """Messages written so far per topic."""
        return MappingProxyType({t.name: t.message_count for t in self._file.topics})

    def close(self) -> BagSummary:
        """Finish the bag (last chunk, summary, metadata) and return its summary (again
        on a second call); a :class:`~.errors.BagWriteError` when that fails or an
        earlier write error left the bag incomplete."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join()
        with self._lock:
            if self._summary is not None:
                return self._summary
            if self._failure is not None:
                self._storage.abort()
                raise BagWriteError(
                    f'bag {self.path} is incomplete after a write error '
                    f'({self._failure.__cause__}); free space, then {repair_hint(self.path)}',
                    path=self.path,
                ) from self._failure
            info = self._metadata(provisional=False)
            try:
                self._storage.close(md.BAG_FORMAT_VERSION, md.dump_yaml(info))
                md.write_metadata_file(self.path, info, durable=True)
            except _STORAGE_ERRORS as exc:
                self._storage.abort()
                raise self._fail(exc, 'closing') from exc
            wall, n, self._blocked = max(time.monotonic() - self._t0, 1e-9), self._file.count, True
            self._summary = BagSummary(
                path=self.path,
                storage=self.storage,
                compression=self._compression,
                message_counts=self.message_counts,
                total_messages=n,
                start_time_ns=self._file.start if n else 0,
                duration_ns=self._file.end - self._file.start if n else 0,
                bytes_written=sum(p.stat().st_size for p in self.path.iterdir() if p.is_file()),
                payload_bytes=self._payload,
                wall_time_s=wall,
                write_rate_msgs_per_s=n / wall,
                write_rate_mb_per_s=self._payload / wall / 1e6,
            )
            return self._summary

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        """Close the bag; when the body raised, close it anyway and let that propagate."""
        try:
            self.close()
        except BagError:
            if exc_type is None:
                raise
