# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder's bookkeeping, without ROS: what goes into the bag, and the report.

:class:`Recording` gives each message its log time, counts it and its publisher's gaps,
and adds the derived TF; :class:`TopicSelection` says what is recorded.  Not the node
(:mod:`quadfloat_ros.nodes.recorder`) nor its subscriptions.  No rclpy import.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
import math
import time
from typing import Any

from quadfloat_ros.bag import BagError, BagSummary, BagWriter, check_compression
from quadfloat_ros.model.frames import FrameError, Transform, static_transforms
from quadfloat_ros.params import ConfigError, ImuParams, LidarParams
from quadfloat_ros.ros.cdr import CdrError, read_clock
from quadfloat_ros.ros.tf import (
    TF_SOURCES,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TF_TYPE,
    TfDeriver,
    encode_tf_message,
)
from quadfloat_ros.ros.types import CLOCK_TOPIC
from quadfloat_ros.safety.diagnostics import Value


@dataclass(frozen=True)
class TopicSelection:
    """Which topics a recording takes: the ones listed, else (as ``ros2 bag record``) every
    topic in the namespace and ``/clock`` but the excluded, hidden and derived ones.

    :ivar explicit: the topics listed (resolved names); when any, only these.
    :ivar exclude: topics never recorded unless listed.
    :ivar derived: topics the recording writes itself.
    :ivar namespace: the recorder's namespace.
    """

    explicit: Sequence[str]
    exclude: Collection[str]
    derived: Collection[str]
    namespace: str

    def wanted(self, topic: str) -> bool:
        """Whether ``topic`` is recorded."""
        if self.explicit:
            return topic in self.explicit
        if topic in self.derived:
            return False  # the recorder writes its own (see Recording)
        if topic in self.exclude:
            return False
        if topic == CLOCK_TOPIC:
            return True
        if any(part.startswith('_') for part in topic.split('/')):
            return False  # hidden topics, as ros2 bag record --all
        ns = self.namespace.rstrip('/')
        return not ns or topic.startswith(ns + '/')


def tf_mounts(
    tf_source: Any, frame_prefix: Any, imu: ImuParams, lidar: LidarParams
) -> list[Transform]:
    """Check the ``tf_source`` and ``frame_prefix`` parameters; return the sensor mounts.

    :return: what ``/tf_static`` gets (:func:`~quadfloat_ros.model.frames.static_transforms`).
    :raises ConfigError: an unknown source, a prefix that is no string or no frame prefix.
    """
    if tf_source not in TF_SOURCES + ('none',):
        raise ConfigError(
            f'tf_source = {tf_source!r}: must be one of {", ".join(TF_SOURCES + ("none",))}'
        )
    if not isinstance(frame_prefix, str):
        raise ConfigError(f'frame_prefix = {frame_prefix!r}: must be a string')
    try:
        return static_transforms(imu, lidar, frame_prefix)
    except FrameError as exc:
        raise ConfigError(f'frame_prefix = {frame_prefix!r}: {exc}') from None


def check_storage(output: Any, storage: Any, compression: Any) -> None:
    """Check the ``output``, ``storage`` and ``compression`` parameters.

    :raises ConfigError: one is no string, or the bag layer refuses the pair.
    """
    if not all(isinstance(v, str) for v in (output, storage, compression)):
        raise ConfigError('output, storage and compression must be strings')
    try:
        check_compression(storage, compression or None)
    except BagError as exc:
        raise ConfigError(f'storage = {storage!r}, compression = {compression!r}: {exc}') from None


#: /clock samples whose wall times are kept at least (5 min at 100 Hz): a late message
#: published before them is logged at the oldest one kept.
CLOCK_WALLS_KEPT = 30_000
#: Messages per publisher whose log times are kept at least, to place a late one among
#: them (a publisher's history is at most qos.HISTORY_DEPTH = 1,000 deep).
PLACED_KEPT = 2_000


@dataclass
class RecordingStats:
    """Counters of one recording (messages written, drops, skipped topics)."""

    counts: dict[str, int] = field(default_factory=dict)
    drops: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    unwritten: int = 0


