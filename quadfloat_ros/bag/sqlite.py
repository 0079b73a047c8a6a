# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The SQLite storage of a rosbag2 bag: a writer that commits, reading, recovery.

From the libraries: ``rosbags``' ``Sqlite3Writer`` and ``Sqlite3Reader``; SQLite replays
a write-ahead log or rolls back a hot journal.  Ours: :class:`SqliteStorage` commits on
every flush (rosbags only at close: a SIGKILL would lose the bag); :func:`salvage`
copies the readable rows of a damaged file into a fresh one, keeping the original.
"""

from __future__ import annotations

from contextlib import closing
from pathlib import Path
import sqlite3

from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition
from rosbags.interfaces import MessageDefinitionFormat as DefFormat
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from . import metadata as md
from .inspect import read_storage, side_files, sniff_file


class SqliteStorage(Sqlite3Writer):
    """``rosbags``' SQLite writer that commits on every :meth:`flush`; the opening is ours
    (rosbags names the file after the bag directory), the same attributes."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.conn = sqlite3.connect(str(path), check_same_thread=False)  # flush thread
        self.conn.executescript(self.SQLITE_SCHEMA)
        self.cursor = self.conn.cursor()
        self._types: set[str] = set()
        self._n_topics = 0

    def add_topic(
        self, topic: str, msgtype: str, fmt: str, qos_text: str, definition: tuple[str, str, str]
    ) -> Connection:
        """Store the topic (and its type's definition) and commit at once."""
        self._n_topics += 1
        kind = DefFormat.IDL if definition[1] == 'ros2idl' else DefFormat.MSG
        msgdef, ext = MessageDefinition(kind, definition[0]), ConnectionExtRosbag2(fmt, [])
        conn = Connection(self._n_topics, topic, msgtype, msgdef, definition[2], 0, ext, None)
        if msgtype not in self._types:
            self._types.add(msgtype)
            self.add_msgtype(conn)
        self.add_connection(conn, qos_text)
        self.flush()
        return conn

    def flush(self) -> None:
        self.conn.commit()


def salvage(db: Path, r: md.StorageFile) -> None:
    """Copy every readable row of a damaged database into a fresh file, then swap."""
    fresh = db.with_name(db.name + '.salvage')
    fresh.unlink(missing_ok=True)
    copied = last = 0
    query = (
        'SELECT id, topic_id, timestamp, data FROM messages WHERE id > ? ORDER BY id LIMIT 1000'
    )
    with (
        closing(sqlite3.connect(f'file:{db}?mode=ro', uri=True, isolation_level=None)) as src,
        closing(sqlite3.connect(str(fresh), isolation_level=None)) as dst,
    ):
        dst.executescript(f'BEGIN; {Sqlite3Writer.SQLITE_SCHEMA}; DELETE FROM schema;')
        for table, cols in (('schema', 2), ('topics', 6), ('message_definitions', 5)):
            try:
                rows = [row[:cols] for row in src.execute(f'SELECT * FROM {table}')]
            except sqlite3.DatabaseError as exc:
                r.problems.append(f'table {table} unreadable ({exc}); dropped')
                continue
            dst.executemany(f'INSERT INTO {table} VALUES ({", ".join("?" * cols)})', rows)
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
                        f'messages with row ids {last + 1} to {last + gap} skipped: '
                        f'unreadable ({exc})'
                    )
                    break
                else:
                    r.problems.append(
                        f'messages after row id {last} unreadable ({exc}); the rest of the '
                        f'table was dropped'
                    )
                    break
            if not rows:
                break
            dst.executemany('INSERT INTO messages VALUES (?, ?, ?, ?)', rows)
            copied, last = copied + len(rows), rows[-1][0]
        dst.execute('COMMIT')
        topics = dst.execute('SELECT COUNT(*) FROM topics').fetchone()[0]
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
        f'copied {copied} readable messages into a fresh database; the damaged original is '
        f'kept as {damaged.name}'
    )


def recover(db: Path) -> md.StorageFile:
    """Bring a crashed SQLite file into a consistent one-file state in place and read it."""
    side, r = side_files(db), md.StorageFile(db.name)
    if '-wal' in side:
        r.actions.append(
            f'replayed the write-ahead log ({side["-wal"]} bytes); an uncommitted tail, if '
            f'any, was discarded by SQLite'
        )
    if '-journal' in side:
        r.actions.append(
            f'rolled back the hot journal ({side["-journal"]} bytes) of an interrupted transaction'
        )
    if sniff_file(db) != 'sqlite3':
        raise sqlite3.DatabaseError('file is not a database')
    # The first read runs SQLite's own recovery (WAL replay / journal rollback).
    with closing(sqlite3.connect(str(db), isolation_level=None)) as conn:
        try:
            rows = conn.execute('PRAGMA integrity_check').fetchall()
            bad = [] if rows == [('ok',)] else [str(row[0]) for row in rows[:5]]
        except sqlite3.DatabaseError as exc:  # e.g. a truncated file: "malformed"
            bad = [str(exc)]
        if not bad and (side or conn.execute('PRAGMA journal_mode').fetchone()[0] != 'delete'):
            conn.executescript('PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode=DELETE;')
            r.changed = True
    r.changed = r.changed or bool(side)
    if bad:
        r.problems.append(f'database integrity check failed: {"; ".join(bad)}')
        salvage(db, r)
        r.changed = True
    r.dropped += r.problems
    return read_storage(db, 'sqlite3', r)


def write_metadata(db: Path, text: str) -> None:
    """Replace the metadata copy a SQLite file keeps inside (table ``metadata``)."""
    with closing(sqlite3.connect(str(db))) as conn, conn:
        conn.execute(
            'CREATE TABLE IF NOT EXISTS metadata(id INTEGER PRIMARY KEY, '
            'metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL)'
        )
        conn.execute('DELETE FROM metadata')
        conn.execute(
            'INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
            (md.BAG_FORMAT_VERSION, text),
        )
