# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a bag directory is, and whether it needs repair (cheap checks, nothing written).

From the libraries: ``rosbags``' storage readers read a closed MCAP file's summary and
a SQLite file's tables.  Ours: one line that names a ROS 1 bag, random bytes or
a newer format; the checks that a bag was not closed (provisional or stale metadata, no
MCAP footer, SQLite side files), so the reader reads through a repaired copy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any

from rosbags.interfaces import ConnectionExtRosbag2

from . import errors as err
from . import metadata as md

_MAGICS = {b'\x89MCAP0\r\n': 'mcap', b'SQLite format 3\x00': 'sqlite3', b'#ROSBAG V': 'ros1'}


def sniff_file(path: Path) -> str:
    """What a file is from its first bytes: ``mcap``, ``sqlite3``, ``ros1``, ``unknown``."""
    try:
        with open(path, 'rb') as f:
            head = f.read(16)
    except OSError:
        return 'unknown'
    return next((kind for magic, kind in _MAGICS.items() if head.startswith(magic)), 'unknown')


def side_files(db: Path) -> dict[str, int]:
    """Sizes of the non-empty ``-wal`` / ``-journal`` beside ``db``: it was not closed."""
    sides = {s: db.with_name(db.name + s) for s in ('-wal', '-journal')}
    return {s: p.stat().st_size for s, p in sides.items() if p.exists() and p.stat().st_size}


def read_storage(f: Path, storage: str, out: md.StorageFile | None = None) -> md.StorageFile:
    """Topics, counts and times of a closed storage file, read by ``rosbags``' storage
    reader from the MCAP summary or the SQLite tables, with the metadata copy a SQLite
    file keeps (into ``out``)."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    reader = McapReader(f) if storage == 'mcap' else Sqlite3Reader(f)
    reader.open()
    try:
        out = out or md.StorageFile(f.name)
        for c in reader.connections:
            assert isinstance(c.ext, ConnectionExtRosbag2)
            qos = [dict(q) for q in dump_qos_v9(c.ext.offered_qos_profiles)]
            fmt = c.ext.serialization_format
            out.topics.append(md.TopicRecord(c.topic, c.msgtype, fmt, qos, c.digest, c.msgcount))
        m = reader.metadata
        out.count, out.start, out.end = m.message_count, m.start_time, m.end_time - 1
        if isinstance(reader, Sqlite3Reader) and (conn := reader.dbconn) is not None:
            query = "SELECT name FROM sqlite_master WHERE type='table' AND name='metadata'"
            if conn.execute(query).fetchone():
                row = conn.execute('SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1')
                out.embedded = md.parse_yaml((row.fetchone() or [None])[0])
        return out
    finally:
        reader.close()


@dataclass
class BagDirState:
    """What :func:`inspect_bag_dir` found (no ``problems``: healthy, as far as cheap
    checks can tell)."""

    path: Path
    storage: str
    files: list[Path]
    info: dict[str, Any] | None
    problems: list[str] = field(default_factory=list)
    file_compressed: bool = False


def _foreign(path: Path, files: list[str]) -> err.ForeignBagError:
    return err.ForeignBagError(
        f'{path} {"is a ROS 1 bag" if not files else f"holds ROS 1 bag file(s) {files}"} '
        f'(ROS 1 serialisation and message definitions), not a ROS 2 bag; convert it with '
        f'`rosbags-convert --src {path / files[0] if files else path} --dst <new dir>`',
        path=path,
    )


def inspect_bag_dir(path: Path) -> BagDirState:
    """Identify a bag directory and list its problems, or raise the
    :class:`~.errors.BagError` that says what it is instead."""
    if not path.exists():
        raise err.BagNotFoundError(f'bag {path} does not exist', path=path)
    if not path.is_dir():
        if sniff_file(path) == 'ros1':
            raise _foreign(path, [])
        raise err.NotABagError(
            f'{path} is not a bag: a rosbag2 bag is a directory with metadata.yaml and '
            f'storage files',
            path=path,
        )
    info, meta_problem = md.read_metadata_file(path)
    state = BagDirState(path, '', [], info, [meta_problem] if meta_problem else [])
    if info is not None:
        version, state.storage = info.get('version'), str(info.get('storage_identifier') or '')
        if isinstance(version, int) and version > md.BAG_FORMAT_VERSION:
            raise err.ForeignBagError(
                f'bag {path}: metadata version {version} is newer than this reader '
                f'supports ({md.BAG_FORMAT_VERSION})',
                path=path,
            )
        if state.storage and state.storage not in md.STORAGE_SUFFIX:
            raise err.ForeignBagError(
                f'bag {path}: storage plugin {state.storage!r} is not supported (only mcap '
                f'and sqlite3)',
                path=path,
            )
        if isinstance(names := info.get('relative_file_paths'), list) and names:
            files = [path / PurePath(str(n)).name for n in names]
            state.file_compressed = str(info.get('compression_mode') or '').lower() == 'file'
            if missing := [f.name for f in files if not f.is_file()]:
                state.problems.append(f'metadata.yaml lists missing storage file(s) {missing}')
            state.files = [f for f in files if f.is_file()]
        if (info.get('custom_data') or {}).get(md.STATE_KEY) == md.STATE_RECORDING:
            state.problems.append(
                'metadata.yaml is provisional: the recording was never closed (the writer '
                'crashed or was killed)'
            )
    if not state.files:
        mcaps, dbs = (
            sorted(p for p in path.glob(f'*{s}') if p.is_file())
            for s in md.STORAGE_SUFFIX.values()
        )
        if mcaps and dbs:
            raise err.CorruptBagError(
                f'bag {path} mixes MCAP and SQLite files and has no metadata.yaml that says '
                f'which to use',
                path=path,
            )
        state.files = mcaps or dbs
        state.storage = state.storage or ('mcap' if mcaps else 'sqlite3' if dbs else '')
    if not state.files:
        if ros1 := [p.name for p in sorted(path.glob('*.bag')) if sniff_file(p) == 'ros1']:
            raise _foreign(path, ros1)
        if info is None:
            raise err.NotABagError(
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
        if (kind := sniff_file(f)) != state.storage:
            problem = f'not a {state.storage} file (its first bytes say {kind})'
        elif side := side_files(f):
            sides = ' and a '.join(f'{k[1:]} of {v} bytes' for k, v in side.items())
            problem = f'it has a {sides} (the writer did not close it)'
        else:
            try:
                for t in read_storage(f, state.storage).topics:
                    counts[t.name] = counts.get(t.name, 0) + t.message_count
                continue
            except Exception as exc:
                problem = f'it is unreadable: {exc}'
        state.problems.append(f'{f.name}: {problem}')
    if state.info is None or state.problems:
        return
    listed = {t.name: t.message_count for t in md.topics_from_metadata(state.info)}
    total = state.info.get('message_count')
    if total != sum(counts.values()) or any(listed.get(t, 0) != n for t, n in counts.items()):
        state.problems.append(
            f'metadata.yaml is stale: it counts {total} messages, the storage holds '
            f'{sum(counts.values())} ({counts})'
        )
