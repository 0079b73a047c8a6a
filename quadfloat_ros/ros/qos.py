# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Every QoS profile of the graph, chosen once.

Publishers of data (samples, poses, wrenches, thrust commands, ground truth) are
RELIABLE and TRANSIENT_LOCAL with a history of ``HISTORY_DEPTH``: any subscriber
matches them, and a reader that matches late still receives what was sent before.

Subscriptions depend on the plant's mode (``plant.mode``), which every node reads:

- **lockstep**: every subscription is reliable and transient local (``LOCKSTEP_SUB``).
  A DDS match completes on the two sides at different moments, so a sample published
  while a reader is still connecting reaches it from the writer's history instead of
  being dropped, and reliable delivery brings every sample of a writer, in order, to a
  process that was descheduled.  Each tick's computation therefore sees exactly the
  values scheduled for it, whatever the load or the start-up order.
- **realtime** (the vehicle): sensor subscriptions are BEST_EFFORT and volatile
  (``SENSOR_SUB``), so they also match a best-effort micro-ROS publisher on the Teensy
  and never see samples older than their own start; command subscriptions are reliable
  and volatile (``COMMAND``).  A late or lost sample is a counted event there.

Setpoints are transient local with a deep history, so a controller that starts late
still receives the whole sequence; ``/clock`` is reliable and volatile.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: History of every data publisher and lockstep subscription: more samples than a
#: lockstep graph ever has in flight (one a tick, the plant waits for each answer).
HISTORY_DEPTH = 100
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

#: ``/diagnostics`` (DiagnosticArray, 1 Hz of wall time): reliable and volatile, depth
#: 10, as ROS's diagnostic_updater publishes and the aggregator subscribes; a late
#: reader waits for the next second instead of replaying old health.
DIAGNOSTICS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Names kept for the publishers' roles (all the same profile).
SENSOR_PUB = PUBLISHER
STATE = PUBLISHER


def sensor_sub(lockstep: bool) -> QoSProfile:
    """QoS of a subscription to samples or poses in the given mode."""
    return LOCKSTEP_SUB if lockstep else SENSOR_SUB


def command_sub(lockstep: bool) -> QoSProfile:
    """QoS of a subscription to wrenches or thrust commands in the given mode."""
    return LOCKSTEP_SUB if lockstep else COMMAND


# For the README's topic table: profile name -> one-line description.
DESCRIPTIONS = {
    'PUBLISHER': f'reliable, transient local, keep last {HISTORY_DEPTH}',
    'LOCKSTEP_SUB': f'reliable, transient local, keep last {HISTORY_DEPTH}',
    'SENSOR_SUB': 'best effort, volatile, keep last 10',
    'COMMAND': 'reliable, volatile, keep last 10',
    'SETPOINT': f'reliable, transient local, keep last {SETPOINT_DEPTH}',
    'CLOCK': 'reliable, volatile, keep last 10',
    'LATCHED': 'reliable, transient local, keep last 1',
    'DIAGNOSTICS': 'reliable, volatile, keep last 10',
}
