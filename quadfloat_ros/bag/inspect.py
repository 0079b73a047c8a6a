# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a bag directory is, and whether it needs repair (cheap checks, nothing written).

From the libraries: ``mcap``'s ``make_reader`` reads MCAP statistics, ``rosbags``'
``Sqlite3Reader`` SQLite counts.  Ours: one line that names a ROS 1 bag, random bytes or
a newer format; the checks that a bag was not closed (provisional or stale metadata, no
MCAP footer, SQLite side files), so the reader reads through a repaired copy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import io
from pathlib import Path, PurePath
from typing import Any

from . import errors as err
from . import metadata as md
from .sqlite import MAGIC, read_sqlite, side_files

MCAP_MAGIC = b'\x89MCAP0\r\n'
_MAGICS = {MCAP_MAGIC: 'mcap', MAGIC: 'sqlite3', b'#ROSBAG V': 'ros1'}


def sniff_file(path: Path) -> str:
    """What a file is from its first bytes: ``mcap``, ``sqlite3``, ``ros1``, ``unknown``."""
    try:
        with open(path, 'rb') as f:
            head = f.read(16)
    except OSError:
        return 'unknown'
    return next((kind for magic, kind in _MAGICS.items() if head.startswith(magic)), 'unknown')


def mcap_counts(path: Path) -> tuple[dict[str, int] | None, str]:
    """Messages per topic a closed MCAP file's statistics count, or ``(None, why not)``."""
    from mcap.reader import make_reader

    try:
        with open(path, 'rb') as f:
            f.seek(-8, io.SEEK_END)
            if f.read(8) != MCAP_MAGIC:
                return None, 'no closing magic (the writer did not finish the file)'
            f.seek(0)
            summary = make_reader(f).get_summary()
    except Exception as exc:
        return None, f'the footer or summary is unreadable ({exc.__class__.__name__}: {exc})'
    if summary is None or summary.statistics is None:
        return None, 'the file has no summary with statistics'
    counts: dict[str, int] = {}
    for cid, n in summary.statistics.channel_message_counts.items():
        topic = summary.channels[cid].topic if cid in summary.channels else f'#{cid}'
        counts[topic] = counts.get(topic, 0) + n
    return counts, ''


@dataclass
class BagDirState:
    """What :func:`inspect_bag_dir` found; ``healthy``: no problem cheap checks see."""

    path: Path
    storage: str
    files: list[Path]
    info: dict[str, Any] | None
    problems: list[str] = field(default_factory=list)
    file_compressed: bool = False

    @property
    def healthy(self) -> bool:
        return not self.problems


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
        per: dict[str, int] | None = None
        if (kind := sniff_file(f)) != state.storage:
            problem = f'not a {state.storage} file (its first bytes say {kind})'
        elif state.storage == 'mcap':
            per, problem = mcap_counts(f)
        elif side := side_files(f):
            problem = (
                'it has a '
                + ' and a '.join(f'{k[1:]} of {v} bytes' for k, v in side.items())
                + ' (the writer did not close it)'
            )
        else:
            try:
                per, problem = {t.name: t.message_count for t in read_sqlite(f).topics}, ''
            except Exception as exc:
                problem = f'it is unreadable: {exc}'
        if per is None:
            state.problems.append(f'{f.name}: {problem}')
            continue
        for topic, n in per.items():
            counts[topic] = counts.get(topic, 0) + n
    if state.info is None or state.problems:
        return
    listed = {t.name: t.message_count for t in md.topics_from_metadata(state.info)}
    total = state.info.get('message_count')
    if total != sum(counts.values()) or any(listed.get(t, 0) != n for t, n in counts.items()):
        state.problems.append(
            f'metadata.yaml is stale: it counts {total} messages, the storage holds '
            f'{sum(counts.values())} ({counts})'
        )
