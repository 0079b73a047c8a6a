# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Checked reading of rosbag2 bags.

From the libraries: ``rosbags``' ``AnyReader`` reads the bag (time order, filters) and
decodes CDR with the bag's own hash-checked definitions, or Kilted's.  Ours: bad input
ends in one :class:`~.errors.BagError` naming the bag, never a traceback; a crashed bag
is read through a repaired temporary copy (:class:`~.errors.IncompleteBagWarning`); a
type whose definition differs from Kilted's, or that nobody defines, is named.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
import contextlib
from dataclasses import dataclass
from pathlib import Path
import tempfile
from types import MappingProxyType
from typing import Any, NamedTuple
import warnings

from .errors import (
    BagArgumentError,
    BagError,
    CorruptBagError,
    ForeignBagWarning,
    IncompleteBagWarning,
    MissingTopicError,
    UnknownMessageTypeError,
    repair_hint,
)
from .inspect import inspect_bag_dir
from .metadata import KNOWN_DISTROS, ROS_DISTRO, kilted_typestore
from .repair import RepairReport, repair_bag


class BagMessage(NamedTuple):
    """One stored message: ``(topic, msgtype, timestamp_ns, data)``."""

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag (QoS profiles in rosbag2 version-9 form)."""

    name: str
    msgtype: str
    message_count: int
    serialization_format: str
    offered_qos_profiles: tuple[Mapping[str, Any], ...]
    type_hash: str


def open_bag(path: str | Path, *, typestore: Any = None) -> BagReader:
    """Open a bag directory for reading (use the result as a context manager); decode
    with ``typestore`` (default ROS 2 Kilted)."""
    return BagReader(path, typestore=typestore)


class BagReader:
    """An open rosbag2 bag: topics, counts, times (ns), messages in time order, decoding;
    one not closed properly is read through a repaired temporary copy (``repaired``)."""

    def __init__(self, path: str | Path, *, typestore: Any = None) -> None:
        from rosbags.highlevel import AnyReader
        from rosbags.rosbag2.metadata import dump_qos_v9

        self.source = Path(path)
        self._typestore = typestore if typestore is not None else kilted_typestore()
        self._stores: dict[str, Any] = {}
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self.repaired: RepairReport | None = None
        self.ros_distro: str | None = None
        self._reader: Any = None
        self.path = self._prepare()
        try:
            reader: Any = AnyReader([self.path], default_typestore=self._typestore)
            reader.open()
        except Exception as exc:
            self.close()
            raise CorruptBagError(
                f'bag {self.source} cannot be read: {exc}; {repair_hint(self.source)}',
                path=self.source,
            ) from exc
        self._reader, bag = reader, reader.readers[0]  # rosbags.rosbag2.Reader
        chunks = [c.compression for s in bag.storage.storages for c in getattr(s, 'chunks', [])]
        self.compression: str | None = (chunks[0] if chunks else bag.compression_format) or None
        self.ros_distro = self.ros_distro or bag.ros_distro or None
        self.message_count = int(self._reader.message_count)
        self.start_time_ns = int(self._reader.start_time) if self.message_count else 0
        self.end_time_ns = int(self._reader.end_time) - 1 if self.message_count else 0
        self.duration_ns = self.end_time_ns - self.start_time_ns
        topics: dict[str, TopicInfo] = {}
        for c in self._reader.connections:
            qos = dump_qos_v9(list(getattr(c.ext, 'offered_qos_profiles', [])))
            count = c.msgcount + (topics[c.topic].message_count if c.topic in topics else 0)
            fmt = getattr(c.ext, 'serialization_format', 'cdr')
            profiles = tuple(MappingProxyType(dict(q)) for q in qos)
            topics[c.topic] = TopicInfo(c.topic, c.msgtype, count, fmt, profiles, c.digest)
        self.topics: Mapping[str, TopicInfo] = MappingProxyType(topics)

    def _prepare(self) -> Path:
        """Check the bag; warn about a foreign one; repair an incomplete one into a copy."""
        state = inspect_bag_dir(src := self.source)
        self.storage = state.storage
        if state.info is not None:
            distro = state.info.get('ros_distro')
            self.ros_distro = str(distro) if distro else None
            if distro not in KNOWN_DISTROS:
                version = state.info.get('version')
                which = f'ROS 2 {distro!r}'
                if not distro:
                    which = f'an older rosbag2 (metadata version {version!r}, no ros_distro)'
                warnings.warn(
                    ForeignBagWarning(
                        f'bag {src} was written by {which}, not {ROS_DISTRO}: message types '
                        f"whose definition differs are decoded with the bag's own definitions"
                    ),
                    stacklevel=4,
                )
        if not state.problems:
            return src
        self._tmp = tempfile.TemporaryDirectory(prefix='quadfloat_bag_')
        try:
            copy = Path(self._tmp.name) / src.name
            self.repaired = report = repair_bag(src, copy, typestore=self._typestore)
        except BaseException:
            self.close()
            raise
        dropped = f'; dropped: {"; ".join(report.dropped)}' if report.dropped else ''
        warnings.warn(
            IncompleteBagWarning(
                f'bag {src} is incomplete ({"; ".join(state.problems)}); reading its '
                f'{report.total_messages} intact messages from a repaired temporary copy'
                f'{dropped}. {repair_hint(src)}'
            ),
            stacklevel=4,
        )
        return report.path

    def close(self) -> None:
        """Close the bag and delete any temporary repaired copy."""
        reader, self._reader = self._reader, None
        if reader is not None:
            with contextlib.suppress(Exception):
                reader.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in time order, of ``topics`` (default all), at or after ``start_ns``
        and before ``stop_ns``; a damaged storage raises :class:`CorruptBagError`."""
        if self._reader is None:
            raise BagError(f'bag {self.source} is not open', path=self.source)
        conns = list(self._reader.connections)
        if topics is not None:
            wanted = [topics] if isinstance(topics, str) else list(topics)
            present = {c.topic for c in conns}
            if missing := [t for t in wanted if t not in present]:
                raise MissingTopicError(
                    f'bag {self.source} has no topic {", ".join(map(repr, missing))}; it '
                    f'has {", ".join(sorted(present)) or "no topics"}',
                    path=self.source,
                    topics=tuple(missing),
                )
            conns = [c for c in conns if c.topic in set(wanted)]
        if any(v is not None and type(v) is not int for v in (start_ns, stop_ns)) or (
            start_ns is not None and stop_ns is not None and stop_ns < start_ns
        ):
            raise BagArgumentError(
                f'time window start_ns = {start_ns!r}, stop_ns = {stop_ns!r}: must be '
                f'integers ns, stop >= start'
            )
        return self._iterate(conns, start_ns, stop_ns) if conns else iter(())

    def _iterate(
        self, conns: list[Any], start: int | None, stop: int | None
    ) -> Iterator[BagMessage]:
        try:
            for conn, timestamp, data in self._reader.messages(conns, start, stop):
                yield BagMessage(conn.topic, conn.msgtype, timestamp, bytes(data))
        except Exception as exc:
            raise CorruptBagError(
                f'bag {self.source} is damaged: reading failed with '
                f'{exc.__class__.__name__}: {exc}; {repair_hint(self.source)}',
                path=self.source,
            ) from exc

    def deserialize(self, data: bytes, msgtype: str) -> Any:
        """Decode CDR bytes of ``msgtype`` (from :meth:`messages`) into a ``rosbags``
        message (arrays as numpy arrays)."""
        store = self._stores.get(msgtype) or self._resolve(msgtype)
        try:
            return store.deserialize_cdr(data, msgtype)
        except Exception as exc:
            raise CorruptBagError(
                f'bag {self.source}: a {msgtype} message does not decode '
                f'({exc.__class__.__name__}: {exc})',
                path=self.source,
            ) from exc

    def _resolve(self, msgtype: str) -> Any:
        """AnyReader's typestore, or ours for a type only it knows; warn or fail once."""
        conns = [c for c in self._reader.connections if c.msgtype == msgtype]
        topic = conns[0].topic if conns else None
        digest = next((c.digest for c in conns if c.digest), '')
        ours, store = self._typestore, self._reader.typestore
        if msgtype not in store.fielddefs:
            if msgtype not in ours.fielddefs:
                raise UnknownMessageTypeError(
                    f'bag {self.source}: {f"topic {topic!r}" if topic else "no topic of the bag"}'
                    f' has message type {msgtype!r}, which the typestore does not know and the '
                    f'bag does not define; register its definition in a typestore passed to '
                    f'open_bag',
                    path=self.source,
                    topic=topic,
                    msgtype=msgtype,
                )
            store = ours
        elif store is not ours and msgtype in ours.fielddefs and digest:
            if ours.hash_rihs01(msgtype) != digest:
                warnings.warn(
                    ForeignBagWarning(
                        f'bag {self.source}: topic {topic!r} type {msgtype} differs from the '
                        f'{ROS_DISTRO} definition (hash {digest}); decoding with the '
                        f'definition stored in the bag'
                    ),
                    stacklevel=3,
                )
        self._stores[msgtype] = store
        return store
