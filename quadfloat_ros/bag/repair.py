# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Repair of rosbag2 bags left behind by a crash or a full disk.

From the libraries: ``mcap``'s ``StreamReader`` reads an MCAP file without its summary,
``breakup_chunk`` checks a chunk's CRC, ``mcap.Writer`` writes the rebuilt file; the
SQLite recovery is :mod:`.sqlite`'s.  Ours, because no library does it (``ros2 bag
reindex`` rebuilds only metadata.yaml): :class:`McapScanner` goes on past a chunk that
fails its CRC and keeps the readable start of a torn final chunk; :func:`repair_bag`
rebuilds what is damaged, and metadata.yaml from what the storage holds (keeping topics
only the provisional metadata knew).  A healthy bag is left untouched.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
import io
from pathlib import Path
import shutil
import struct
from types import MappingProxyType
from typing import Any

import lz4.frame
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from . import errors as err
from . import metadata as md
from . import sqlite
from .inspect import BagDirState, inspect_bag_dir, read_storage
from .writer import DEFAULT_CHUNK_SIZE, McapStorage, create_bag_dir, zstd

_TMP = '.repair-tmp'


class McapScanner:
    """Read an MCAP file front to back, tolerating a missing summary and a torn end:
    after :meth:`records` (damage never raises), ``problems`` lists what is wrong,
    ``dropped`` what lost data, ``compression`` is the first chunk's."""

    def __init__(self, path: str | Path) -> None:
        self.path, self.profile = Path(path), ''
        self.compression: str | None = None
        self.problems: list[str] = []
        self.dropped: list[str] = []
        self._channels: set[int] = set()

    def _drop(self, what: str) -> None:
        self.problems.append(what)
        self.dropped.append(what)

    def _keep(self, rec: McapRecord) -> McapRecord:
        if isinstance(rec, Channel):
            self._channels.add(rec.id)
        return rec

    def records(self) -> Iterator[McapRecord]:
        """Schemas, channels, messages and metadata in file order."""
        size, good = self.path.stat().st_size, 0
        if size == 0:
            self.problems.append(f'{self.path.name} is empty (the writer died at once)')
            return
        kept = (Schema, Channel, Message, Metadata)
        with open(self.path, 'rb') as f:
            try:
                for rec in StreamReader(f, emit_chunks=True, record_size_limit=size).records:
                    if isinstance(rec, DataEnd):
                        return
                    if isinstance(rec, Header):
                        self.profile = rec.profile
                    if isinstance(rec, Chunk):
                        yield from map(self._keep, self._chunk(rec, good))
                    elif isinstance(rec, kept):
                        yield self._keep(rec)
                    good = f.tell()
            except Exception as exc:
                if good == 0:
                    return self._drop(
                        f'{self.path.name} does not start with an MCAP magic and header '
                        f'({exc.__class__.__name__}: {exc})'
                    )
            if good == size:
                return self.problems.append(
                    f'file ends at byte {size} without a summary or footer (the writer did '
                    f'not close it)'
                )
            f.seek(good)
            yield from self._torn(f.read(), good)

    def _chunk(self, chunk: Chunk, pos: int) -> list[McapRecord]:
        if self.compression is None:
            self.compression = chunk.compression
        try:
            return breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:
            self._drop(
                f'chunk at byte {pos} fails its CRC check or does not decompress ({exc}); '
                f'its messages were dropped'
            )
            return []

    def _torn(self, tail: bytes, pos: int) -> Iterator[McapRecord]:
        kept: list[McapRecord] = []
        if tail[:1] == bytes([Opcode.CHUNK]):
            try:  # mcap's parser returns what there is of the data
                chunk = Chunk.read(ReadDataStream(io.BytesIO(tail[9:])))
                raw, end = chunk.data, 0
                if chunk.compression == 'zstd':  # as much as decodes (a zstd block only whole)
                    raw = bytes(zstd.ZstdDecompressor().decompress(raw))
                elif chunk.compression == 'lz4':
                    raw = bytes(lz4.frame.LZ4FrameDecompressor().decompress(raw))
                elif chunk.compression:
                    raise ValueError(f'unknown compression {chunk.compression!r}')
                while end + 9 <= len(raw) and (
                    n := end + 9 + struct.unpack_from('<Q', raw, end + 1)[0]
                ) <= len(raw):
                    end = n  # whole records only
                for r in breakup_chunk(Chunk('', raw[:end], 0, 0, 0, end)):
                    if isinstance(r, Message) and (
                        r.channel_id not in self._channels
                        or not chunk.message_start_time <= r.log_time <= chunk.message_end_time
                    ):
                        break  # implausible: stop at the first such record
                    kept.append(self._keep(r))
            except Exception:
                kept = []
        self._drop(
            f'torn final record at byte {pos} ({len(tail)} bytes; '
            f'{sum(isinstance(r, Message) for r in kept)} messages of its readable prefix kept)'
        )
        yield from kept


