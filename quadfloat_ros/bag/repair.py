# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Diagnose and repair rosbag2 bags left behind by a crash or a full disk.

From the libraries: ``mcap``'s ``StreamReader`` reads an MCAP file front to back
without its summary, ``breakup_chunk`` decompresses a chunk and checks its CRC,
``make_reader`` reads the summary, ``mcap.Writer`` (through
:class:`~.writer.McapStorage`) writes the rebuilt file; SQLite itself replays a
write-ahead log or rolls back a hot journal when a crashed file is opened read-write,
and ``rosbags``' ``Sqlite3Reader`` reads a consistent file's topics and counts.

Ours, because no library does it (``ros2 bag reindex`` rebuilds only metadata.yaml):
:func:`inspect_bag_dir`, cheap checks (metadata, footers, side files, counts) that
tell the reader whether a bag needs repair; :class:`McapScanner`, which goes on past
a chunk that fails its CRC (dropping that chunk alone; ``StreamReader`` stops at the
first error) and salvages the readable start of a torn final chunk; copying the
readable rows out of a damaged SQLite file (the original is kept); and
:func:`repair_bag`, which rebuilds the storage when anything is wrong and
metadata.yaml (and the copy inside the storage) from what the storage holds, keeping
topics only the provisional metadata knew with a count of 0.  A healthy bag is left
untouched.  No rclpy import.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
import io
from pathlib import Path, PurePath
import shutil
import sqlite3
import struct
from types import MappingProxyType
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
import yaml

from .errors import (
    BagArgumentError,
    BagExistsError,
    BagNotFoundError,
    BagPathError,
    BagWriteError,
    CorruptBagError,
    ForeignBagError,
    NotABagError,
    UnknownMessageTypeError,
)
from .metadata import (
    BAG_FORMAT_VERSION,
    METADATA_FILE,
    ROS_DISTRO,
    STATE_KEY,
    STATE_RECORDING,
    STORAGE_SUFFIX,
    FileRecord,
    TopicRecord,
    build_metadata,
    kilted_typestore,
    normalize_qos,
    read_metadata_file,
    serialized_metadata,
    topics_from_metadata,
    type_definition,
    write_metadata_file,
)
from .writer import McapStorage

PathLike = str | Path
_MAGICS = {b'\x89MCAP0\r\n': 'mcap', b'SQLite format 3\x00': 'sqlite3', b'#ROSBAG V': 'ros1'}
_TMP = '.repair-tmp'


def sniff_file(path: Path) -> str:
    """Say what a file is from its first bytes: ``mcap``, ``sqlite3``, ``ros1``, ``unknown``."""
    try:
        with open(path, 'rb') as f:
            head = f.read(16)
    except OSError:
        return 'unknown'
    return next((kind for magic, kind in _MAGICS.items() if head.startswith(magic)), 'unknown')


