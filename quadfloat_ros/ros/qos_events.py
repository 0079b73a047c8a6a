# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""An incompatible QoS said once, clearly: which topic, which node, what to change.

A node class that lists :class:`WatchesQos` before ``Node`` answers rclpy's
incompatible-QoS events by naming the other node (looked up in the ROS graph), the
policy and the contract's profile, once per topic and node; in lockstep an unreachable
subscription stops the node with :class:`IncompatibleQos` (docs/qos.md).  Ours: the
look-up and the wording; the events are rclpy's.
"""

from __future__ import annotations

from collections.abc import Callable
import functools
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import (
    DurabilityPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
    qos_policy_name_from_kind,
)

from quadfloat_ros.ros.errors import IncompatibleQos

__all__ = ['LOOKUP_S', 'IncompatibleQos', 'WatchesQos', 'describe_profile']

#: How long the other side is looked for in the graph after the event (wall seconds).
LOOKUP_S = 2.0
_LOOKUP_PERIOD_S = 0.1
#: ROS's own topics: not part of the graph's contract.
_SYSTEM_TOPICS = ('/parameter_events', '/rosout')
#: What the graph lists for an endpoint whose node discovery has not told yet.
_UNKNOWN = '_NODE_NAME_UNKNOWN_'


def describe_profile(profile: QoSProfile) -> str:
    """Reliability and durability of ``profile`` in words (what decides a match here)."""
    reliability = {
        ReliabilityPolicy.RELIABLE: 'reliable',
        ReliabilityPolicy.BEST_EFFORT: 'best effort',
    }.get(profile.reliability, str(profile.reliability.name).lower())
    durability = {
        DurabilityPolicy.TRANSIENT_LOCAL: 'transient local',
        DurabilityPolicy.VOLATILE: 'volatile',
    }.get(profile.durability, str(profile.durability.name).lower())
    return f'{reliability}, {durability}'


def _profile(qos: QoSProfile | int) -> QoSProfile:
    return qos if isinstance(qos, QoSProfile) else QoSProfile(depth=int(qos))


class WatchesQos:
    """Mixin for an ``rclpy`` node: incompatible QoS on any of its topics, said once.

    List it before ``Node`` (or ``LifecycleNode``): ``class ImuDriverNode(WatchesQos,
    Node)``.  A publisher or subscription created with ``event_callbacks`` of its own
    keeps those.
    """

    def create_subscription(
        self, msg_type, topic, callback, qos_profile, *, event_callbacks=None, **kwargs
    ):
        """``Node.create_subscription``, with the incompatible-QoS event watched."""
        if event_callbacks is None and topic not in _SYSTEM_TOPICS:
            event_callbacks = SubscriptionEventCallbacks(
                incompatible_qos=functools.partial(
                    self._on_incompatible_qos, 'subscription', topic, _profile(qos_profile)
                )
            )
        return super().create_subscription(  # type: ignore[misc]
            msg_type, topic, callback, qos_profile, event_callbacks=event_callbacks, **kwargs
        )

    def create_publisher(self, msg_type, topic, qos_profile, *, event_callbacks=None, **kwargs):
        """``Node.create_publisher``, with the incompatible-QoS event watched."""
        if event_callbacks is None and topic not in _SYSTEM_TOPICS:
            event_callbacks = PublisherEventCallbacks(
                incompatible_qos=functools.partial(
                    self._on_incompatible_qos, 'publisher', topic, _profile(qos_profile)
                )
            )
        return super().create_publisher(  # type: ignore[misc]
            msg_type, topic, qos_profile, event_callbacks=event_callbacks, **kwargs
        )

    def create_lifecycle_publisher(
        self, msg_type, topic, qos_profile, *, event_callbacks=None, **kwargs
    ):
        """``LifecycleNode.create_lifecycle_publisher``, with the event watched too (rclpy
        builds it through ``Node.create_publisher`` directly, past the override above)."""
        if event_callbacks is None and topic not in _SYSTEM_TOPICS:
            event_callbacks = PublisherEventCallbacks(
                incompatible_qos=functools.partial(
                    self._on_incompatible_qos, 'publisher', topic, _profile(qos_profile)
                )
            )
        return super().create_lifecycle_publisher(  # type: ignore[misc]
            msg_type, topic, qos_profile, event_callbacks=event_callbacks, **kwargs
        )

    @property
    def qos_incompatible(self) -> list[str]:
        """Every incompatible-QoS error logged so far (one line each)."""
        return self.__dict__.setdefault('_qos_lines', [])

    def _on_incompatible_qos(self, side: str, topic: str, profile: QoSProfile, event: Any) -> None:
        """rclpy's event: find the other side, then say it (see the module docstring)."""
        node: Any = self
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        try:
            resolved = node.resolve_topic_name(topic)
        except Exception:  # a name rclpy created the endpoint with
            resolved = topic
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        deadline = steady.now().nanoseconds + int(LOOKUP_S * 1e9)
        timer_box: list[Any] = []

        def attempt() -> None:
            others = self._incompatible_others(side, resolved, profile)
            last = steady.now().nanoseconds >= deadline
            if not last and (not others or any(_UNKNOWN in name for name, _ in others)):
                return  # discovery has not listed it (or its node) yet: try again
            if timer_box:
                node.destroy_timer(timer_box.pop())
            self._say_incompatible(side, resolved, profile, policy, others)

        timer_box.append(node.create_timer(_LOOKUP_PERIOD_S, attempt, clock=steady))
        attempt()

    def _incompatible_others(
        self, side: str, topic: str, profile: QoSProfile
    ) -> list[tuple[str, QoSProfile]]:
        node: Any = self
        if side == 'subscription':
            infos = node.get_publishers_info_by_topic(topic)
            check: Callable[[QoSProfile], Any] = lambda other: qos_check_compatible(  # noqa: E731
                other, profile
            )
        else:
            infos = node.get_subscriptions_info_by_topic(topic)
            check = lambda other: qos_check_compatible(profile, other)  # noqa: E731
        me = (node.get_namespace().rstrip('/'), node.get_name())
        found = []
        for info in infos:
            who = (info.node_namespace.rstrip('/'), info.node_name)
            if who == me:
                continue
            if check(info.qos_profile)[0] == QoSCompatibility.ERROR:
                found.append((f'{who[0]}/{who[1]}', info.qos_profile))
        return found

    def _say_incompatible(
        self,
        side: str,
        topic: str,
        profile: QoSProfile,
        policy: str,
        others: list[tuple[str, QoSProfile]],
    ) -> None:
        node: Any = self
        reported: set[tuple[str, str, str]] = self.__dict__.setdefault('_qos_reported', set())
        names = sorted({name for name, _ in others}) or ['a node not yet listed in the graph']
        key = (side, topic, ', '.join(names))
        if key in reported:
            return
        reported.add(key)
        mode = node.get_parameter('plant.mode').value if node.has_parameter('plant.mode') else None
        me = f'{node.get_namespace().rstrip("/")}/{node.get_name()}'
        contract = f'the contract (quadfloat_ros.ros.qos{f", plant.mode {mode}" if mode else ""})'
        mine = f'{describe_profile(profile)}, depth {profile.depth}'
        verb = 'offers' if side == 'subscription' else 'requests'
        theirs = (
            ', '.join(f'{name} {verb} {describe_profile(p)}' for name, p in others) or names[0]
        )
        if side == 'subscription':
            hint = (
                ' (a REP 2003 sensor-data publisher, best effort and volatile, needs '
                'plant.mode realtime)'
                if mode == 'lockstep'
                else ''
            )
            line = (
                f'incompatible QoS on {topic}, policy {policy}: publisher {theirs}; {contract} '
                f'asks for {mine}, so nothing it publishes reaches {me}: publish {topic} '
                f'{describe_profile(profile)}{hint}'
            )
        else:
            line = (
                f'incompatible QoS on {topic}, policy {policy}: subscription {theirs}; '
                f'{contract} offers {mine}, so it receives nothing from {me}'
            )
        self.qos_incompatible.append(line)
        node.get_logger().error(line)
        if (
            side == 'subscription'
            and mode == 'lockstep'
            and not self._compatible_publishers(topic, profile)
        ):
            raise IncompatibleQos(
                f'{line}; in lockstep the graph cannot make progress without it: stopping'
            )

    def _compatible_publishers(self, topic: str, profile: QoSProfile) -> int:
        """Publishers of ``topic`` this subscription matches (a stray one aside, the
        graph's own may still be there: then the lockstep goes on)."""
        node: Any = self
        return sum(
            qos_check_compatible(info.qos_profile, profile)[0] != QoSCompatibility.ERROR
            for info in node.get_publishers_info_by_topic(topic)
        )