@dataclass(frozen=True)
class RepairReport:
    """Result of :func:`repair_bag`."""

    source: Path
    path: Path
    storage: str
    was_healthy: bool
    changed: bool
    messages_per_topic: Mapping[str, int]
    total_messages: int
    problems: tuple[str, ...]
    actions: tuple[str, ...]
    dropped: tuple[str, ...]

    def text(self) -> str:
        """The report ``quadfloat bag repair`` prints."""
        head = (
            'healthy, nothing to do'
            if self.was_healthy and not self.changed
            else 'repaired in place'
            if self.path == self.source
            else f'repaired into {self.path}'
        )
        return '\n'.join(
            [f'{self.source}: {head}', f'  storage {self.storage}, {self.total_messages} messages']
            + [f'  {topic}: {n}' for topic, n in sorted(self.messages_per_topic.items())]
            + [f'  problem: {p}' for p in self.problems]
            + [f'  done: {a}' for a in self.actions]
            + [f'  dropped: {d}' for d in self.dropped]
        )


def _scan_mcap(src: Path, sink: McapStorage | None = None) -> md.StorageFile:
    """Scan one MCAP file; with ``sink``, copy every intact record into it."""
    r, scanner = md.StorageFile(src.name), McapScanner(src)
    schemas: dict[int, Schema] = {}
    topics: dict[int, md.TopicRecord] = {}
    new_id: dict[int, int] = {}
    orphans: dict[int, int] = {}
    for item in scanner.records():
        if isinstance(item, Message):
            if (topic := topics.get(item.channel_id)) is None:
                orphans[item.channel_id] = orphans.get(item.channel_id, 0) + 1
                continue
            topic.message_count += 1
            t = item.log_time
            r.start, r.end = (min(r.start, t), max(r.end, t)) if r.count else (t, t)
            r.count += 1
            if sink is not None:
                sink.write(new_id[item.channel_id], t, item.data, item.publish_time, item.sequence)
        elif isinstance(item, Schema):
            schemas.setdefault(item.id, item)
        elif isinstance(item, Metadata) and item.name == 'rosbag2':
            r.embedded = md.parse_yaml(item.metadata.get('serialized_metadata'))
        elif isinstance(item, Channel) and item.id not in topics:
            if (schema := schemas.get(item.schema_id)) is None or not schema.name:
                r.problems.append(f'channel {item.topic!r} has no schema, so its type is unknown')
                continue
            topics[item.id] = md.TopicRecord(
                item.topic,
                schema.name,
                item.message_encoding or 'cdr',
                md.qos_or_empty(item.metadata.get('offered_qos_profiles'), item.topic),
                item.metadata.get('topic_type_hash', ''),
            )
            r.topics.append(topics[item.id])
            if sink is not None:
                sid = sink.add_schema(schema.name, schema.encoding, schema.data)
                new_id[item.id] = sink.add_channel(
                    item.topic, sid, item.message_encoding, dict(item.metadata)
                )
    if scanner.dropped and not scanner.profile and not r.topics:
        raise err.CorruptBagError(
            f'{src}: no MCAP data can be recovered ({"; ".join(scanner.problems)})',
            path=src.parent,
        )
    r.dropped += [
        f'{n} messages of channel id {cid}, whose channel record is missing, in {src.name}'
        for cid, n in orphans.items()
    ] + scanner.dropped
    r.problems += scanner.problems
    r.compression = scanner.compression or ''
    return r


def repair_bag(
    path: str | Path, output: str | Path | None = None, *, typestore: Any = None
) -> RepairReport:
    """Turn a crashed or damaged bag into a complete, valid rosbag2 bag, in place or in
    the new directory ``output``; ``typestore`` defines topics only the provisional
    metadata knows (default ROS 2 Kilted)."""
    state = inspect_bag_dir(src := Path(path))
    if state.file_compressed and state.problems:
        raise err.CorruptBagError(
            f'bag {src} is file-compressed and damaged ({"; ".join(state.problems)}); it '
            f'cannot be repaired automatically',
            path=src,
        )
    target = src if output is None else Path(output)
    if output is not None:
        create_bag_dir(target, 'repair output')
    try:
        return _repair(src, target, state, typestore or md.kilted_typestore())
    except OSError as exc:
        raise err.BagWriteError(f'repairing bag {src} failed: {exc}', path=target) from exc
    finally:
        for stale in [
            *target.glob('.*' + _TMP),
            target / (md.METADATA_FILE + '.tmp'),
            *target.glob('*.db3-shm'),
            *(p for p in target.glob('*.db3-journal') if not p.stat().st_size),
        ]:
            stale.unlink(missing_ok=True)
        if target != src and not (target / md.METADATA_FILE).exists():
            shutil.rmtree(target, ignore_errors=True)  # never leave half a new bag behind