# ----------------------------------------------------------------------------- MCAP
class McapScanner:
    """Read an MCAP file front to back, tolerating a missing summary and a torn end.

    Iterate :meth:`records` (``mcap.records`` objects); afterwards ``problems`` lists
    what is wrong, ``dropped`` the part of it that lost data, ``compression`` is the
    chunk compression met first.
    """

    def __init__(self, path: PathLike) -> None:
        """Remember the ``.mcap`` file to scan."""
        self.path, self.profile, self.compression = Path(path), '', None
        self.problems: list[str] = []
        self.dropped: list[str] = []

    def _drop(self, what: str) -> None:
        self.problems.append(what)
        self.dropped.append(what)

    def records(self) -> Iterator[McapRecord]:
        """Yield schemas, channels, messages and metadata in file order; damage never
        raises (see ``problems``).

        :raises OSError: the file cannot be read.
        """
        size, good, channels = self.path.stat().st_size, 0, set()  # type: ignore[var-annotated]
        if size == 0:
            self.problems.append(f'{self.path.name} is empty (the writer died at once)')
            return
        with open(self.path, 'rb') as f:
            try:
                for rec in StreamReader(f, emit_chunks=True, record_size_limit=size).records:
                    if isinstance(rec, Header):
                        self.profile = rec.profile
                    elif isinstance(rec, DataEnd):
                        return
                    elif isinstance(rec, Chunk):
                        yield from self._chunk(rec, good, channels)
                    elif isinstance(rec, (Schema, Channel, Message, Metadata)):
                        channels.update([rec.id] if isinstance(rec, Channel) else [])
                        yield rec
                    good = f.tell()
            except Exception as exc:
                if good == 0:
                    return self._drop(
                        f'{self.path.name} does not start with an MCAP magic '
                        f'and header ({exc.__class__.__name__}: {exc})'
                    )
            if good == size:
                self.problems.append(
                    f'file ends at byte {size} without a summary or footer '
                    f'(the writer did not close it)'
                )
                return
            f.seek(good)
            yield from self._torn(f.read(), good, channels)

    def _chunk(self, chunk: Chunk, pos: int, channels: set[int]) -> Iterator[McapRecord]:
        self.compression = chunk.compression if self.compression is None else self.compression
        try:
            records = breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:
            return self._drop(
                f'chunk at byte {pos} fails its CRC check or does not '
                f'decompress ({exc}); its messages were dropped'
            )
        channels.update(r.id for r in records if isinstance(r, Channel))
        yield from records

    def _torn(self, tail: bytes, pos: int, channels: set[int]) -> Iterator[McapRecord]:
        kept: list[McapRecord] = []
        if tail[:1] == bytes([Opcode.CHUNK]):
            try:  # mcap's parser returns what there is of the data
                chunk = Chunk.read(ReadDataStream(io.BytesIO(tail[9:])))
                raw = _decompress_prefix(chunk.compression, chunk.data)
                end = 0  # whole records only
                while end + 9 <= len(raw) and (
                    n := end + 9 + struct.unpack_from('<Q', raw, end + 1)[0]
                ) <= len(raw):
                    end = n
                for r in breakup_chunk(Chunk('', raw[:end], 0, 0, 0, end)):
                    channels.update([r.id] if isinstance(r, Channel) else [])
                    if isinstance(r, Message) and (
                        r.channel_id not in channels
                        or not (chunk.message_start_time <= r.log_time <= chunk.message_end_time)
                    ):
                        break  # implausible: stop at the first such record
                    kept.append(r)
            except Exception:
                kept = []
        self._drop(
            f'torn final record at byte {pos} ({len(tail)} bytes; '
            f'{sum(isinstance(r, Message) for r in kept)} messages of its readable '
            f'prefix kept)'
        )
        yield from kept


def _decompress_prefix(compression: str, data: bytes) -> bytes:
    """As much of a truncated chunk as decodes (a zstd block decodes only whole)."""
    try:
        if compression == 'zstd':
            from .writer import zstd

            return bytes(zstd.ZstdDecompressor().decompress(data))
        if compression == 'lz4':
            import lz4.frame

            return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data))
    except Exception:
        return b''
    return b'' if compression else data


def mcap_summary(path: Path) -> tuple[Any, str]:
    """``(summary, '')`` of a closed MCAP file (``make_reader``), or ``(None, why not)``."""
    from mcap.reader import make_reader

    try:
        with open(path, 'rb') as f:
            f.seek(-8, io.SEEK_END)
            if f.read(8) != b'\x89MCAP0\r\n':
                return None, 'no closing magic (the writer did not finish the file)'
            f.seek(0)
            summary = make_reader(f).get_summary()
    except Exception as exc:
        return None, f'the footer or summary is unreadable ({exc.__class__.__name__}: {exc})'
    ok = summary is not None and summary.statistics is not None
    return (summary, '') if ok else (None, 'the file has no summary with statistics')


def _mcap_summary_counts(path: Path) -> tuple[dict[str, int] | None, str]:
    summary, problem = mcap_summary(path)
    counts: dict[str, int] = {}
    for cid, n in summary.statistics.channel_message_counts.items() if summary else ():
        topic = summary.channels[cid].topic if cid in summary.channels else f'#{cid}'
        counts[topic] = counts.get(topic, 0) + n
    return (counts if summary else None), problem


# ----------------------------------------------------------------------------- SQLite
def _side_files(db: Path) -> dict[str, int]:
    """Non-empty ``-wal`` / ``-journal`` beside ``db``: it was not closed."""
    sides = {s: db.with_name(db.name + s) for s in ('-wal', '-journal')}
    return {s: p.stat().st_size for s, p in sides.items() if p.exists() and p.stat().st_size}


