# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``controller``: x, y and yaw PI loops (the paper's eq. control_eta) -> ``cmd_wrench``.

Each ``imu/data`` sample is answered by a ``cmd_wrench`` of its stamp, from the setpoint
in force then and the newest ``lidar/pose`` before it (the closed loop's step,
:class:`~quadfloat_ros.control.controllers.ControlLoop`); nothing is commanded before a
setpoint is known.  In lockstep an answer also waits for its inputs
(:meth:`ControllerNode._missing_inputs`, :mod:`quadfloat_ros.sim.lockstep`).  Gains
change at run time, bumplessly.  When the disturbance estimator runs, its
``disturbance/estimate`` is fed forward while ``controller.disturbance_feedforward`` is on
(and then, in lockstep, waited for).  With ``setpoint_every_tick`` (a mission graph: its
node sends the setpoint of each tick) a lockstep answer waits for the setpoint of its own
stamp.  Topics and parameters: ``controller --help``.
"""

from __future__ import annotations

import time
from typing import Any

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu

from quadfloat_ros.control.controllers import ControlError, ControlLoop, TiltStiffness
from quadfloat_ros.model.frames import BASE_LINK, ODOM
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params import estimator_runs
from quadfloat_ros.params.ros import declare_config, on_section_change
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.sim.lockstep import LockstepGate, Missing, StampsSeen
from quadfloat_ros.sim.schedule import LidarSchedule


class ControllerNode(WatchesQos, Node):
    """The three PI loops at constant collective thrust."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        cfg = declare_config(
            self,
            [
                'controller',
                'lidar',
                'plant',
                'diagnostics',
                'frames',
                'vehicle',
                'disturbance_estimator',
            ],
        )
        self._prefix = cfg['frames'].prefix
        params = cfg['controller']
        lockstep = cfg['plant'].mode == 'lockstep'
        # In lockstep, the LiDAR schedule tells which pose must be in before a sample
        # may be answered: the answer then never depends on message arrival order.
        self._lidar_schedule = (
            LidarSchedule(cfg['plant'].control_rate_hz, cfg['lidar'].rate_hz) if lockstep else None
        )
        # A mission sends the setpoint of every tick: in lockstep, each answer waits
        # for the one of its stamp (a scenario sends its whole sequence at the start).
        every_tick = self._declare_every_tick()
        self._setpoint_stamps = StampsSeen(['setpoint']) if lockstep and every_tick else None
        # Lockstep: the samples waiting for their inputs (stamp: quaternion).
        self._gate: LockstepGate[tuple[float, ...]] | None = (
            LockstepGate(self._missing_inputs) if lockstep else None
        )
        # Setpoints, poses, the PI loops and the last answer: the closed loop's step.
        self._ctl = ControlLoop(params, stiffness=TiltStiffness.of_vehicle(cfg['vehicle']))
        # The estimator node runs (the graph starts it): its estimate may be fed forward.
        self._estimates = estimator_runs(cfg['disturbance_estimator'], params)
        on_section_change(self, 'controller', lambda: self._ctl.params, self._retune)
        self._achieved: dict[int, tuple[float, float, float, float]] = {}
        self.updates = 0
        self.rejected_setpoints = 0
        self._out = messages.wrench_writer(self._prefix + BASE_LINK)
        self._pub = self.create_publisher(WrenchStamped, 'cmd_wrench', qos.command_pub(lockstep))
        self._create_diagnostics(cfg)
        self._create_inputs(lockstep)

    def _declare_every_tick(self) -> bool:
        return bool(
            self.declare_parameter(
                'setpoint_every_tick',
                False,
                ParameterDescriptor(
                    description='a setpoint comes stamped with every tick (the mission '
                    'node): in lockstep an answer waits for the one of its stamp',
                    read_only=True,
                ),
            ).value
        )

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [
                ('updates_total', self.updates),
                ('setpoints_rejected_total', self.rejected_setpoints),
            ],
        )
        health = self._diag.health
        control_hz = cfg['plant'].control_rate_hz
        health.add_input('imu/data', control_hz)
        health.add_input('lidar/pose', cfg['lidar'].rate_hz)
        health.add_input('mixer/achieved_wrench', control_hz)
        health.add_input('setpoint')
        if self._estimates:
            health.add_input('disturbance/estimate', cfg['lidar'].rate_hz)
        health.add_output('cmd_wrench', control_hz)
        health.add_fault('pose_stale')
        self._health = health

    def _create_inputs(self, lockstep: bool) -> None:
        """The setpoint, the per-tick inputs and, in lockstep, the gate's watchdog."""
        self.create_subscription(PoseStamped, 'setpoint', self._on_setpoint, qos.SETPOINT)
        # The per-tick inputs are read from their bytes (raw subscriptions).
        self.create_subscription(
            PoseWithCovarianceStamped,
            'lidar/pose',
            self._on_pose,
            qos.sensor_sub(lockstep),
            raw=True,
        )
        self.create_subscription(
            WrenchStamped,
            'mixer/achieved_wrench',
            self._on_achieved,
            qos.command_sub(lockstep),
            raw=True,
        )
        if self._estimates:
            self.create_subscription(
                WrenchStamped,
                'disturbance/estimate',
                self._on_estimate,
                qos.sensor_sub(lockstep),
                raw=True,
            )
        self.create_subscription(Imu, 'imu/data', self._on_imu, qos.sensor_sub(lockstep), raw=True)
        if self._gate is not None:
            self.create_timer(
                0.05, self._on_sync_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )

    def _retune(self, params) -> None:
        self._ctl.retune(params)

    def _on_setpoint(self, msg: PoseStamped) -> None:
        try:
            sp = messages.setpoint_from_msg(msg, self._prefix + ODOM)
        except messages.MessageError as exc:
            self.rejected_setpoints += 1
            self.get_logger().warning(
                f'setpoint rejected: {exc} (rejected so far: {self.rejected_setpoints})',
                throttle_duration_sec=1.0,
            )
            return
        self._health.seen_in('setpoint', messages.stamp_to_ns(msg.header.stamp))
        if self._setpoint_stamps is not None:
            self._setpoint_stamps.add('setpoint', messages.stamp_to_ns(msg.header.stamp))
        if self._ctl.add_setpoint(messages.stamp_to_ns(msg.header.stamp), sp):
            self.get_logger().info('new setpoint sequence: loops reset')
        self._release()

    def _on_pose(self, data: bytes) -> None:
        try:
            ns, x, y, var_x, var_y = messages.planar_pose_from_cdr(data)
        except messages.MessageError as exc:
            self.get_logger().warning(f'lidar/pose ignored: {exc}', throttle_duration_sec=1.0)
            return
        # The driver sends a pose for every LiDAR sample; one it could not measure
        # carries the 'unobserved' variance and only marks the sample as done.
        valid = var_x < UNOBSERVED_VARIANCE_M2 or var_y < UNOBSERVED_VARIANCE_M2
        self._health.seen_in('lidar/pose', ns)
        self._ctl.add_pose(ns, x, y, valid)
        self._release()

    def _missing_inputs(self, t: int) -> Missing:
        """Lockstep: the inputs the answer to sample ``t`` still waits for (none: ready).

        Those are a setpoint, the pose of the newest LiDAR sample before ``t``, the
        mixer's achieved wrench for our previous command (the anti-windup's input) and,
        with the feed-forward on, the disturbance estimate of that LiDAR sample.
        """
        missing: list[tuple[str, int | None]] = []
        if self._ctl.setpoint_at(t) is None:
            missing.append(('a setpoint', None))
        elif self._setpoint_stamps is not None and not self._setpoint_stamps.has('setpoint', t):
            missing.append(('setpoint', t))
        last_t = self._ctl.last_t_ns
        if last_t is not None and last_t not in self._achieved:
            missing.append(('mixer/achieved_wrench', last_t))
        expected = self._lidar_schedule.latest_before(t) if self._lidar_schedule else None
        if expected is not None and not self._ctl.pose_taken(expected):
            missing.append(('lidar/pose', expected))
        if (
            expected is not None
            and self._estimates
            and self._ctl.params.disturbance_feedforward
            and not self._ctl.estimate_taken(expected)
        ):
            missing.append(('disturbance/estimate', expected))
        return missing

    def _release(self) -> None:
        """Lockstep: answer the samples whose inputs are all in now."""
        if self._gate:
            for t, q in self._gate.ready():
                self._answer(t, q)

    def _on_sync_watchdog(self) -> None:
        if self._gate and (line := self._gate.waiting_line(time.monotonic())):
            self.get_logger().warning(line, throttle_duration_sec=1.0)

    def _on_estimate(self, data: bytes) -> None:
        try:
            ns, fx, fy, tz = messages.disturbance_from_cdr(data)
        except messages.MessageError as exc:
            self.get_logger().warning(
                f'disturbance/estimate ignored: {exc}', throttle_duration_sec=1.0
            )
            return
        self._health.seen_in('disturbance/estimate', ns)
        self._ctl.add_estimate(ns, fx, fy, tz)
        self._release()

    def _on_achieved(self, data: bytes) -> None:
        try:
            ns, achieved = messages.wrench_from_cdr(data)
        except messages.MessageError:
            return
        self._achieved[ns] = achieved
        self._health.seen_in('mixer/achieved_wrench', ns)
        if len(self._achieved) > 10:
            self._achieved.pop(min(self._achieved))
        self._release()

    def _on_imu(self, data: bytes) -> None:
        try:
            t, q, _, _, _ = messages.imu_sample_from_cdr(data)
        except messages.MessageError as exc:
            self.get_logger().warning(f'imu/data ignored: {exc}', throttle_duration_sec=1.0)
            return
        self._health.seen_in('imu/data', t)
        last_t = self._ctl.last_t_ns
        if last_t is not None and t <= last_t:
            return  # answered already (or older than the last answer)
        if self._gate is not None:
            self._gate.hold(t, q, time.monotonic())
            self._release()
        elif self._ctl.setpoint_at(t) is not None:
            self._answer(t, q)  # real time: answered once a reference is known

    def _answer(self, t: int, q: tuple[float, ...]) -> None:
        """Answer IMU sample ``t`` (attitude ``q``), its inputs in."""
        last_t = self._ctl.last_t_ns
        _, _, yaw = euler_from_quaternion(q)
        achieved = self._achieved.get(last_t) if last_t is not None else None
        try:
            out = self._ctl.step(t, yaw, achieved)
        except ControlError as exc:
            self.get_logger().error(f'controller update failed: {exc}')
            return
        if out.stale:
            self._health.fault('pose_stale', t)
        if out.stale and self.updates > 0 and out.pose_stamp_ns is not None:
            self.get_logger().warning(
                f'no lidar/pose for {(t - out.pose_stamp_ns) / 1e9:.3f} s: roll/pitch torque 0',
                throttle_duration_sec=1.0,
            )
        self.updates += 1
        self._pub.publish(self._out.write(t, out.command))
        self._health.seen_out('cmd_wrench', t)


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros controller``."""
    return run_node('controller', __doc__.splitlines()[0], ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