def _scan(f: Path, src: Path, target: Path, storage: str) -> md.StorageFile:
    """What one storage file holds; a crashed SQLite file is first made consistent."""
    if storage == 'mcap':
        r, problem = _scan_mcap(f), ''
        try:
            if (summary := read_storage(f, 'mcap').count) != r.count:
                problem = f'summary counts {summary} messages, file {r.count}'
        except Exception as exc:
            problem = f'the footer or summary is unreadable ({exc.__class__.__name__}: {exc})'
        r.problems += [f'{f.name}: {problem}'] if problem and not r.problems else []
        r.changed = bool(r.problems or r.dropped)
        return r
    db = target / f.name
    for suffix in ('', '-wal', '-journal') if target != src else ():
        if (side := f.with_name(f.name + suffix)).exists():
            shutil.copy2(side, db.with_name(db.name + suffix))
    try:
        return sqlite.recover(db)
    except Exception as exc:
        raise err.CorruptBagError(
            f'{f}: SQLite cannot read it ({exc}); nothing can be recovered automatically',
            path=src,
        ) from exc


def _rewrite_mcap(
    f: Path, r: md.StorageFile, target: Path, text: str, extra: list[md.TopicRecord], store: Any
) -> None:
    """The same scan again, into a fresh file with a new index and summary."""
    (tmp := target / f'.{f.name}{_TMP}').unlink(missing_ok=True)
    sink = McapStorage(tmp, r.compression or None, 'quadfloat_ros repair', DEFAULT_CHUNK_SIZE)
    try:
        _scan_mcap(f, sink)
        for t in extra:
            try:
                definition = md.type_definition(store, t.msgtype, t.name)
            except err.UnknownMessageTypeError:
                definition = ('', '', t.type_hash)
            qos = md.normalize_qos(t.qos, t.name)[1]
            sink.add_topic(t.name, t.msgtype, t.serialization_format, qos, definition)
        sink.close(md.BAG_FORMAT_VERSION, text)
    except BaseException:
        sink.abort()
        raise
    tmp.replace(target / f.name)
    r.actions.append(
        f'rewrote {f.name} with the {r.count} intact messages, a fresh index and summary'
    )


def _repair(src: Path, target: Path, state: BagDirState, store: Any) -> RepairReport:
    files = [] if state.file_compressed else state.files
    results = [_scan(f, src, target, state.storage) for f in files]
    listed = md.topics_from_metadata(state.info or {})  # a file-compressed bag is not scanned
    topics = listed if state.file_compressed else [t for r in results for t in r.topics]
    # Topics only the provisional metadata knows (no message reached the disk) go with
    # the first file; without metadata.yaml, the copy a closed storage file keeps inside
    # still knows custom data, distro and compression.
    extra = [t for t in listed if t.name not in {s.name for s in topics}] if results else []
    for t in extra:
        t.message_count = 0
        topics.append(t)
        results[0].actions.append(
            f'kept topic {t.name!r} from the provisional metadata (no message of it had '
            f'reached the disk)'
        )
        results[0].changed = True
    info = state.info or next((r.embedded for r in results if r.embedded), None) or {}
    merged: dict[tuple[str, str], md.TopicRecord] = {}
    for t in topics:
        if (first := merged.setdefault((t.name, t.msgtype), t)) is not t:
            first.message_count += t.message_count
    custom = {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}
    custom.pop(md.STATE_KEY, None)
    new_info = md.build_metadata(
        storage=state.storage,
        topics=list(merged.values()),
        files=results,
        compression_format=str(info.get('compression_format') or ''),
        compression_mode=str(info.get('compression_mode') or ''),
        custom_data=custom,
        ros_distro=str(info.get('ros_distro') or md.ROS_DISTRO),
    )
    text = md.dump_yaml(new_info)
    for i, (f, r) in enumerate(zip(files, results)):
        if state.storage == 'mcap' and r.changed:
            _rewrite_mcap(f, r, target, text, extra if i == 0 else [], store)
    for f in state.files if target != src else []:
        if not (target / f.name).exists():  # unchanged (SQLite files were copied to recover)
            shutil.copy2(f, target / f.name)
    problems = list(state.problems)
    problems += [p for r in results for p in r.problems if p not in state.problems]
    changed = any(r.changed for r in results)
    actions = [a for r in results for a in r.actions]
    if changed or problems:
        for r in results if state.storage == 'sqlite3' else []:
            sqlite.write_metadata(target / r.name, text)
        md.write_metadata_file(target, new_info, durable=True)
        actions.append('wrote a complete metadata.yaml')
        changed = True
    elif target != src:
        shutil.copy2(src / md.METADATA_FILE, target / md.METADATA_FILE)
    per_topic: dict[str, int] = {}
    for t in merged.values():
        per_topic[t.name] = per_topic.get(t.name, 0) + t.message_count
    return RepairReport(
        source=src,
        path=target,
        storage=state.storage,
        was_healthy=not problems and not changed,
        changed=changed,
        messages_per_topic=MappingProxyType(per_topic),
        total_messages=sum(per_topic.values()),
        problems=tuple(problems),
        actions=tuple(actions),
        dropped=tuple(d for r in results for d in r.dropped),
    )