class Recording:
    """Log times, counts, drops and derived TF of the messages written into ``writer``.

    :param writer: the open bag.
    :param sim_time: log times from ``/clock`` (else the receive time).
    :param tf: the ``/tf`` deriver, or ``None`` (no derived ``/tf``).
    :param mounts: the sensor mounts written once as ``/tf_static``.
    :param derived: the TF topics this recording writes itself, with their offered QoS
        (rosbag2 metadata form).
    :param publish: called with ``(topic, CDR bytes)`` of every derived message (to
        publish it live), or ``None``.
    """

    def __init__(
        self,
        writer: BagWriter,
        *,
        sim_time: bool,
        tf: TfDeriver | None,
        mounts: Sequence[Transform],
        derived: Mapping[str, list[dict[str, Any]]],
        publish: Callable[[str, bytes], None] | None = None,
    ) -> None:
        """Start counting; nothing is written before the first message."""
        self.writer, self.tf, self.derived = writer, tf, derived
        self.sim_time, self.mounts, self._publish = sim_time, mounts, publish
        self.stats = RecordingStats()
        self.clock_ns: int | None = None
        self._floor_ns = 0  # the newest log time given (log times never go backwards)
        # (wall source time, value) of the /clock received, in order (a late message's
        # sim time; the newest CLOCK_WALLS_KEPT .. twice that), and per publisher the
        # (sequence number, log time) of its newest PLACED_KEPT .. twice that messages.
        self._clock_walls: list[tuple[int, int]] = []
        self._placed: dict[tuple[str, bytes], list[tuple[int, int]]] = {}
        # Per publisher: [first sequence number seen, highest, messages received].
        self._seq: dict[tuple[str, bytes], list[int]] = {}
        self._gaps: dict[str, dict[bytes, int]] = {}
        self._static_written = TF_STATIC_TOPIC not in derived

    def log_time(
        self,
        topic: str,
        data: bytes,
        received_ns: int,
        now_ns: int,
        late: bool = False,
        source_ns: int = 0,
    ) -> int:
        """Return the log time of a message received at ``received_ns``.

        Under sim time a ``/clock`` is logged at its own time.  The other log times
        never go backwards (until ``/clock`` itself does: a replay that loops starts them
        again from there): the node's clock (its time source reads ``/clock`` on a
        subscription of its own) can be ahead of the ``/clock`` this recording has
        received, and a message logged at it must not be followed by a later one of
        its topic logged earlier (a latched state would read back out of order).

        :param now_ns: the node's clock, the log time under sim time before any ``/clock``
            was received.
        :param late: the message is older than one already received from its publisher
            (its history, delivered after live samples: :meth:`count_sequence`).  A late
            ``/clock`` is logged at its own time and leaves the current time alone; any
            other late message at its publication time (``source_ns``, the writer's wall
            clock; under sim time the ``/clock`` current then, see :meth:`_sim_time_at`),
            so that it reads back before its publisher's later messages.
        :param source_ns: the middleware's source timestamp (0: not known).
        """
        if topic == CLOCK_TOPIC:
            try:
                clock = read_clock(data)
            except CdrError:
                clock = -1
            if clock >= 0 and not late:
                if self.clock_ns is not None and clock < self.clock_ns:
                    self._floor_ns = clock  # sim time went back (a replay looped)
                self.clock_ns = clock
                self._clock_walls.append((source_ns or received_ns, clock))
                if len(self._clock_walls) > 2 * CLOCK_WALLS_KEPT:
                    del self._clock_walls[:CLOCK_WALLS_KEPT]
            if clock >= 0 and self.sim_time:
                return clock
        if late and source_ns > 0:
            return min(
                self._floor_ns,
                self._sim_time_at(source_ns) if self.sim_time else source_ns,
            )
        if self.sim_time:
            stamp = self.clock_ns if self.clock_ns is not None else now_ns
        else:
            stamp = received_ns or time.time_ns()
        self._floor_ns = max(self._floor_ns, stamp)
        return self._floor_ns

    def stamp(
        self, topic: str, data: bytes, info: Mapping[str, Any], received_ns: int, now_ns: int
    ) -> int:
        """Count ``data``'s sequence number and return its log time (:meth:`log_time`).

        A late message (its publisher's history, delivered after a later sample) is
        logged at its publication time, kept between the log times of the nearest
        sequence numbers already received from its publisher (1 ns before the next one
        when they share a ``/clock`` tick), so that every publisher's messages read back
        in the order they were published.  Where its neighbours share one log time (a
        ``/clock`` tick; or 0) there is no room between them, and it reads back after
        both.  A duplicate (a sequence number received before) is logged with the first
        copy.
        """
        late = self.count_sequence(topic, info)
        source = int(info.get('source_timestamp') or 0)
        t = self.log_time(topic, data, received_ns, now_ns, late, source)
        gid, seq = info.get('publisher_gid'), info.get('publication_sequence_number')
        if gid is None or seq is None or topic == CLOCK_TOPIC:
            return t
        placed = self._placed.setdefault((topic, bytes(gid.get('data', b''))), [])
        k = bisect.bisect_left(placed, (seq, -1))
        if k < len(placed) and placed[k][0] == seq:
            return placed[k][1]
        if late:
            if k < len(placed):
                t = min(t, placed[k][1] - 1)  # before the next one received
            if k > 0:
                t = max(t, placed[k - 1][1])  # not before the previous one
            t = max(t, 0)
        placed.insert(k, (seq, t))
        if len(placed) > 2 * PLACED_KEPT:
            del placed[:PLACED_KEPT]
        return t

    def _sim_time_at(self, wall_ns: int) -> int:
        """The ``/clock`` received last at or before the wall time ``wall_ns`` (by its
        source time), or the first one received when ``wall_ns`` is before it."""
        walls = self._clock_walls
        if not walls:
            return self._floor_ns
        k = bisect.bisect_right(walls, (wall_ns, math.inf)) - 1
        return walls[max(k, 0)][1]

    def count_sequence(self, topic: str, info: Mapping[str, Any]) -> bool:
        """Count the messages a publisher's sequence numbers say are lost so far; return
        whether this one is late (older than one already received from its publisher).

        A gap counts only while it stays open: a transient-local history delivered
        after the first live samples (a reader matched late) fills the gaps it left,
        and those messages were not lost.
        """
        gid, seq = info.get('publisher_gid'), info.get('publication_sequence_number')
        if gid is None or seq is None:
            return False
        writer = bytes(gid.get('data', b''))
        seen = self._seq.setdefault((topic, writer), [seq, seq, 0])
        late = seq < seen[1]
        seen[0], seen[1], seen[2] = min(seen[0], seq), max(seen[1], seq), seen[2] + 1
        gaps = self._gaps.setdefault(topic, {})
        gaps[writer] = max(0, seen[1] - seen[0] + 1 - seen[2])
        total = sum(gaps.values())
        if total:
            self.stats.drops[topic] = total
        else:
            self.stats.drops.pop(topic, None)  # every gap filled: nothing lost
        return late

    def write(self, topic: str, stamp: int, data: bytes) -> None:
        """Write one received message (and ``/tf_static`` first, ``/tf`` after it).

        :raises BagError: the write failed (counted as unwritten).
        """
        if not self._static_written:
            self._static_written = True
            self._derive(TF_STATIC_TOPIC, stamp, encode_tf_message(self.mounts, stamp))
        self._write(topic, stamp, data)
        derived = self.tf.feed(topic, data) if self.tf is not None else None
        if derived is not None:
            self._derive(TF_TOPIC, stamp, derived[1])

    def _write(self, topic: str, stamp: int, data: bytes) -> None:
        try:
            self.writer.write(topic, stamp, data)
        except BagError:
            self.stats.unwritten += 1
            raise
        self.stats.counts[topic] = self.stats.counts.get(topic, 0) + 1

    def _derive(self, topic: str, stamp: int, data: bytes) -> None:
        if topic not in self.stats.counts:
            self.writer.add_topic(topic, TF_TYPE, self.derived[topic])
        self._write(topic, stamp, data)
        if self._publish is not None:
            self._publish(topic, data)

    def diagnostic_values(self) -> list[tuple[str, Value]]:
        """The counters on ``/diagnostics``: messages, topics, drops, skipped, unwritten."""
        s = self.stats
        return [
            ('recording', True),
            ('messages', sum(s.counts.values())),
            ('topics', len(s.counts)),
            ('dropped', sum(s.drops.values())),
            ('skipped_topics', len(s.skipped)),
            ('unwritten', s.unwritten),
        ]

    def tf_plan(
        self, wanted: Callable[[str], bool], source: str, prefix: str
    ) -> tuple[bool, str, bool]:
        """Say what TF the bag gets: ``(a /tf is expected, the log line, a warning)``.

        :param wanted: whether the recorder records a topic.
        :param source: the ``tf_source`` parameter.
        :param prefix: the ``frame_prefix`` parameter.
        """
        if not self.derived:
            why = f'tf_source = {source!r}, or both listed in topics'
            return False, f'no /tf, /tf_static derived ({why})', False
        if self.tf is None:
            return False, '/tf is recorded as the graph publishes it (listed in topics)', False
        kinds = {kind: topic for topic, kind in self.tf.topics.items()}
        usable = (wanted(kinds['ground_truth']) and source != 'estimate') or (
            wanted(kinds['pose']) and source != 'ground_truth'
        )
        if not usable:
            text = (
                f'no /tf in this bag: its source ({kinds["ground_truth"]} or {kinds["pose"]}, '
                f'tf_source = {source!r}) is not recorded; /tf_static is'
            )
            return False, text, True
        text = (
            f'/tf (odom -> base_link, frame prefix {prefix!r}) from {kinds["ground_truth"]} or '
            f'else {kinds["pose"]} + {kinds["imu"]} (tf_source = {source!r}), /tf_static: '
            f'{", ".join(m.child for m in self.mounts)}'
        )
        return True, text, False

    def report(self, summary: BagSummary | None, error: str | None, prefix: str) -> dict[str, Any]:
        """Return the end-of-recording report (what ``summary_path`` receives).

        :param summary: the closed bag's summary (``None``: closing failed).
        :param error: what stopped the recording, if anything.
        :param prefix: the frame prefix of the TF.
        :return: bag, storage, per-topic counts and drops, rates, skipped topics, error.
        """
        s, drops = summary, dict(sorted(self.stats.drops.items()))
        return {
            'bag': str(self.writer.path),
            'storage': self.writer.storage,
            'compression': s.compression if s else None,
            'messages': dict(sorted(self.stats.counts.items())),
            'total_messages': sum(self.stats.counts.values()),
            'drops': drops,
            'total_drops': sum(drops.values()) + self.stats.unwritten,
            'unwritten': self.stats.unwritten,
            'skipped_topics': dict(self.stats.skipped),
            'tf': {
                'source': self.tf.using if self.tf else None,
                'frame_prefix': prefix,
                'skipped_source_messages': self.tf.skipped if self.tf else 0,
            },
            'duration_s': s.duration_s if s else None,
            'wall_time_s': s.wall_time_s if s else None,
            'bytes_written': s.bytes_written if s else None,
            'write_rate_msgs_per_s': s.write_rate_msgs_per_s if s else None,
            'write_rate_mb_per_s': s.write_rate_mb_per_s if s else None,
            'error': error,
        }


def report_text(r: Mapping[str, Any]) -> str:
    """The one log line of a report: totals, rates, counts (and drops) per topic."""
    rate = (
        f'{r["write_rate_msgs_per_s"]:.0f} msg/s, {r["write_rate_mb_per_s"]:.2f} MB/s'
        if r['write_rate_msgs_per_s'] is not None
        else 'bag not closed'
    )
    per_topic = ', '.join(
        f'{t} {n}' + (f' (-{r["drops"][t]})' if t in r['drops'] else '')
        for t, n in r['messages'].items()
    )
    return (
        f'recorded {r["total_messages"]} messages on {len(r["messages"])} topics '
        f'into {r["bag"]} ({rate}), {r["total_drops"]} dropped'
        f'{": " + per_topic if per_topic else ""}'
    )
