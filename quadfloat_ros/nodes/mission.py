# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``mission``: the pipe mission: positioning in the pipe, setpoints, status, until done.

The work is :class:`~quadfloat_ros.mission.closed_loop.MissionCore`'s (the pure
``PipeLocaliser``, ``MissionLogic`` and ``MissionFailsafes``), tick by tick as
``simulate_mission`` runs it; this node converts the messages.  Topics and parameters:
``mission --help``; the interface: docs/mission.md, The mission on the graph.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from quadfloat_ros.mission.closed_loop import MissionCore, MissionTick
from quadfloat_ros.mission.errors import MissionFileError
from quadfloat_ros.mission.file import Mission, mission_from_text
from quadfloat_ros.mission.status import status_entry
from quadfloat_ros.model.frames import ODOM, odom_to_base, static_transforms
from quadfloat_ros.model.geometry import euler_from_quaternion, quaternion_from_euler_flat
from quadfloat_ros.model.sensor_noise import noise_variance
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params import ConfigError
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics, entry_to_msg
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.ros.tf import TF_STATIC_TOPIC, TF_TOPIC, encode_tf_message
from quadfloat_ros.sim.lockstep import LockstepGate, Missing, StampsSeen

__all__ = ['MissionNode', 'read_mission', 'pose_variances', 'status_array', 'main']

#: Wall seconds the node waits, at the end, for every reader to have the final status.
FINAL_ACK_TIMEOUT_S = 5.0


def read_mission(path: str, text: str) -> tuple[Mission, str]:
    """The mission of the ``mission_file`` parameter, else of ``mission_text``.

    :return: the mission and its text as read (published on ``mission/file``).
    :raises ConfigError: neither given, or the file's error (naming the file and key).
    """
    try:
        if path:
            try:
                text = Path(path).read_text()
            except OSError as exc:
                raise MissionFileError(
                    f'{path}: cannot read the mission file ({exc.strerror})'
                ) from None
        elif not text:
            raise ConfigError('mission_file or mission_text: one of them is needed')
        return mission_from_text(text, source=path or 'mission_text'), text
    except MissionFileError as exc:
        raise ConfigError(str(exc)) from None


def pose_variances(tick: MissionTick, range_variance_m2: float) -> tuple[float, float]:
    """``mission/pose``'s x and y variances: the along-pipe filter's, and the rangers'
    when a wall gave y at the last LiDAR pair (else 'not measured')."""
    var_x = min(tick.pose.x_std_m**2, UNOBSERVED_VARIANCE_M2)
    var_y = range_variance_m2 if tick.pose.y_valid else UNOBSERVED_VARIANCE_M2
    return var_x, var_y


def status_array(core: MissionCore, tick: MissionTick, stamp_ns: int, frame_id: str):
    """``mission/status`` of a tick: a DiagnosticArray of its one entry."""
    msg = DiagnosticArray()
    msg.header.stamp = messages.ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.status = [entry_to_msg(status_entry(core.status(tick)))]
    return msg


