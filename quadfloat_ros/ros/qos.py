# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Every QoS profile of the graph, chosen once.

Publishers and subscriptions by ``plant.mode`` (lockstep: reliable, transient local;
real time: REP 2003 sensor data and short-lived commands), the latched, setpoint and TF
profiles, and the recorder's and player's QoS matching (:func:`adapted_qos`,
:func:`playback_qos`).  Why each: docs/qos.md; the topics they go on: the README's table.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.qos_overriding_options import QoSOverridingOptions, QoSPolicyKind

#: History of every data publisher and lockstep subscription: more samples than a
#: lockstep graph ever has in flight (one a tick, the plant waits for each answer), and
#: 10 s of samples at the 100 Hz tick for a reader whose side of the match completes
#: late (a recorder on a loaded machine: what it matched late, it still gets from t = 0).
HISTORY_DEPTH = 1000
#: Longest setpoint sequence a scenario may publish (the scenario node checks).
SETPOINT_DEPTH = 10000

PUBLISHER = QoSProfile(
    depth=HISTORY_DEPTH,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# A lockstep subscription asks for exactly what the publishers offer.
LOCKSTEP_SUB = PUBLISHER
SENSOR_SUB = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
COMMAND = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
SETPOINT = QoSProfile(
    depth=SETPOINT_DEPTH,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: The plant's ``/clock`` publisher: the data publishers' profile (see the module
#: docstring); volatile, a recorder matched late lost the first ticks of sim time.
CLOCK_PUB = PUBLISHER
#: What the nodes subscribe ``/clock`` with (matches ``CLOCK_PUB`` and a volatile one).
CLOCK = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: A latched state (``supervisor/state``): the newest one only, also for late joiners
#: (like nav2's ``amcl_pose_qos``).
LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: tf2_ros' ``DynamicBroadcasterQoS`` and ``StaticBroadcasterQoS`` (a late subscriber,
#: or ``ros2 bag play``, still gets the static transforms).
TF = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
TF_STATIC = LATCHED

#: ``/diagnostics`` (DiagnosticArray, 1 Hz of wall time): reliable and volatile, depth
#: 10, as ROS's diagnostic_updater publishes and the aggregator subscribes; a late
#: reader waits for the next second instead of replaying old health.
DIAGNOSTICS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: The vehicle's ``battery`` (sensor_msgs/BatteryState from the Teensy bridge): rclpy's
#: sensor-data profile (best effort, volatile, keep last 5), REP 2003 for a driver.
BATTERY = QoSProfile(
    depth=5,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

# Names kept for the publishers' roles (all the same profile).
SENSOR_PUB = PUBLISHER
STATE = PUBLISHER

#: Real time (the vehicle): a sensor's samples as REP 2003 asks a driver to publish
#: them: rclpy's own ``qos_profile_sensor_data`` (best effort, volatile, keep last 5), a
#: late joiner gets the next sample, never seconds of stale ones.  Always handed out
#: through :func:`_fresh` (rclpy writes overrides into the profile it is given).
SENSOR_DATA = qos_profile_sensor_data

#: What a user may change on a boundary publisher from a parameters file
#: (``qos_overrides./NS/imu/raw.publisher.reliability: best_effort``...; read at start).
OVERRIDABLE = QoSOverridingOptions(
    policy_kinds=(
        QoSPolicyKind.HISTORY,
        QoSPolicyKind.DEPTH,
        QoSPolicyKind.RELIABILITY,
        QoSPolicyKind.DURABILITY,
    )
)


def _fresh(profile: QoSProfile) -> QoSProfile:
    # rclpy writes a publisher's qos_overrides into the profile it is given: every
    # publisher gets a copy, so that no override reaches another or these constants.
    return QoSProfile(
        history=profile.history,
        depth=profile.depth,
        reliability=profile.reliability,
        durability=profile.durability,
    )


def sensor_pub(lockstep: bool) -> QoSProfile:
    """QoS of a publisher of samples or poses (imu/raw, ranges, imu/data, lidar/pose).

    Lockstep: the data publishers' reliable, transient-local history; real time (the
    plant at the wall clock, the Teensy bridge): :data:`SENSOR_DATA`.  A new profile
    each call (one per publisher).
    """
    return _fresh(PUBLISHER if lockstep else SENSOR_DATA)


def command_pub(lockstep: bool) -> QoSProfile:
    """QoS of a publisher of wrenches or thrust commands: lockstep's history, or in real
    time reliable and volatile with a short history (:data:`COMMAND`): a late joiner
    never gets old thrust commands."""
    return _fresh(PUBLISHER if lockstep else COMMAND)


def state_pub(lockstep: bool) -> QoSProfile:
    """QoS of ``sim/ground_truth`` and ``/clock``: the data publishers' history in both
    modes.  Only a simulation has them (the vehicle has neither), and a recording starts
    on them (the plant waits for the recorder's ``sim/ground_truth``, the bag's log
    times follow ``/clock``), so a recorder that matched late still gets them from
    t = 0 in real time too."""
    del lockstep  # the same in both modes (see above)
    return _fresh(PUBLISHER)


def sensor_sub(lockstep: bool) -> QoSProfile:
    """QoS of a subscription to samples or poses in the given mode."""
    return LOCKSTEP_SUB if lockstep else SENSOR_SUB


def command_sub(lockstep: bool) -> QoSProfile:
    """QoS of a subscription to wrenches or thrust commands in the given mode."""
    return LOCKSTEP_SUB if lockstep else COMMAND


#: rosbag2's encoding of an infinite duration (RMW_DURATION_INFINITE) in metadata.
_INFINITE_NS = 2**63 - 1
#: Smallest history of a player's publisher.
_MIN_PLAYBACK_DEPTH = 10


def _duration_dict(ns: int) -> dict[str, int]:
    ns = _INFINITE_NS if ns >= _INFINITE_NS or ns < 0 else int(ns)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_profile_dict(profile: QoSProfile) -> dict[str, Any]:
    """Return one offered QoS profile in the rosbag2 (version 9) metadata form.

    :param profile: a publisher's QoS from ``get_publishers_info_by_topic`` (history
        and depth are not propagated by DDS: they come back as unknown and 0).
    :return: mapping with the nine rosbag2 keys.
    """

    def name(policy: Any) -> str:
        return str(policy.name if hasattr(policy, 'name') else policy).lower()

    return {
        'history': name(profile.history),
        'depth': int(profile.depth),
        'reliability': name(profile.reliability),
        'durability': name(profile.durability),
        'deadline': _duration_dict(profile.deadline.nanoseconds),
        'lifespan': _duration_dict(profile.lifespan.nanoseconds),
        'liveliness': name(profile.liveliness),
        'liveliness_lease_duration': _duration_dict(profile.liveliness_lease_duration.nanoseconds),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def adapted_qos(
    offered: Sequence[QoSProfile], depth: int, default: QoSProfile | None = None
) -> QoSProfile:
    """Return the subscription QoS that matches every offered profile (as rosbag2 does).

    :param offered: the publishers' QoS; empty when none is known yet.
    :param depth: history depth of the subscription (keep last).
    :param default: QoS to use when nothing is offered (default reliable, volatile).
    :return: reliable only if every publisher is reliable, transient local only if
        every publisher is (so a late start still gets a latched history).
    """
    if not offered:
        base = default or QoSProfile(depth=depth)
        reliability, durability = base.reliability, base.durability
    else:
        reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
        latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
        reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=reliability,
        durability=durability,
    )


def qos_compatible(sub: QoSProfile, offered: Sequence[QoSProfile]) -> bool:
    """Say whether a subscription with ``sub`` matches every offered profile.

    :param sub: the subscription's QoS.
    :param offered: the publishers' QoS.
    :return: False if any publisher is best effort while ``sub`` is reliable, or
        volatile while ``sub`` is transient local (DDS would not connect them).
    """
    reliable = sub.reliability == ReliabilityPolicy.RELIABLE
    latched = sub.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return not any(
        (reliable and p.reliability == ReliabilityPolicy.BEST_EFFORT)
        or (latched and p.durability == DurabilityPolicy.VOLATILE)
        for p in offered
    )


def playback_qos(profiles: Sequence[Mapping[str, Any]]) -> QoSProfile:
    """Return the publisher QoS for a topic recorded with ``profiles``.

    :param profiles: offered QoS profiles from the bag's metadata (may be empty).
    :return: reliable unless every recorded publisher was best effort; transient local
        if any was; keep last, depth the largest recorded depth (at least 10).
    """
    best_effort = bool(profiles) and all(
        str(p.get('reliability', '')).lower() == 'best_effort' for p in profiles
    )
    latched = any(str(p.get('durability', '')).lower() == 'transient_local' for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max([_MIN_PLAYBACK_DEPTH] + [int(p.get('depth') or 0) for p in profiles]),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


# For the README's topic table: profile name -> one-line description.
DESCRIPTIONS = {
    'PUBLISHER': f'reliable, transient local, keep last {HISTORY_DEPTH}',
    'LOCKSTEP_SUB': f'reliable, transient local, keep last {HISTORY_DEPTH}',
    'SENSOR_SUB': 'best effort, volatile, keep last 10',
    'COMMAND': 'reliable, volatile, keep last 10',
    'SETPOINT': f'reliable, transient local, keep last {SETPOINT_DEPTH}',
    'CLOCK_PUB': f'reliable, transient local, keep last {HISTORY_DEPTH}',
    'CLOCK': 'reliable, volatile, keep last 10',
    'LATCHED': 'reliable, transient local, keep last 1',
    'DIAGNOSTICS': 'reliable, volatile, keep last 10',
    'SENSOR_DATA': 'best effort, volatile, keep last 5',
}
