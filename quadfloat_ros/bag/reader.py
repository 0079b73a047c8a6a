# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Checked reading of rosbag2 bags.

From the libraries: ``rosbags.highlevel.AnyReader`` reads the bag (metadata.yaml,
MCAP and SQLite storage, time order, topic and time filters) and decodes CDR with a
typestore built from the definitions the bag carries (hash-checked), or Kilted's when
it carries none; ``mcap.reader.make_reader`` reads the chunk compression.

Ours: bad input ends in one :class:`~.errors.BagError` naming the bag, never a
traceback (rosbags raises bare ``AnyReaderError``, ``KeyError``, struct errors); a bag
a crash left behind is read through a repaired temporary copy
(:func:`~.repair.repair_bag`) with an :class:`~.errors.IncompleteBagWarning`; a type
whose definition differs from Kilted's gets a :class:`~.errors.ForeignBagWarning`
naming the topic, and one nobody defines an :class:`~.errors.UnknownMessageTypeError`
naming it.  No rclpy import.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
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
from .inspect import inspect_bag_dir, mcap_summary
from .metadata import KNOWN_DISTROS, ROS_DISTRO, kilted_typestore
from .repair import RepairReport, repair_bag

PathLike = str | Path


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


def open_bag(path: PathLike, *, typestore: Any = None) -> BagReader:
    """Open a bag for reading (use the result as a context manager).

    :param path: a rosbag2 bag directory.
    :param typestore: ``rosbags`` typestore to decode with (default ROS 2 Kilted).
    :return: the open :class:`BagReader`.
    :raises BagError: a missing path (:class:`~.errors.BagNotFoundError`), no bag
        (:class:`~.errors.NotABagError`), a ROS 1 or unsupported bag
        (:class:`~.errors.ForeignBagError`), nothing readable
        (:class:`~.errors.CorruptBagError`).
    """
    reader = BagReader(path, typestore=typestore)
    reader.open()
    return reader