class MissionNode(WatchesQos, Node):
    """The mission in place of the scenario and the LiDAR driver.

    Subscribes ``imu/data`` (sensor_msgs/Imu), ``lidar/front/range`` and
    ``lidar/left/range`` (sensor_msgs/Range) and ``mixer/achieved_wrench``
    (geometry_msgs/WrenchStamped: the thrust the dead reckoning integrates).  Each
    ``imu/data`` sample is one tick: the positioning (with the ranges of that stamp at
    a LiDAR tick, and the achieved thrust of the tick before), then the mission logic.
    Publishes ``mission/file`` (std_msgs/String, latched: the mission file's text),
    ``mission/pose`` (geometry_msgs/PoseWithCovarianceStamped in odom, each LiDAR tick:
    the pose the controller and the mixer take in place of ``lidar/pose``, the
    along-pipe variance growing between faces), ``mission/status``
    (diagnostic_msgs/DiagnosticArray, every tick: phase, station, setpoint, along-pipe
    1-sigma, current estimate, face fix, failsafe cause), ``setpoint``
    (geometry_msgs/PoseStamped, every tick, stamped with it) and, as the lidar driver
    would, ``odom -> base_link`` on ``/tf`` with each pose and the sensor mounts on
    ``/tf_static``.  In lockstep a tick waits for its ranges and the achieved wrench of
    the tick before (:class:`~quadfloat_ros.sim.lockstep.LockstepGate`), so the run is
    exact and deterministic.  Exits 0 when the mission is done or stopped (the final
    status acknowledged by its readers) or at the tick of ``duration_s`` (with
    ``wall_clock``: that long after its start).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('mission', **kwargs)
        cfg = declare_config(
            self,
            ['environment', 'lidar', 'vehicle', 'plant', 'imu', 'frames', 'diagnostics'],
        )
        self.mission, text = self._declare_mission()
        try:
            environment = dataclasses.replace(
                cfg['environment'], **self.mission.environment_changes()
            )
        except ConfigError as exc:
            raise ConfigError(f'{self.mission.source}: {exc}') from None
        self._core = MissionCore(
            self.mission, environment, cfg['lidar'], cfg['vehicle'], cfg['plant']
        )
        self._prefix = cfg['frames'].prefix
        self._odom = self._prefix + ODOM
        lockstep = cfg['plant'].mode == 'lockstep'
        self._lockstep = lockstep
        self._range_var = noise_variance(cfg['lidar'].noise_std_m, cfg['lidar'].quantum_m)
        self.finished: Future = Future()
        self.ticks = 0
        self._last_t: int | None = None
        self._imu: dict[int, tuple[float, ...]] = {}
        self._ranges: dict[str, dict[int, float]] = {'front': {}, 'left': {}}
        self._achieved: dict[int, float] = {}
        self._seen = StampsSeen(['front', 'left', 'achieved'])
        self._gate: LockstepGate[None] | None = LockstepGate(self._missing) if lockstep else None
        self._create_publishers(cfg, text, lockstep)
        self._create_diagnostics(cfg)
        self._create_inputs(lockstep)
        self.get_logger().info(
            f'mission {self.mission.mission.name!r} from {self.mission.source}: '
            f'{len(self.mission.stations)} stations in a {self.mission.pipe.length_m} m pipe'
        )

    def _declare_mission(self) -> tuple[Mission, str]:
        """The mission (``mission_file`` or ``mission_text``) and the run's cap.

        :raises ConfigError: no mission, a bad mission file, a negative duration.
        """
        path: str = self.declare_parameter(
            'mission_file',
            '',
            ParameterDescriptor(description='the mission file (YAML)', read_only=True),
        ).value
        text: str = self.declare_parameter(
            'mission_text',
            '',
            ParameterDescriptor(
                description="the mission file's YAML text, when mission_file is not set",
                read_only=True,
            ),
        ).value
        duration: float = self.declare_parameter(
            'duration_s',
            0.0,
            ParameterDescriptor(
                description='sim seconds after which the run ends if the mission has not '
                '(0: none)',
                read_only=True,
            ),
        ).value
        if duration < 0:
            raise ConfigError(f'duration_s = {duration}: must be >= 0')
        self._wall_clock: bool = self.declare_parameter(
            'wall_clock',
            False,
            ParameterDescriptor(
                description="duration_s counts from the node's start on its clock (the "
                'real vehicle, no /clock: quadfloat mission --bridge)',
                read_only=True,
            ),
        ).value
        origin: int = self.get_clock().now().nanoseconds if self._wall_clock else 0
        self._end_ns = origin + int(round(duration * 1e9)) if duration > 0 else None
        return read_mission(path, text)

    def _create_publishers(self, cfg: dict[str, Any], text: str, lockstep: bool) -> None:
        self._pub_file = self.create_publisher(String, 'mission/file', qos.LATCHED)
        self._pub_file.publish(String(data=text))
        self._pose_out = messages.planar_pose_writer(self._odom)
        self._pub_pose = self.create_publisher(
            PoseWithCovarianceStamped, 'mission/pose', qos.sensor_pub(lockstep)
        )
        self._pub_status = self.create_publisher(
            DiagnosticArray, 'mission/status', qos.state_pub(lockstep)
        )
        self._pub_sp = self.create_publisher(PoseStamped, 'setpoint', qos.SETPOINT)
        self._pub_tf = self.create_publisher(TFMessage, TF_TOPIC, qos.TF)
        self._pub_tf_static = self.create_publisher(TFMessage, TF_STATIC_TOPIC, qos.TF_STATIC)
        self._pub_tf_static.publish(
            encode_tf_message(static_transforms(cfg['imu'], cfg['lidar'], self._prefix), 0)
        )

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [
                ('mission', self.mission.mission.name),
                ('ticks_total', self.ticks),
                ('finished', self.finished.done()),
            ],
        )
        health = self._diag.health
        control_hz, lidar_hz = cfg['plant'].control_rate_hz, cfg['lidar'].rate_hz
        health.add_input('imu/data', control_hz)
        health.add_input('lidar/front/range', lidar_hz)
        health.add_input('lidar/left/range', lidar_hz)
        health.add_input('mixer/achieved_wrench', control_hz)
        health.add_output('mission/pose', lidar_hz)
        health.add_output('setpoint', control_hz)
        self._health = health

    def _create_inputs(self, lockstep: bool) -> None:
        # Raw subscriptions: the inputs are read from their bytes.
        sub = qos.sensor_sub(lockstep)
        self.create_subscription(Range, 'lidar/front/range', self._on_front, sub, raw=True)
        self.create_subscription(Range, 'lidar/left/range', self._on_left, sub, raw=True)
        self.create_subscription(
            WrenchStamped,
            'mixer/achieved_wrench',
            self._on_achieved,
            qos.command_sub(lockstep),
            raw=True,
        )
        self.create_subscription(Imu, 'imu/data', self._on_imu, sub, raw=True)
        if self._end_ns is not None and self._wall_clock:
            self.create_timer(0.05, self._on_wall_timer)
        if self._gate is not None:
            self.create_timer(
                0.05, self._on_sync_watchdog, clock=RosClock(clock_type=ClockType.STEADY_TIME)
            )

    # ---------------------------------------------------------------- inputs
    def _on_front(self, data: bytes) -> None:
        self._on_range('front', data)

    def _on_left(self, data: bytes) -> None:
        self._on_range('left', data)

    def _on_range(self, side: str, data: bytes) -> None:
        try:
            ns, range_m = messages.range_from_cdr(data)
        except messages.MessageError:
            return  # the lidar driver's rule: a damaged sample is no sample
        self._health.seen_in(f'lidar/{side}/range', ns)
        self._ranges[side][ns] = range_m
        self._seen.add(side, ns)
        self._release()

    def _on_achieved(self, data: bytes) -> None:
        try:
            ns, achieved = messages.wrench_from_cdr(data)
        except messages.MessageError:
            return
        self._health.seen_in('mixer/achieved_wrench', ns)
        self._achieved[ns] = achieved[0]
        self._seen.add('achieved', ns)
        self._release()

    def _on_imu(self, data: bytes) -> None:
        try:
            t, q, _, _, _ = messages.imu_sample_from_cdr(data)
        except messages.MessageError as exc:
            self.get_logger().warning(f'imu/data ignored: {exc}', throttle_duration_sec=1.0)
            return
        self._health.seen_in('imu/data', t)
        if self.finished.done() or (self._last_t is not None and t <= self._last_t):
            return
        self._imu[t] = q
        if self._gate is not None:
            self._gate.hold(t, None, time.monotonic())
            self._release()
        else:
            self._tick(t, self._newest_pair(t), self._newest_thrust())

    def _on_wall_timer(self) -> None:
        t = self.get_clock().now().nanoseconds
        if self._end_ns is not None and t >= self._end_ns and not self.finished.done():
            self._finish(t, 'not ended: duration_s reached')

    # ---------------------------------------------------------------- ticks
    def _missing(self, t: int) -> Missing:
        """Lockstep: what tick ``t`` still waits for: both ranges of ``t`` at a LiDAR tick,
        the achieved wrench of the tick before."""
        missing: list[tuple[str, int | None]] = []
        if self._core.schedule.is_sample(t):
            for side in ('front', 'left'):
                if not self._seen.has(side, t):
                    missing.append((f'lidar/{side}/range', t))
        last = self._last_t
        if last is not None and not self._seen.has('achieved', last):
            missing.append(('mixer/achieved_wrench', last))
        return missing

    def _release(self) -> None:
        if self._gate is None:
            return
        for t, _ in self._gate.ready():
            if self.finished.done():
                return
            pair = None
            if self._core.schedule.is_sample(t):
                pair = (self._ranges['front'].pop(t), self._ranges['left'].pop(t))
            thrust = 0.0 if self._last_t is None else self._achieved[self._last_t]
            self._tick(t, pair, thrust)

    def _on_sync_watchdog(self) -> None:
        if self._gate and (line := self._gate.waiting_line(time.monotonic())):
            self.get_logger().warning(line, throttle_duration_sec=1.0)

    def _newest_pair(self, t: int) -> tuple[float, float] | None:
        """Real time: the newest pair of ranges stamped up to ``t`` not used yet."""
        common = [s for s in self._ranges['front'] if s <= t and s in self._ranges['left']]
        if not common:
            return None
        stamp = max(common)
        pair = (self._ranges['front'][stamp], self._ranges['left'][stamp])
        for side in ('front', 'left'):
            self._ranges[side] = {s: r for s, r in self._ranges[side].items() if s > stamp}
        return pair

    def _newest_thrust(self) -> float:
        return self._achieved[max(self._achieved)] if self._achieved else 0.0

    def _tick(self, t: int, pair: tuple[float, float] | None, thrust_n: float) -> None:
        """One tick: the core, then the pose (and TF), the setpoint and the status."""
        roll, pitch, yaw = euler_from_quaternion(self._imu.pop(t))
        self._last_t = t
        if len(self._achieved) > 64:  # only the newest (of this tick on) is ever read
            self._achieved = {s: self._achieved[s] for s in sorted(self._achieved)[-8:]}
        tick = self._core.step(t, (roll, pitch, yaw), thrust_n, pair)
        pose, out = tick.pose, tick.output
        self.ticks += 1
        if tick.lidar_tick:
            q = quaternion_from_euler_flat(roll, pitch, pose.psi_rad)
            var_x, var_y = pose_variances(tick, self._range_var)
            self._pub_tf.publish(
                encode_tf_message([odom_to_base((pose.x_m, pose.y_m, 0.0), q, self._prefix)], t)
            )
            self._pub_pose.publish(
                self._pose_out.write(t, pose.x_m, pose.y_m, q, var_x, var_y, 0.0)
            )
            self._health.seen_out('mission/pose', t)
        x_sp, y_sp, psi_sp = out.setpoint
        self._pub_sp.publish(messages.setpoint_msg(t, x_sp, y_sp, psi_sp, self._odom))
        self._health.seen_out('setpoint', t)
        self._pub_status.publish(status_array(self._core, tick, t, self._odom))
        if out.phase in ('done', 'stopped'):
            self._finish(t, out.phase + (f': failsafe({out.cause})' if out.cause else ''))
        elif not self._wall_clock and self._end_ns is not None and t >= self._end_ns:
            # The plant stops at this very tick (stop_at_s): the run ends on its state.
            self._finish(t, f'not ended ({out.phase}): duration_s reached')

    def _finish(self, t: int, how: str) -> None:
        self.get_logger().info(f'mission {how} at {t / 1e9:.3f} s')
        # The final status is what ends the run: every reader has it before the node goes.
        if not self._pub_status.wait_for_all_acked(Duration(seconds=FINAL_ACK_TIMEOUT_S)):
            self.get_logger().warning('the final mission/status was not acknowledged by all')
        self.finished.set_result(0)


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros mission``."""
    return run_node('mission', __doc__.splitlines()[0], MissionNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