def _read_sqlite(db: Path, r: _FileResult) -> None:
    """Topics with counts, time span and embedded metadata of a consistent file, read
    by rosbags' storage reader (it opens the file ``immutable``)."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    reader = Sqlite3Reader(db)
    reader.open()
    try:
        r.topics += [
            TopicRecord(
                c.topic,
                c.msgtype,
                c.ext.serialization_format,
                [dict(q) for q in dump_qos_v9(c.ext.offered_qos_profiles)],
                c.digest,
                c.msgcount,
            )
            for c in reader.connections
        ]
        m = reader.metadata
        r.count, r.start, r.end = m.message_count, m.start_time, m.end_time - 1
        if 'metadata' in {
            t
            for (t,) in reader.dbconn.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }:
            r.embedded = _parse_yaml(
                next(
                    iter(
                        reader.dbconn.execute(
                            'SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1'
                        )
                    ),
                    (None,),
                )[0]
            )
    finally:
        reader.close()


def _salvage_sqlite(db: Path, r: _FileResult) -> None:
    """Copy every readable row of a damaged database into a fresh file, then swap."""
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

    fresh = db.with_name(db.name + '.salvage')
    fresh.unlink(missing_ok=True)
    src = sqlite3.connect(f'file:{db}?mode=ro', uri=True, isolation_level=None)
    dst = sqlite3.connect(str(fresh), isolation_level=None)
    copied = last = 0
    try:
        dst.executescript(f'BEGIN; {Sqlite3Writer.SQLITE_SCHEMA}; DELETE FROM schema;')
        for table, cols in (('schema', 2), ('topics', 6), ('message_definitions', 5)):
            try:
                rows = [row[:cols] for row in src.execute(f'SELECT * FROM {table}')]
            except sqlite3.DatabaseError as exc:
                r.problems.append(f'table {table} unreadable ({exc}); dropped')
                continue
            dst.executemany(f'INSERT INTO {table} VALUES ({", ".join("?" * cols)})', rows)
        query = (
            'SELECT id, topic_id, timestamp, data FROM messages WHERE id > ? ORDER BY id '
            'LIMIT 1000'
        )
        while True:
            try:
                rows = src.execute(query, (last,)).fetchall()
            except sqlite3.DatabaseError as exc:
                for gap in (16, 256, 4096, 65536, 2**20, 2**24):  # jump over damaged pages
                    try:
                        rows = src.execute(query, (last + gap,)).fetchall()
                    except sqlite3.DatabaseError:
                        continue
                    r.problems.append(
                        f'messages with row ids {last + 1} to {last + gap} '
                        f'skipped: unreadable ({exc})'
                    )
                    break
                else:
                    r.problems.append(
                        f'messages after row id {last} unreadable ({exc}); the '
                        f'rest of the table was dropped'
                    )
                    break
            if not rows:
                break
            dst.executemany('INSERT INTO messages VALUES (?, ?, ?, ?)', rows)
            copied, last = copied + len(rows), rows[-1][0]
        dst.execute('COMMIT')
        topics = dst.execute('SELECT COUNT(*) FROM topics').fetchone()[0]
    finally:
        src.close()
        dst.close()
    if not copied and not topics:
        fresh.unlink()
        raise sqlite3.DatabaseError(
            f'no row is readable ({"; ".join(r.problems)}); the file was left untouched'
        )
    damaged = db.with_name(db.name + '.damaged')  # kept: sqlite3's .recover may get more
    db.replace(damaged)
    fresh.replace(db)
    for suffix in ('-wal', '-shm', '-journal'):
        db.with_name(db.name + suffix).unlink(missing_ok=True)
    r.actions.append(
        f'copied {copied} readable messages into a fresh database; the damaged '
        f'original is kept as {damaged.name}'
    )


def _recover_sqlite(db: Path, r: _FileResult) -> None:
    """Bring a crashed SQLite file into a consistent one-file state in place."""
    side = _side_files(db)
    r.actions += (
        [
            f'replayed the write-ahead log ({side["-wal"]} bytes); an uncommitted '
            f'tail, if any, was discarded by SQLite'
        ]
        if '-wal' in side
        else []
    )
    r.actions += (
        [f'rolled back the hot journal ({side["-journal"]} bytes) of an interrupted transaction']
        if '-journal' in side
        else []
    )
    if sniff_file(db) != 'sqlite3':
        raise sqlite3.DatabaseError('file is not a database')
    conn = sqlite3.connect(str(db), isolation_level=None)
    try:  # the first read runs SQLite's own recovery (WAL replay / journal rollback)
        try:
            rows = conn.execute('PRAGMA integrity_check').fetchall()
            bad = [] if rows == [('ok',)] else [str(row[0]) for row in rows[:5]]
        except sqlite3.DatabaseError as exc:  # e.g. a truncated file: "malformed"
            bad = [str(exc)]
        if not bad and (side or conn.execute('PRAGMA journal_mode').fetchone()[0] != 'delete'):
            conn.executescript('PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode=DELETE;')
            r.changed = True
    finally:
        conn.close()
    r.changed = r.changed or bool(side)
    if bad:
        r.problems.append(f'database integrity check failed: {"; ".join(bad)}')
        _salvage_sqlite(db, r)
        r.changed = True
    r.dropped += r.problems


# ----------------------------------------------------------------------------- inspection
@dataclass
class BagDirState:
    """What :func:`inspect_bag_dir` found; ``healthy``: no problem (as far as cheap
    checks can tell)."""

    path: Path
    storage: str
    files: list[Path]
    info: dict[str, Any] | None
    problems: list[str] = field(default_factory=list)
    file_compressed: bool = False

    @property
    def healthy(self) -> bool:
        """True when no problem was found."""
        return not self.problems


def inspect_bag_dir(path: Path) -> BagDirState:
    """Identify a bag directory and list its problems (cheap checks, nothing written).

    :raises BagNotFoundError: ``path`` does not exist.
    :raises NotABagError: not a directory, or neither metadata nor storage files in it.
    :raises ForeignBagError: a ROS 1 bag, an unknown storage plugin, a newer version.
    :raises CorruptBagError: MCAP and SQLite files mixed, with no metadata to choose.
    """
    if not path.exists():
        raise BagNotFoundError(f'bag {path} does not exist', path=path)
    if not path.is_dir():
        if sniff_file(path) == 'ros1':
            raise ForeignBagError(
                f'{path} is a ROS 1 bag (ROS 1 serialisation and message '
                f'definitions), not a ROS 2 bag; convert it with '
                f'`rosbags-convert --src {path} --dst <new dir>`',
                path=path,
            )
        raise NotABagError(
            f'{path} is not a bag: a rosbag2 bag is a directory with '
            f'metadata.yaml and storage files',
            path=path,
        )
    info, meta_problem = read_metadata_file(path)
    state = BagDirState(path, '', [], info, [meta_problem] if meta_problem else [])
    if info is not None:
        version, state.storage = info.get('version'), str(info.get('storage_identifier') or '')
        if isinstance(version, int) and version > BAG_FORMAT_VERSION:
            raise ForeignBagError(
                f'bag {path}: metadata version {version} is newer than '
                f'this reader supports ({BAG_FORMAT_VERSION})',
                path=path,
            )
        if state.storage and state.storage not in STORAGE_SUFFIX:
            raise ForeignBagError(
                f'bag {path}: storage plugin {state.storage!r} is not '
                f'supported (only mcap and sqlite3)',
                path=path,
            )
        if isinstance(names := info.get('relative_file_paths'), list) and names:
            files = [path / PurePath(str(n)).name for n in names]
            state.file_compressed = str(info.get('compression_mode') or '').lower() == 'file'
            if missing := [f.name for f in files if not f.is_file()]:
                state.problems.append(f'metadata.yaml lists missing storage file(s) {missing}')
            state.files = [f for f in files if f.is_file()]
        if (info.get('custom_data') or {}).get(STATE_KEY) == STATE_RECORDING:
            state.problems.append(
                'metadata.yaml is provisional: the recording was never '
                'closed (the writer crashed or was killed)'
            )
    if not state.files:
        mcaps, dbs = (
            sorted(p for p in path.glob(f'*{s}') if p.is_file()) for s in ('.mcap', '.db3')
        )
        if mcaps and dbs:
            raise CorruptBagError(
                f'bag {path} mixes MCAP and SQLite files and has no '
                f'metadata.yaml that says which to use',
                path=path,
            )
        state.files = mcaps or dbs
        state.storage = state.storage or ('mcap' if mcaps else 'sqlite3' if dbs else '')
    if not state.files:
        if ros1 := [p.name for p in sorted(path.glob('*.bag')) if sniff_file(p) == 'ros1']:
            raise ForeignBagError(
                f'{path} holds ROS 1 bag file(s) {ros1}, not a ROS 2 bag; '
                f'convert with `rosbags-convert --src {path / ros1[0]} '
                f'--dst <new dir>`',
                path=path,
            )
        if info is None:
            raise NotABagError(
                f'{path} is not a rosbag2 bag: no metadata.yaml and no .mcap or .db3 storage file',
                path=path,
            )
        state.problems.append('no storage file is present')
    state.storage = state.storage or 'sqlite3'
    if not state.file_compressed:
        _check_storage(state)
    return state


def _check_storage(state: BagDirState) -> None:
    """Cheap storage checks: footers, side files, counts against metadata."""
    counts: dict[str, int] = {}
    for f in state.files:
        per: dict[str, int] | None = None
        if (kind := sniff_file(f)) != state.storage:
            problem = f'not a {state.storage} file (its first bytes say {kind})'
        elif state.storage == 'mcap':
            per, problem = _mcap_summary_counts(f)
        elif side := _side_files(f):
            problem = (
                'it has a '
                + ' and a '.join(f'{k[1:]} of {v} bytes' for k, v in side.items())
                + ' (the writer did not close it)'
            )
        else:
            r = _FileResult(f.name)
            try:
                _read_sqlite(f, r)
                per, problem = {t.name: t.message_count for t in r.topics}, ''
            except Exception as exc:
                problem = f'it is unreadable: {exc}'
        if per is None:
            state.problems.append(f'{f.name}: {problem}')
            continue
        for topic, n in per.items():
            counts[topic] = counts.get(topic, 0) + n
    listed = {t.name: t.message_count for t in topics_from_metadata(state.info or {})}
    if (
        state.info is not None
        and not state.problems
        and (
            state.info.get('message_count') != sum(counts.values())
            or any(listed.get(t, 0) != n for t, n in counts.items())
        )
    ):
        state.problems.append(
            f'metadata.yaml is stale: it counts '
            f'{state.info.get("message_count")} messages, the storage holds '
            f'{sum(counts.values())} ({counts})'
        )


# ----------------------------------------------------------------------------- repair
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
        """Return the report for ``quadfloat bag repair``."""
        head = (
            f'{self.source}: healthy, nothing to do'
            if self.was_healthy and not self.changed
            else f'{self.source}: repaired in place'
            if self.path == self.source
            else f'{self.source}: repaired into {self.path}'
        )
        return '\n'.join(
            [head, f'  storage {self.storage}, {self.total_messages} messages']
            + [f'  {topic}: {n}' for topic, n in sorted(self.messages_per_topic.items())]
            + [f'  problem: {p}' for p in self.problems]
            + [f'  done: {a}' for a in self.actions]
            + [f'  dropped: {d}' for d in self.dropped]
        )


@dataclass
class _FileResult:
    name: str
    topics: list[TopicRecord] = field(default_factory=list)
    start: int = 0
    end: int = 0
    count: int = 0
    problems: list[str] = field(default_factory=list)
    actions: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    changed: bool = False
    embedded: dict[str, Any] | None = None
    compression: str = ''


def _parse_yaml(text: str | None) -> dict[str, Any] | None:
    try:
        info = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        return None
    return info if isinstance(info, dict) else None


def _qos(text: Any, topic: str) -> list[dict[str, Any]]:
    try:
        return normalize_qos(text or '', topic)[0]
    except BagArgumentError:
        return []


def _scan_mcap(src: Path, sink: McapStorage | None = None) -> _FileResult:
    """Scan one MCAP file; with ``sink``, copy every intact record into it."""
    r, scanner = _FileResult(src.name), McapScanner(src)
    schemas: dict[int, Schema] = {}
    topics: dict[int, TopicRecord] = {}
    new_id: dict[int, int] = {}
    orphans: dict[int, int] = {}
    for item in scanner.records():
        if isinstance(item, Message):
            if (topic := topics.get(item.channel_id)) is None:
                orphans[item.channel_id] = orphans.get(item.channel_id, 0) + 1
                continue
            topic.message_count += 1
            r.start, r.end = (
                (min(r.start, item.log_time), max(r.end, item.log_time))
                if r.count
                else (item.log_time, item.log_time)
            )
            r.count += 1
            if sink is not None:
                sink.write(
                    new_id[item.channel_id],
                    item.log_time,
                    item.data,
                    item.publish_time,
                    item.sequence,
                )
        elif isinstance(item, Schema):
            schemas.setdefault(item.id, item)
        elif isinstance(item, Metadata) and item.name == 'rosbag2':
            r.embedded = _parse_yaml(item.metadata.get('serialized_metadata'))
        elif isinstance(item, Channel) and item.id not in topics:
            if (schema := schemas.get(item.schema_id)) is None or not schema.name:
                r.problems.append(f'channel {item.topic!r} has no schema, so its type is unknown')
                continue
            topics[item.id] = TopicRecord(
                item.topic,
                schema.name,
                item.message_encoding or 'cdr',
                _qos(item.metadata.get('offered_qos_profiles'), item.topic),
                item.metadata.get('topic_type_hash', ''),
            )
            r.topics.append(topics[item.id])
            if sink is not None:
                new_id[item.id] = sink.add_channel(
                    item.topic,
                    sink.add_schema(schema.name, schema.encoding, schema.data),
                    item.message_encoding,
                    dict(item.metadata),
                )
    if scanner.dropped and not scanner.profile and not r.topics:
        raise CorruptBagError(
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


def _prepare_output(src: Path, output: PathLike | None) -> Path:
    if output is None:
        return src
    if (out := Path(output)).exists() or out.is_symlink():
        raise BagExistsError(
            f'repair output {out} exists already; bags are never overwritten: choose a new path',
            path=out,
        )
    try:
        out.mkdir(parents=True)
    except OSError as exc:
        raise BagPathError(f'repair output {out} cannot be created: {exc}', path=out) from exc
    return out


def repair_bag(
    path: PathLike, output: PathLike | None = None, *, typestore: Any = None
) -> RepairReport:
    """Turn a crashed or damaged bag into a complete, valid rosbag2 bag.

    :param path: the bag directory.
    :param output: a new directory for the repaired bag; ``None`` repairs in place.
    :param typestore: typestore for topics only the provisional metadata knows
        (default: ROS 2 Kilted).
    :return: what was found, done and dropped, and the messages per topic.
    :raises BagError: a missing path, not a bag, a ROS 1 or unsupported bag, nothing
        recoverable (:class:`~.errors.CorruptBagError`), an existing ``output``, a
        failed write (:class:`~.errors.BagWriteError`).
    """
    state = inspect_bag_dir(src := Path(path))
    if state.file_compressed and state.problems:
        raise CorruptBagError(
            f'bag {src} is file-compressed and damaged '
            f'({"; ".join(state.problems)}); it cannot be repaired '
            f'automatically',
            path=src,
        )
    target = _prepare_output(src, output)
    try:
        return _repair(
            src, target, state, typestore if typestore is not None else kilted_typestore()
        )
    except OSError as exc:
        raise BagWriteError(f'repairing bag {src} failed: {exc}', path=target) from exc
    finally:
        for stale in [
            *target.glob('.*' + _TMP),
            target / (METADATA_FILE + '.tmp'),
            *target.glob('*.db3-shm'),
            *(p for p in target.glob('*.db3-journal') if not p.stat().st_size),
        ]:
            stale.unlink(missing_ok=True)
        if target != src and not (target / METADATA_FILE).exists():
            shutil.rmtree(target, ignore_errors=True)  # never leave half a new bag behind


def _repair(src: Path, target: Path, state: BagDirState, store: Any) -> RepairReport:
    results: list[_FileResult] = []
    for f in [] if state.file_compressed else state.files:
        if state.storage == 'mcap':
            results.append(r := _scan_mcap(f))
            counts, problem = _mcap_summary_counts(f)
            if counts is not None and sum(counts.values()) != r.count:
                problem = f'summary counts {sum(counts.values())} messages, file {r.count}'
            r.problems += [f'{f.name}: {problem}'] if problem and not r.problems else []
            r.changed = bool(r.problems or r.dropped)
            continue
        db = target / f.name
        for suffix in ('', '-wal', '-journal') if target != src else ():
            if (side := f.with_name(f.name + suffix)).exists():
                shutil.copy2(side, db.with_name(db.name + suffix))
        results.append(r := _FileResult(f.name))
        try:
            _recover_sqlite(db, r)
            _read_sqlite(db, r)
        except Exception as exc:
            raise CorruptBagError(
                f'{f}: SQLite cannot read it ({exc}); nothing can be recovered automatically',
                path=src,
            ) from exc
    # Topics only the provisional metadata knows (no message reached the disk) go with
    # the first file; without metadata.yaml, the copy a closed storage file keeps inside
    # still knows custom data, distro and compression.
    present = {t.name for r in results for t in r.topics}
    extra = [t for t in topics_from_metadata(state.info or {}) if t.name not in present]
    for t in extra if results else []:
        t.message_count = 0
        results[0].topics.append(t)
        results[0].actions.append(
            f'kept topic {t.name!r} from the provisional metadata (no '
            f'message of it had reached the disk)'
        )
        results[0].changed = True
    info = state.info or next((r.embedded for r in results if r.embedded), None) or {}
    merged: dict[tuple[str, str], TopicRecord] = {}
    for t in (t for r in results for t in r.topics):
        if (t.name, t.msgtype) in merged:
            merged[t.name, t.msgtype].message_count += t.message_count
        else:
            merged[t.name, t.msgtype] = TopicRecord(
                t.name,
                t.msgtype,
                t.serialization_format,
                list(t.qos),
                t.type_hash,
                t.message_count,
            )
    new_info = build_metadata(
        storage=state.storage,
        topics=list(merged.values()),
        files=[
            FileRecord(
                r.name, r.start if r.count else 0, r.end - r.start if r.count else 0, r.count
            )
            for r in results
        ],
        compression_format=str(info.get('compression_format') or ''),
        compression_mode=str(info.get('compression_mode') or ''),
        custom_data={
            str(k): str(v) for k, v in (info.get('custom_data') or {}).items() if k != STATE_KEY
        }
        or None,
        ros_distro=str(info.get('ros_distro') or ROS_DISTRO),
    )
    for i, (f, r) in enumerate(zip(state.files, results)):
        if state.storage == 'mcap' and r.changed:  # the same scan again, into a fresh file
            (tmp := target / f'.{f.name}{_TMP}').unlink(missing_ok=True)
            sink = McapStorage(tmp, r.compression or None, library='quadfloat_ros repair')
            try:
                _scan_mcap(f, sink)
                for t in extra if i == 0 else []:
                    try:
                        definition = type_definition(store, t.msgtype, t.name)
                    except UnknownMessageTypeError:
                        definition = ('', '', t.type_hash)
                    sink.add_topic(
                        t.name,
                        t.msgtype,
                        t.serialization_format,
                        normalize_qos(t.qos, t.name)[1],
                        definition,
                    )
                sink.close(BAG_FORMAT_VERSION, serialized_metadata(new_info))
            except BaseException:
                sink.abort()
                raise
            tmp.replace(target / f.name)
            r.actions.append(
                f'rewrote {f.name} with the {r.count} intact messages, a fresh index and summary'
            )
        elif state.storage == 'mcap' and target != src:
            shutil.copy2(f, target / f.name)
    for f in state.files if state.file_compressed and target != src else []:
        shutil.copy2(f, target / f.name)
    problems = list(state.problems) + [
        p for r in results for p in r.problems if p not in state.problems
    ]
    changed = any(r.changed for r in results)
    actions = [a for r in results for a in r.actions]
    if changed or problems:
        for r in results if state.storage == 'sqlite3' else []:
            conn = sqlite3.connect(str(target / r.name), isolation_level=None)
            conn.executescript(
                'BEGIN; CREATE TABLE IF NOT EXISTS metadata(id INTEGER PRIMARY '
                'KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT '
                'NULL); DELETE FROM metadata;'
            )
            conn.execute(
                'INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
                (BAG_FORMAT_VERSION, serialized_metadata(new_info)),
            )
            conn.execute('COMMIT')
            conn.close()
        write_metadata_file(target, new_info, durable=True)
        actions.append('wrote a complete metadata.yaml')
        changed = True
    elif target != src:
        shutil.copy2(src / METADATA_FILE, target / METADATA_FILE)
    per_topic: dict[str, int] = {}
    for t in topics_from_metadata(state.info or {}) if state.file_compressed else merged.values():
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
