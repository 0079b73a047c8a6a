# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The one ``/diagnostics`` publisher every node uses.

:class:`NodeDiagnostics` publishes a node's :class:`~quadfloat_ros.safety.health.NodeHealth`
and any entries it adds, once per ``diagnostics.period_s`` of wall time, with rates per
second of sim time, never on a tick's path: docs/supervisor.md, Diagnostics of every
node.  A bridge's link statistics use the same class.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from quadfloat_ros.params import DiagnosticsParams
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.safety.diagnostics import DiagnosticEntry, Value
from quadfloat_ros.safety.health import HealthThresholds, NodeHealth

__all__ = ['DIAGNOSTICS_TOPIC', 'NodeDiagnostics', 'entry_to_msg', 'entry_from_msg']

#: Absolute, as ROS convention has it (``diagnostic_updater``).
DIAGNOSTICS_TOPIC = '/diagnostics'


def entry_to_msg(entry: DiagnosticEntry) -> DiagnosticStatus:
    """A :class:`DiagnosticEntry` as ``diagnostic_msgs/DiagnosticStatus``."""
    return DiagnosticStatus(
        level=bytes([entry.level]),
        name=entry.name,
        message=entry.message,
        hardware_id=entry.hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in entry.values],
    )


def entry_from_msg(msg: DiagnosticStatus) -> DiagnosticEntry:
    """A ``diagnostic_msgs/DiagnosticStatus`` as a :class:`DiagnosticEntry` (an unknown
    level reads as ERROR)."""
    raw = msg.level
    level = raw[0] if isinstance(raw, (bytes, bytearray)) else int(raw)
    return DiagnosticEntry(
        name=msg.name,
        level=level if level in (0, 1, 2, 3) else 2,
        message=msg.message,
        hardware_id=msg.hardware_id,
        values=tuple((kv.key, kv.value) for kv in msg.values),
    )


class NodeDiagnostics:
    """A node's health, published on ``/diagnostics`` once per ``period_s`` of wall time.

    :param node: the node (its fully qualified name names the entry).
    :param params: the ``diagnostics`` section (``period_s`` and the thresholds).
    :param now_ns: the node's sim time (default: its clock; the plant, whose clock is
        the wall, passes its simulator's time).
    :param values: more key/values for the node's entry (its counters), called at each
        publication.
    :param extra: more entries (the supervisor's), called with the sim time.
    :param suffix: the entry's name is ``<node>: <suffix>``.

    Example, in a node::

        self._diag = NodeDiagnostics(self, cfg['diagnostics'])
        self._diag.health.add_input('imu/raw', expected_hz=imu.rate_hz)
        ...
        self._diag.health.seen_in('imu/raw', stamp_ns)      # in the callback
    """

    def __init__(
        self,
        node: Node,
        params: DiagnosticsParams,
        *,
        now_ns: Callable[[], int] | None = None,
        values: Callable[[], Iterable[tuple[str, Value]]] | None = None,
        extra: Callable[[int], Sequence[DiagnosticEntry]] | None = None,
        suffix: str = 'health',
    ) -> None:
        self._node = node
        self._now = now_ns or (lambda: node.get_clock().now().nanoseconds)
        self._values = values
        self._extra = extra
        self.prefix = node.get_fully_qualified_name()
        self.health = NodeHealth(
            f'{self.prefix}: {suffix}',
            hardware_id=node.get_namespace(),
            thresholds=HealthThresholds.of(params),
            start_ns=max(0, self._now()),
        )
        self.published = 0
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos.DIAGNOSTICS)
        node.create_timer(
            float(params.period_s),
            self.publish,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )

    def entries(self) -> list[DiagnosticEntry]:
        """The node's entry and the extra ones, now."""
        now = max(self._now(), self.health.newest_ns)
        values = list(self._values()) if self._values is not None else []
        out = [self.health.entry(now, values)]
        if self._extra is not None:
            out += list(self._extra(now))
        return out

    def publish(self) -> None:
        """Publish one DiagnosticArray (the timer calls this)."""
        entries = self.entries()
        msg = DiagnosticArray()
        msg.header.stamp = messages.ns_to_stamp(max(self._now(), self.health.newest_ns))
        msg.status = [entry_to_msg(e) for e in entries]
        self._pub.publish(msg)
        self.published += 1