class BagReader:
    """Read a rosbag2 bag: topics, counts, messages in time order, decoding.

    A bag not closed properly (crash, stale metadata, hot SQLite journal) is read
    through a repaired copy in a temporary directory (``repaired`` is its report);
    reading never modifies the bag.
    """

    def __init__(self, path: PathLike, *, typestore: Any = None) -> None:
        """Remember what to open; :meth:`open` (or ``with``) opens it."""
        self.source = self.path = Path(path)
        self._typestore = typestore if typestore is not None else kilted_typestore()
        self._reader: Any = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._stores: dict[str, Any] = {}
        self.repaired: RepairReport | None = None
        self.ros_distro: str | None = None
        self.storage = ''
        self.compression: str | None = None

    def open(self) -> None:
        """Open the bag (see :func:`open_bag`)."""
        if self._reader is not None:
            return
        from rosbags.highlevel import AnyReader

        target = self._prepare(self.source)
        try:
            reader = AnyReader([target], default_typestore=self._typestore)
            reader.open()
        except Exception as exc:
            self._cleanup()
            raise CorruptBagError(
                f'bag {self.source} cannot be read: {exc}; {repair_hint(self.source)}',
                path=self.source,
            ) from exc
        self._reader, self.path, storage = reader, target, reader.readers[0]
        if self.storage == 'mcap':
            files = sorted(target.glob('*.mcap'))
            summary = mcap_summary(files[0])[0] if files else None
            chunks = summary.chunk_indexes if summary is not None else []
            self.compression = chunks[0].compression or None if chunks else None
        else:
            self.compression = getattr(storage, 'compression_format', None) or None
        self.ros_distro = self.ros_distro or getattr(storage, 'ros_distro', None) or None

    def _prepare(self, src: Path) -> Path:
        state = inspect_bag_dir(src)
        self.storage = state.storage
        if state.info is not None:
            distro = state.info.get('ros_distro')
            self.ros_distro = str(distro) if distro else None
            if distro not in KNOWN_DISTROS:
                which = (
                    f'ROS 2 {distro!r}'
                    if distro
                    else (
                        f'an older rosbag2 (metadata version {state.info.get("version")!r}, no '
                        f'ros_distro)'
                    )
                )
                warnings.warn(
                    ForeignBagWarning(
                        f'bag {src} was written by {which}, not {ROS_DISTRO}: message types '
                        f"whose definition differs are decoded with the bag's own definitions"
                    ),
                    stacklevel=4,
                )
        if state.healthy:
            return src
        self._tmp = tempfile.TemporaryDirectory(prefix='quadfloat_bag_')
        try:
            copy = Path(self._tmp.name) / src.name
            self.repaired = report = repair_bag(src, copy, typestore=self._typestore)
        except BaseException:
            self._cleanup()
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
        try:
            if reader is not None:
                reader.close()
        except Exception:
            pass
        self._cleanup()

    def _cleanup(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> BagReader:
        """Open (if needed) and return the reader."""
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the reader; exceptions propagate."""
        self.close()

    @property
    def _open_reader(self) -> Any:
        if self._reader is None:
            raise BagError(f'bag {self.source} is not open', path=self.source)
        return self._reader

    @property
    def topics(self) -> Mapping[str, TopicInfo]:
        """Topics by name, with type, count and offered QoS."""
        from rosbags.rosbag2.metadata import dump_qos_v9

        out: dict[str, TopicInfo] = {}
        for c in self._open_reader.connections:
            qos = dump_qos_v9(list(getattr(c.ext, 'offered_qos_profiles', [])))
            count = c.msgcount + (out[c.topic].message_count if c.topic in out else 0)
            fmt = getattr(c.ext, 'serialization_format', 'cdr')
            profiles = tuple(MappingProxyType(dict(q)) for q in qos)
            out[c.topic] = TopicInfo(c.topic, c.msgtype, count, fmt, profiles, c.digest)
        return MappingProxyType(out)

    @property
    def message_count(self) -> int:
        """Total number of messages."""
        return int(self._open_reader.message_count)

    @property
    def start_time_ns(self) -> int:
        """Time of the first message, ns (0 for an empty bag)."""
        return int(self._open_reader.start_time) if self.message_count else 0

    @property
    def end_time_ns(self) -> int:
        """Time of the last message, ns (0 for an empty bag)."""
        return int(self._open_reader.end_time) - 1 if self.message_count else 0

    @property
    def duration_ns(self) -> int:
        """Last minus first message time, ns."""
        return self.end_time_ns - self.start_time_ns

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Iterate messages in time order.

        :param topics: only these topics (default all).
        :param start_ns: only messages at or after this time, ns.
        :param stop_ns: only messages before this time, ns.
        :return: iterator of :class:`BagMessage` ``(topic, msgtype, timestamp_ns, data)``.
        :raises MissingTopicError: a requested topic is not in the bag.
        :raises BagArgumentError: a bad time window.
        :raises CorruptBagError: (while iterating) the storage turned out damaged.
        """
        conns = list(self._open_reader.connections)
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
        gen = self._open_reader.messages(connections=conns, start=start, stop=stop)
        while True:
            try:
                conn, timestamp, data = next(gen)
            except StopIteration:
                return
            except Exception as exc:
                raise CorruptBagError(
                    f'bag {self.source} is damaged: reading failed with '
                    f'{exc.__class__.__name__}: {exc}; {repair_hint(self.source)}',
                    path=self.source,
                ) from exc
            yield BagMessage(conn.topic, conn.msgtype, timestamp, bytes(data))

    def deserialize(self, data: bytes, msgtype: str) -> Any:
        """Decode CDR bytes of ``msgtype`` into a ``rosbags`` message object.

        :param data: CDR bytes (from :meth:`messages`).
        :param msgtype: the type name (from :meth:`messages`).
        :return: the message (attributes as in ROS, arrays as numpy arrays).
        :raises UnknownMessageTypeError: neither the typestore nor the bag defines it.
        :raises CorruptBagError: the bytes do not decode as ``msgtype``.
        """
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
        conns = [c for c in self._open_reader.connections if c.msgtype == msgtype]
        topic = conns[0].topic if conns else None
        digest = next((c.digest for c in conns if c.digest), '')
        ours, store = self._typestore, self._open_reader.typestore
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
