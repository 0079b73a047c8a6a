# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``disturbance_estimator``: the external force on x, y and yaw -> ``disturbance/estimate``.

The Kalman filter of :class:`~quadfloat_ros.control.disturbance_observer.DisturbanceEstimator`
fed as the pure closed loop feeds it (docs/disturbances.md, "Timing"): each tick's
``imu/data`` attitude and ``mixer/achieved_wrench`` advance it over that tick, each
``lidar/pose`` (with the IMU heading of its stamp) corrects it and is answered by an
estimate of its stamp, in odom.  Inputs are taken in stamp order whatever their arrival
order; in lockstep a tick waits for its pose.  Started when
``disturbance_estimator.enabled`` or ``controller.disturbance_feedforward``.  Topics and
parameters: ``disturbance_estimator --help``.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu

from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator
from quadfloat_ros.control.errors import ObserverInputError
from quadfloat_ros.model.frames import ODOM
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.sim.schedule import LidarSchedule

#: Real time: ticks a pose or an achieved wrench is waited for (by the IMU samples that
#: have come since) before it counts as lost: the LiDAR driver's and the mixer's answers
#: come after the next IMU sample on a loaded host.
REALTIME_WAIT_TICKS = 5


class DisturbanceEstimatorNode(WatchesQos, Node):
    """The force of the water (and anything else unmodelled) on the hull.

    Subscribes ``imu/data``, ``lidar/pose`` and ``mixer/achieved_wrench``; publishes
    ``disturbance/estimate`` (geometry_msgs/WrenchStamped in odom: force x, y in N,
    torque z in N m; the rest zero), one per LiDAR sample, of its stamp.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('disturbance_estimator', **kwargs)
        cfg = declare_config(
            self,
            ['vehicle', 'plant', 'lidar', 'disturbance_estimator', 'diagnostics', 'frames'],
        )
        plant = cfg['plant']
        self._lockstep = plant.mode == 'lockstep'
        self._filter = DisturbanceEstimator(cfg['vehicle'], plant, cfg['disturbance_estimator'])
        self._tick_ns = self._filter.tick_ns
        # Which ticks sample the LiDAR: a tick is not predicted past before its pose.
        self._schedule = LidarSchedule(plant.control_rate_hz, cfg['lidar'].rate_hz)
        self._attitudes: dict[int, tuple[float, float, float]] = {}
        self._achieved: dict[int, tuple[float, float, float, float]] = {}
        self._poses: dict[int, tuple[float, float] | None] = {}
        self._last_achieved: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._corrected_ns: int | None = None
        self._newest_imu_ns = -1
        self.published = 0
        self.skipped_poses = 0
        self._out = messages.disturbance_writer(cfg['frames'].prefix + ODOM)
        self._pub = self.create_publisher(
            WrenchStamped, 'disturbance/estimate', qos.sensor_pub(self._lockstep)
        )
        self._create_diagnostics(cfg)
        sub = qos.sensor_sub(self._lockstep)
        self.create_subscription(
            PoseWithCovarianceStamped, 'lidar/pose', self._on_pose, sub, raw=True
        )
        self.create_subscription(
            WrenchStamped,
            'mixer/achieved_wrench',
            self._on_achieved,
            qos.command_sub(self._lockstep),
            raw=True,
        )
        self.create_subscription(Imu, 'imu/data', self._on_imu, sub, raw=True)

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [
                ('estimates_total', self.published),
                ('poses_skipped_total', self.skipped_poses),
            ],
        )
        health = self._diag.health
        control_hz = cfg['plant'].control_rate_hz
        health.add_input('imu/data', control_hz)
        health.add_input('lidar/pose', cfg['lidar'].rate_hz)
        health.add_input('mixer/achieved_wrench', control_hz)
        health.add_output('disturbance/estimate', cfg['lidar'].rate_hz)
        self._health = health

    def _on_imu(self, data: bytes) -> None:
        try:
            ns, q, _, _, _ = messages.imu_sample_from_cdr(data)
        except messages.MessageError:
            return  # the imu_driver already dropped and reported such samples
        self._health.seen_in('imu/data', ns)
        self._attitudes[ns] = euler_from_quaternion(q)
        self._newest_imu_ns = max(self._newest_imu_ns, ns)
        self._process()

    def _on_pose(self, data: bytes) -> None:
        try:
            ns, x, y, var_x, var_y = messages.planar_pose_from_cdr(data)
        except messages.MessageError as exc:
            self.get_logger().warning(f'lidar/pose ignored: {exc}', throttle_duration_sec=1.0)
            return
        self._health.seen_in('lidar/pose', ns)
        # As the controller reads it: a pose with neither axis measured has no position.
        valid = var_x < UNOBSERVED_VARIANCE_M2 or var_y < UNOBSERVED_VARIANCE_M2
        self._poses[ns] = (x, y) if valid else None
        self._process()

    def _on_achieved(self, data: bytes) -> None:
        try:
            ns, achieved = messages.wrench_from_cdr(data)
        except messages.MessageError:
            return
        self._health.seen_in('mixer/achieved_wrench', ns)
        self._achieved[ns] = achieved
        self._process()

    def _process(self) -> None:
        """Run the filter as far as the inputs in hand allow, in stamp order."""
        try:
            while self._step():
                pass
        except ObserverInputError as exc:
            self.get_logger().error(f'disturbance estimate failed: {exc}')
        self._trim()

    def _step(self) -> bool:
        """One correction or one prediction, if its inputs are in; False: wait."""
        t = self._filter.t_ns
        if t is None:  # not started: each pose answered (zero) until one has a position
            if not self._poses:
                return False
            first = min(self._poses)
            if first not in self._attitudes:
                return False
            self._correct(first)
            return True
        if t in self._poses and self._corrected_ns != t:
            if t not in self._attitudes:
                return False
            self._correct(t)
            return True
        if t not in self._attitudes:
            return False
        later = self._newest_imu_ns >= t + REALTIME_WAIT_TICKS * self._tick_ns
        if self._schedule.is_sample(t) and self._corrected_ns != t:
            # Lockstep: the pose of this tick always comes; wait for it.  Real time: a
            # pose lost in transit is given up once a later sample is in.
            if self._lockstep or not later:
                return False
            self.skipped_poses += 1
        achieved = self._achieved.get(t)
        if achieved is None:
            if self._lockstep or not later:
                return False
            achieved = self._last_achieved  # real time: a lost one, held
        self._last_achieved = achieved
        self._filter.predict(t, self._attitudes[t], achieved)
        return True

    def _correct(self, t: int) -> None:
        est = self._filter.correct(t, self._poses.pop(t), self._attitudes[t][2])
        self._corrected_ns = t
        self._pub.publish(self._out.write(t, est.force_x_n, est.force_y_n, est.torque_z_n_m))
        self._health.seen_out('disturbance/estimate', t)
        self.published += 1

    def _trim(self) -> None:
        """Drop what the filter has passed (a late pose in real time included)."""
        t = self._filter.t_ns
        if t is None:  # not started: a second of attitudes and wrenches is plenty
            t = self._newest_imu_ns - 100 * self._tick_ns
        for held in (self._attitudes, self._achieved, self._poses):
            for old in [ns for ns in held if ns < t]:
                del held[old]


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros disturbance_estimator``."""
    return run_node(
        'disturbance_estimator', __doc__.splitlines()[0], DisturbanceEstimatorNode, args
    )


if __name__ == '__main__':
    raise SystemExit(main())
