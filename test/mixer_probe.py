# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Probe publishers of the mixer node's supervisor inputs (imu/data, both ranges,
lidar/pose, setpoint; a mission's ``mission/status``), for tests that drive the mixer
alone."""

import math

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Bool

from quadfloat_ros.ros import messages, qos

LEVEL = (0.0, 0.0, 0.0, 1.0)
# Ranges both rangers read at the pool centre (finite: the pre-arm check passes).
RANGE_M = 1.0
MEASURED_VARIANCE_M2 = 1e-4


def mission_status_msg(ns, frame, level, message, values, hardware_id='example_pipe'):
    """A ``mission/status`` array as the mission node sends it: one status named
    ``mission`` (level OK running or done, WARN hold, ERROR stopped; the phase as the
    message; string values)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray()
    msg.header.stamp = messages.ns_to_stamp(ns)
    msg.header.frame_id = frame
    status = DiagnosticStatus(
        level=bytes([level]), name='mission', message=message, hardware_id=hardware_id
    )
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    msg.status = [status]
    return msg


def roll_quaternion(roll_rad):
    """x y z w of a pure roll."""
    return (math.sin(0.5 * roll_rad), 0.0, 0.0, math.cos(0.5 * roll_rad))


class SupervisorInputs:
    """Publishes what the mixer's supervisor reads; ``tick(ns)`` sends one sample of each."""

    def __init__(self, ros, node, boundary_ready=True):
        self.ros = ros
        self.node = node
        self.boundary = ros.publisher(Bool, 'boundary/ready', qos.LATCHED)
        self.imu = ros.publisher(Imu, 'imu/data', qos.PUBLISHER)
        self.front = ros.publisher(Range, 'lidar/front/range', qos.PUBLISHER)
        self.left = ros.publisher(Range, 'lidar/left/range', qos.PUBLISHER)
        self.pose = ros.publisher(PoseWithCovarianceStamped, 'lidar/pose', qos.PUBLISHER)
        self.setpoint_pub = ros.publisher(PoseStamped, 'setpoint', qos.SETPOINT)
        for topic in (
            'imu/data',
            'lidar/front/range',
            'lidar/left/range',
            'lidar/pose',
            'setpoint',
            'boundary/ready',
        ):
            ros.wait_for_subscribers(topic)
        if boundary_ready is not None:
            self.ready(boundary_ready)

    def ready(self, value=True):
        """Publish ``boundary/ready`` (latched) and wait until the mixer holds it."""
        self.boundary.publish(Bool(data=value))
        assert self.ros.spin_until(
            lambda: self.node.supervisor.boundary_ready == value and self.node.boundary_known
        ), 'the mixer did not receive boundary/ready'

    def setpoint(self, ns=0, x=0.0, y=0.0, yaw=0.0):
        self.setpoint_pub.publish(messages.setpoint_msg(ns, x, y, yaw))

    def imu_sample(self, ns, quat=LEVEL, wait=True):
        """One ``imu/data`` sample (a NaN in ``quat`` makes it non-finite)."""
        msg = messages.imu_msg(
            ns,
            'base_link',
            LEVEL,
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 9.81),
            (1e-4,) * 3,
            (1e-4,) * 3,
            (1e-2,) * 3,
        )
        o = msg.orientation
        o.x, o.y, o.z, o.w = quat
        self.imu.publish(msg)
        if wait:
            self._wait('imu', ns)

    def ranges(self, ns, front=RANGE_M, left=RANGE_M, wait=True):
        """Both ranges stamped ``ns``."""
        for pub, frame, value in (
            (self.front, 'lidar_front', front),
            (self.left, 'lidar_left', left),
        ):
            pub.publish(messages.range_msg(ns, frame, value, 0.44, 0.03, 2.0))
        if wait:
            self._wait('front', ns)
            self._wait('left', ns)

    def pose_sample(self, ns, x=0.0, y=0.0, valid=True, quat=LEVEL, wait=True):
        """One ``lidar/pose``; ``valid=False`` carries the 'not measured' variance."""
        var = MEASURED_VARIANCE_M2 if valid else messages.UNOBSERVED_VARIANCE_M2
        self.pose.publish(messages.planar_pose_msg(ns, x, y, quat, var, var))
        if wait:
            self._wait('pose', ns)

    def _wait(self, stream, ns):
        assert self.ros.spin_until(lambda: self.node.received(stream, ns)), (
            f'the mixer did not receive {stream} stamped {ns}'
        )

    def tick(self, ns, quat=LEVEL, x=0.0, y=0.0, range_m=RANGE_M, pose_valid=True):
        """One sample of each sensor stream, stamped ``ns``."""
        self.imu_sample(ns, quat, wait=False)
        self.ranges(ns, range_m, range_m, wait=False)
        self.pose_sample(ns, x, y, pose_valid, quat, wait=False)
        assert self.ros.spin_until(
            lambda: all(
                self.node.received(stream, ns) for stream in ('imu', 'front', 'left', 'pose')
            )
        ), f'the mixer did not receive the inputs stamped {ns}'
