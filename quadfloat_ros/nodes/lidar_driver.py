# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``lidar_driver``: two VL53L0X ranges + attitude -> planar position ``lidar/pose``.

Subscribes ``lidar/front/range``, ``lidar/left/range`` (sensor_msgs/Range) and
``imu/data`` (sensor_msgs/Imu, base_link); publishes ``lidar/pose``
(geometry_msgs/PoseWithCovarianceStamped in odom: x, y from the ranges, orientation
from the IMU, stamp of the ranges).

Unlike the paper's prototype, whose readings were offset by yaw and never corrected for
tilt, each range is a ray from the sensor's real position along its real axis (full
roll, pitch and yaw from the IMU) to the known wall geometry, and the position is the
one where both rays hit the wall at the measured distances
(``quadfloat_ros.control.estimation``).  A range pair is matched with the IMU sample of
the greatest stamp not after it, chosen once an IMU sample at or after that stamp has
arrived, so the choice does not depend on arrival order.
"""

from __future__ import annotations

import collections
import math

from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, Range

from quadfloat_ros.control.estimation import estimate_planar_position
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2

IMU_HISTORY = 200


class LidarDriverNode(Node):
    """Tilt- and yaw-compensated planar position from two ToF rangers."""

    def __init__(self, **kwargs) -> None:
        super().__init__('lidar_driver', **kwargs)
        cfg = declare_config(self, ['lidar', 'environment', 'plant', 'diagnostics'])
        lockstep = cfg['plant'].mode == 'lockstep'
        self._lidar = cfg['lidar']
        self._env = Environment(cfg['environment'])
        self._pair_tolerance_ns = int(0.5e9 / self._lidar.rate_hz)
        self._front: tuple[int, float] | None = None
        self._left: tuple[int, float] | None = None
        self._pending: collections.deque[tuple[int, float, float]] = collections.deque(maxlen=50)
        self._imu: collections.deque[tuple[int, tuple[float, ...]]] = collections.deque(
            maxlen=IMU_HISTORY
        )
        self._last_xy: tuple[float, float] | None = None
        self._lockstep = lockstep
        self.invalid = 0
        self.unmatched_attitudes = 0
        self.dropped = 0
        self._out = messages.planar_pose_writer()
        self._pub = self.create_publisher(PoseWithCovarianceStamped, 'lidar/pose', qos.SENSOR_PUB)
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
        sample = self._range('lidar/front/range', data)
        if sample is not None:
            self._health.seen_in('lidar/front/range', sample[0])
        self._front = sample or self._front
        self._pair()

    def _on_left(self, data: bytes) -> None:
        sample = self._range('lidar/left/range', data)
        if sample is not None:
            self._health.seen_in('lidar/left/range', sample[0])
        self._left = sample or self._left
        self._pair()

    def _pair(self) -> None:
        if self._front is None or self._left is None:
            return
        if abs(self._front[0] - self._left[0]) > self._pair_tolerance_ns:
            return
        stamp = max(self._front[0], self._left[0])
        self._pending.append((stamp, self._front[1], self._left[1]))
        self._front = self._left = None
        self._process()

    def _on_imu(self, data: bytes) -> None:
        try:
            ns, q, _, _, _ = messages.imu_sample_from_cdr(data)
        except messages.MessageError:
            return  # the imu_driver already dropped and reported such samples
        self._imu.append((ns, q))
        self._health.seen_in('imu/data', ns)
        self._process()

    def _attitude_for(self, stamp: int) -> tuple[float, ...] | None:
        """IMU orientation of the greatest stamp <= ``stamp``, once one >= it exists.

        In lockstep the plant samples the IMU at every tick, so that is the sample of
        the very stamp of the ranges; any other is a lost sample, logged and counted.
        """
        if not self._imu or self._imu[-1][0] < stamp:
            return None
        best = None
        best_t = None
        for t, q in self._imu:
            if t <= stamp:
                best, best_t = q, t
            else:
                break
        if self._lockstep and best_t != stamp:
            self.unmatched_attitudes += 1
            self.get_logger().error(
                f'lockstep: no imu/data stamped {stamp / 1e9:.3f} s for the ranges of that '
                f'stamp (unmatched so far: {self.unmatched_attitudes}); using '
                f'{"the oldest held" if best_t is None else f"{best_t / 1e9:.3f} s"}',
                throttle_duration_sec=1.0,
            )
        return best if best is not None else self._imu[0][1]

    def _process(self) -> None:
        while self._pending:
            stamp, front, left = self._pending[0]
            q = self._attitude_for(stamp)
            if q is None:
                return
            self._pending.popleft()
            self._publish(stamp, front, left, q)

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


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros lidar_driver``."""
    return run_node('lidar_driver', __doc__.splitlines()[0], LidarDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
