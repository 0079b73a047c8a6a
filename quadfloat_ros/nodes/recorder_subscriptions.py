# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder's raw subscriptions: one per recorded topic, with its publishers' QoS.

Found and kept up by discovery, on the recorder's private node; the held topics wait
until their publishers are matched.  Not the bookkeeping of what is written
(:mod:`quadfloat_ros.nodes.recording`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import threading
from typing import Any

from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import NodeNameNonExistentError
from rclpy.qos import QoSProfile
from rclpy.subscription import MessageInfo, Subscription

from quadfloat_ros.bag import BagWriter, UnknownMessageTypeError
from quadfloat_ros.nodes.recording import RecordingStats
from quadfloat_ros.ros.qos import adapted_qos, qos_compatible, qos_profile_dict
from quadfloat_ros.ros.taker import RawTaker
from quadfloat_ros.ros.types import CLOCK_TOPIC, MessageTypeImportError

#: ``create(message type name, topic, callback, QoS)``: a raw subscription on the private
#: node; raises :class:`~quadfloat_ros.ros.types.MessageTypeImportError` for a type not
#: installed here.
Create = Callable[[str, str, Callable[[bytes, MessageInfo], None], QoSProfile], Subscription[Any]]


@dataclass
class Subscribed:
    """One recorded topic: its type, its subscription's QoS and whether the bag has it."""

    topic: str
    msgtype: str
    qos: QoSProfile
    order: int  # ties of equal receive times: /clock (0) first, then subscription order
    sub: Subscription[Any] | None = None
    added: bool = False


class RecorderSubscriptions:
    """What the recorder subscribes, found and kept up by discovery.

    :class:`RecorderSubscriptions` keeps the table of what the recorder node
    (:mod:`quadfloat_ros.nodes.recorder`) subscribes, on its private node
    (:class:`~quadfloat_ros.ros.taker.RawTaker`).  Discovery (rclpy's graph API:
    ``get_topic_names_and_types``, ``get_publishers_info_by_topic``) finds new topics and
    re-creates a subscription whose QoS does not match its publishers
    (:func:`~quadfloat_ros.ros.qos.adapted_qos`); a topic is added to the bag with its
    publishers' offered QoS once it has one; a topic that cannot be recorded (several types,
    a type that changed, a type the bag does not know) is skipped with one warning.  The
    subscriptions themselves are created by the node's ``create`` (so that its ``--help``
    reads them from its code).

    Held topics (:meth:`RecorderSubscriptions.hold`) are subscribed only once every node the
    recorder waits for is up and each of its publishers on a recorded topic is matched
    (:meth:`RecorderSubscriptions.release_when_matched`): the plant of a recorded graph sends
    its first sample only once the recorder reads its ground truth, so the recording then
    starts with every node's first message (a match completing late, on a loaded machine,
    would otherwise lose what the publishers' history no longer holds).

    :param taker: the private node and its executor.
    :param writer: the open bag (topics are added to it).
    :param stats: the recording's counters (``skipped`` is kept here).
    :param wanted: whether a topic is recorded.
    :param depth: the queue depth of every subscription.
    :param create: creates one raw subscription.
    :param logger: the node's logger.
    """

    def __init__(
        self,
        taker: RawTaker,
        writer: BagWriter,
        stats: RecordingStats,
        wanted: Callable[[str], bool],
        depth: int,
        create: Create,
        logger: RcutilsLogger,
    ) -> None:
        """Subscribe nothing yet."""
        self._taker, self._io, self._writer, self._stats = taker, taker.node, writer, stats
        self._wanted, self._depth, self._create, self._log = wanted, depth, create, logger
        self._subs: dict[str, Subscribed] = {}
        self._lock = threading.Lock()
        self._held: dict[str, tuple[str, QoSProfile]] = {}  # topic: type, QoS

    @property
    def holding(self) -> bool:
        """Whether held topics wait for :meth:`release_when_matched`."""
        return bool(self._held)

    def hold(self, topics: Mapping[str, tuple[str, QoSProfile]]) -> None:
        """Subscribe these (topic: type, QoS) only when :meth:`release_when_matched` says."""
        self._held.update(topics)

    def release_when_matched(self, nodes: Sequence[str], namespace: str) -> list[str]:
        """Subscribe the held topics once ``nodes`` (names in ``namespace``) are up and
        each of their publishers on a recorded topic is matched; return what is still
        missing (empty once released)."""
        if not self._held:
            return []
        up = set(self._io.get_node_names_and_namespaces())
        missing = []
        for name in nodes:
            if (name, namespace) not in up:
                missing.append(f'node {name}')
                continue
            try:
                published = self._io.get_publisher_names_and_types_by_node(name, namespace)
            except NodeNameNonExistentError:  # gone since it was listed
                missing.append(f'node {name}')
                continue
            for topic, _ in published:
                entry = self._subs.get(topic)
                if topic in self._held or entry is None or entry.sub is None:
                    continue  # not recorded (or held)
                if entry.sub.get_publisher_count() < self._io.count_publishers(topic):
                    missing.append(f'{name}: {topic}')
        if not missing:
            held, self._held = self._held, {}
            for topic, (msgtype, profile) in held.items():
                self.subscribe(topic, msgtype, adapted_qos([], self._depth, profile))
        return missing

    @property
    def topics(self) -> list[str]:
        """Topics subscribed so far (discovered or known in advance)."""
        with self._lock:
            return sorted(self._subs)

    def presubscribe(self, known: Mapping[str, tuple[str, QoSProfile]]) -> None:
        """Subscribe the wanted ones of ``known`` (topic: type, QoS) before discovery."""
        for topic, (msgtype, profile) in known.items():
            if self._wanted(topic) and topic not in self._held:
                self.subscribe(topic, msgtype, adapted_qos([], self._depth, profile))

    def subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        """Create (or re-create) the raw subscription of ``topic``."""
        old = self._subs.get(topic)
        entry = Subscribed(
            topic,
            msgtype,
            qos,
            0 if topic == CLOCK_TOPIC else 1 + len(self._subs),
            added=old.added if old else False,
        )
        try:
            entry.sub = self._create(msgtype, topic, self._taker.callback(entry), qos)
        except MessageTypeImportError as exc:
            self.skip(topic, str(exc))
            return
        with self._lock:
            self._subs[topic] = entry
        if old is not None and old.sub is not None:
            self._io.destroy_subscription(old.sub)

    def skip(self, topic: str, reason: str) -> None:
        """Record ``topic`` no further; say why once."""
        if topic not in self._stats.skipped:
            self._stats.skipped[topic] = reason
            self._log.warning(f'topic {topic} not recorded: {reason}')

    def discover(self) -> None:
        """Subscribe new topics, re-create mismatched subscriptions, add topics to the bag."""
        for topic, types in self._io.get_topic_names_and_types():
            if topic in self._stats.skipped or not self._wanted(topic) or topic in self._held:
                continue
            if len(types) != 1:
                self.skip(topic, f'it carries several types ({", ".join(types)})')
                continue
            offered = [i.qos_profile for i in self._io.get_publishers_info_by_topic(topic)]
            entry = self._subs.get(topic)
            if entry is not None and entry.msgtype != types[0]:
                self.skip(topic, f'its type changed from {entry.msgtype} to {types[0]}')
                continue
            if entry is None:
                if not offered:
                    continue  # only subscribers so far: nothing to record yet
                self.subscribe(topic, types[0], adapted_qos(offered, self._depth))
            elif offered and not qos_compatible(entry.qos, offered):
                new = adapted_qos(offered, self._depth)
                self._log.info(
                    f'topic {topic}: publisher QoS {new.reliability.name.lower()}/'
                    f'{new.durability.name.lower()}: subscription re-created to match'
                )
                self.subscribe(topic, types[0], new)
            entry = self._subs.get(topic)
            if entry is not None and not entry.added and offered:
                self._add_topic(entry, offered)

    def added(self, entry: Subscribed) -> bool:
        """Whether the bag has ``entry``'s topic, adding it now with its publishers' QoS."""
        if entry.added:
            return True
        offered = [i.qos_profile for i in self._io.get_publishers_info_by_topic(entry.topic)]
        return self._add_topic(entry, offered)

    def _add_topic(self, entry: Subscribed, offered: Sequence[QoSProfile]) -> bool:
        try:
            self._writer.add_topic(
                entry.topic, entry.msgtype, [qos_profile_dict(p) for p in offered]
            )
        except UnknownMessageTypeError as exc:
            with self._lock:
                self._subs.pop(entry.topic, None)
            if entry.sub is not None:
                self._io.destroy_subscription(entry.sub)
            self.skip(entry.topic, str(exc))
            return False
        entry.added = True
        return True


__all__ = ['RecorderSubscriptions', 'Subscribed']
