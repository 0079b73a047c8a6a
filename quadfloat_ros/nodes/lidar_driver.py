# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``lidar_driver``: two VL53L0X ranges + attitude -> planar position ``lidar/pose``.

The pose is where both measured rays, from the sensors' real mounts tilted by the IMU's
attitude, hit the known wall (:mod:`quadfloat_ros.control.estimation`); it is also the
graph's live TF.  Topics and parameters: ``lidar_driver --help``.
"""

from __future__ import annotations

import collections
import math
from typing import Any

from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, Range
from tf2_msgs.msg import TFMessage

from quadfloat_ros.control.estimation import estimate_planar_position
from quadfloat_ros.control.lidar_pairing import LidarPairing
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.frames import ODOM, odom_to_base, static_transforms
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.ros.tf import TF_STATIC_TOPIC, TF_TOPIC, encode_tf_message


class LidarDriverNode(WatchesQos, Node):
    """Tilt- and yaw-compensated planar position from two ToF rangers.

    Subscribes ``lidar/front/range``, ``lidar/left/range`` (sensor_msgs/Range) and
    ``imu/data`` (sensor_msgs/Imu, base_link); publishes ``lidar/pose``
    (geometry_msgs/PoseWithCovarianceStamped in odom: x, y from the ranges, orientation
    from the IMU, stamp of the ranges) and, as the graph's position estimator, the live TF:
    ``odom -> base_link`` of every pose on ``/tf`` and the sensor mounts on ``/tf_static``
    (``quadfloat_ros.model.frames``, every frame id with ``frames.prefix``).

    Unlike the paper's prototype, whose readings were offset by yaw and never corrected for
    tilt, each range is a ray from the sensor's real position along its real axis (full
    roll, pitch and yaw from the IMU) to the known wall geometry, and the position is the
    one where both rays hit the wall at the measured distances
    (``quadfloat_ros.control.estimation``).  The front and left ranges are paired by equal
    stamp from bounded buffers, and a pair is matched with the IMU sample of the greatest
    stamp not after it, chosen once an IMU sample at or after that stamp has arrived
    (``quadfloat_ros.control.lidar_pairing``): any arrival order, a transient-local history
    delivered topic by topic included, gives every pose.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('lidar_driver', **kwargs)
        cfg = declare_config(
            self, ['lidar', 'environment', 'plant', 'diagnostics', 'imu', 'frames']
        )
        self._prefix = cfg['frames'].prefix
        lockstep = cfg['plant'].mode == 'lockstep'
        self._lidar = cfg['lidar']
        self._env = Environment(cfg['environment'])
        # Ranges paired by stamp, attitudes matched, whatever the arrival order: a
        # buffer as deep as a history a writer can replay at once.
        self._pairing = LidarPairing(qos.HISTORY_DEPTH)
        self._last_xy: tuple[float, float] | None = None
        self._lockstep = lockstep
        self.invalid = 0
        self.unmatched_attitudes = 0
        self.dropped = 0
        #: Samples read per input topic (damaged ones included).
        self.received: collections.Counter[str] = collections.Counter()
        self._out = messages.planar_pose_writer(self._prefix + ODOM)
        self._pub = self.create_publisher(
            PoseWithCovarianceStamped, 'lidar/pose', qos.sensor_pub(lockstep)
        )
        # Live TF (tf2_ros' broadcaster profiles): odom -> base_link with every pose, the
        # sensor mounts once, latched; the same transforms a bag gets (model.frames).
        self._pub_tf = self.create_publisher(TFMessage, TF_TOPIC, qos.TF)
        self._pub_tf_static = self.create_publisher(TFMessage, TF_STATIC_TOPIC, qos.TF_STATIC)
        self._pub_tf_static.publish(
            encode_tf_message(static_transforms(cfg['imu'], self._lidar, self._prefix), 0)
        )
        self._create_diagnostics(cfg)
        self._create_inputs(lockstep)

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [
                ('unmatched_attitudes_total', self.unmatched_attitudes),
                ('dropped_total', self.dropped),
            ],
        )
        health = self._diag.health
        lidar_hz = self._lidar.rate_hz
        health.add_input('lidar/front/range', lidar_hz)
        health.add_input('lidar/left/range', lidar_hz)
        health.add_input('imu/data', cfg['plant'].control_rate_hz)
        health.add_output('lidar/pose', lidar_hz)
        health.add_fault('estimates_invalid')
        self._health = health

    def _create_inputs(self, lockstep: bool) -> None:
        # Ranges are subscribed first: when a range and an IMU sample are ready together
        # the executor takes the range first.  Raw: inputs are read from their bytes.
        sub_qos = qos.sensor_sub(lockstep)
        self.create_subscription(Range, 'lidar/front/range', self._on_front, sub_qos, raw=True)
        self.create_subscription(Range, 'lidar/left/range', self._on_left, sub_qos, raw=True)
        self.create_subscription(Imu, 'imu/data', self._on_imu, sub_qos, raw=True)

    def _range(self, topic: str, data: bytes) -> tuple[int, float] | None:
        try:
            return messages.range_from_cdr(data)
        except messages.MessageError as exc:
            self.dropped += 1
            self.get_logger().warning(
                f'{topic} sample dropped: {exc} (dropped so far: {self.dropped})',
                throttle_duration_sec=1.0,
            )
            return None

    def _on_front(self, data: bytes) -> None:
        self._on_range('front', data)

    def _on_left(self, data: bytes) -> None:
        self._on_range('left', data)

    def _on_range(self, side: str, data: bytes) -> None:
        topic = f'lidar/{side}/range'
        self.received[topic] += 1
        sample = self._range(topic, data)
        if sample is None:
            return
        self._health.seen_in(topic, sample[0])
        self._pairing.add_range(side, *sample)
        self._process()

    def _on_imu(self, data: bytes) -> None:
        self.received['imu/data'] += 1
        try:
            ns, q, _, _, _ = messages.imu_sample_from_cdr(data)
        except messages.MessageError:
            return  # the imu_driver already dropped and reported such samples
        self._pairing.add_attitude(ns, q)
        self._health.seen_in('imu/data', ns)
        self._process()

    def _process(self) -> None:
        """Publish every pair whose attitude is decided.

        In lockstep the plant samples the IMU at every tick, so the attitude has the
        very stamp of the ranges; any other is a lost sample, logged and counted.
        """
        for pair in self._pairing.ready():
            if self._lockstep and not pair.exact:
                self.unmatched_attitudes += 1
                used = pair.attitude_stamp_ns
                self.get_logger().error(
                    f'lockstep: no imu/data stamped {pair.stamp_ns / 1e9:.3f} s for the ranges '
                    f'of that stamp (unmatched so far: {self.unmatched_attitudes}); using '
                    f'{"the oldest held" if used is None else f"{used / 1e9:.3f} s"}',
                    throttle_duration_sec=1.0,
                )
            self._publish(pair.stamp_ns, pair.front_m, pair.left_m, pair.attitude)

    def _publish(self, stamp: int, front: float, left: float, q: tuple[float, ...]) -> None:
        roll, pitch, yaw = euler_from_quaternion(q)
        est = estimate_planar_position(
            front, left, roll, pitch, yaw, self._env, self._lidar, prior_xy=self._last_xy
        )
        self._health.seen_out('lidar/pose', stamp)
        if not est.valid:
            self.invalid += 1
            self._health.fault('estimates_invalid', stamp)
            self.get_logger().warning(
                f'no position from the LiDAR at t = {stamp / 1e9:.3f} s: {est.reason}',
                throttle_duration_sec=1.0,
            )
            # Still one pose per sample (consumers can tell the sample was taken), with
            # the 'not measured' variance on both axes.
            x, y = self._last_xy if self._last_xy else (0.0, 0.0)
            self._send_tf(stamp, x, y, q)
            self._pub.publish(
                self._out.write(
                    stamp, x, y, q, UNOBSERVED_VARIANCE_M2, UNOBSERVED_VARIANCE_M2, 0.0
                )
            )
            return
        cov = est.covariance
        x, var_x = est.x_m, float(cov[0][0])
        if not est.x_observable or not math.isfinite(x):
            x = self._last_xy[0] if self._last_xy else 0.0
            var_x = UNOBSERVED_VARIANCE_M2
        y, var_y = est.y_m, float(cov[1][1])
        if not est.y_observable or not math.isfinite(y):
            y = self._last_xy[1] if self._last_xy else 0.0
            var_y = UNOBSERVED_VARIANCE_M2
        var_xy = float(cov[0][1]) if est.x_observable and est.y_observable else 0.0
        self._last_xy = (x, y)
        self._send_tf(stamp, x, y, q)
        self._pub.publish(
            self._out.write(
                stamp,
                x,
                y,
                q,
                min(var_x, UNOBSERVED_VARIANCE_M2),
                min(var_y, UNOBSERVED_VARIANCE_M2),
                var_xy,
            )
        )

    def _send_tf(self, stamp: int, x: float, y: float, q: tuple[float, ...]) -> None:
        """``odom -> base_link`` of this estimate (z = 0, the rest waterline, as the pose)."""
        self._pub_tf.publish(
            encode_tf_message([odom_to_base((x, y, 0.0), q, self._prefix)], stamp)
        )


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros lidar_driver``."""
    return run_node('lidar_driver', __doc__.splitlines()[0], LidarDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
