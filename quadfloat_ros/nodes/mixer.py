# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``mixer``: ``cmd_wrench`` -> ``motors/thrust_cmd``, with the motor limits.

Each request is answered, with its stamp, by the clamped thrusts and the wrench they
really give (``mixer/achieved_wrench``, the controller's anti-windup); a malformed one by
zero thrust.  The supervisor sits here (:mod:`quadfloat_ros.safety.supervisor`,
docs/supervisor.md): it gates the wrench and filters the thrusts, serves ``arm``,
``estop`` and ``reset_estop``, takes a mission's holds and stops from ``mission/status``,
and says its state on ``supervisor/state`` and ``motors/armed``.  In lockstep a request
waits for its inputs (:meth:`MixerNode._missing`,
:mod:`quadfloat_ros.sim.lockstep`).  Topics and parameters: ``mixer --help``.
"""

from __future__ import annotations

from collections.abc import Sequence
import time
from typing import Any, cast

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import BatteryState, Imu, JointState, Range
from std_msgs.msg import Bool, UInt8
from std_srvs.srv import SetBool, Trigger

from quadfloat_ros.bridge.bno055 import Calibration
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.frames import BASE_LINK
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics, entry_to_msg
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.safety.diagnostics import DiagnosticEntry, supervisor_status
from quadfloat_ros.safety.limits import ZERO_THRUST, CommandRejected, check_wrench
from quadfloat_ros.safety.supervisor import MISSION_STOPPED, Bounds, Supervisor, SupervisorError
from quadfloat_ros.sim.lockstep import LockstepGate, Missing, StampsSeen
from quadfloat_ros.sim.schedule import LidarSchedule, period_ns

#: What the supervisor reads of a ``mission/status`` besides its stamp and level.
MISSION_KEYS = frozenset(('phase', 'cause', 'detail'))


class MixerNode(WatchesQos, Node):
    """Allocation of the controller's wrench to the four motors."""

    def __init__(self, **kwargs) -> None:
        super().__init__('mixer', **kwargs)
        cfg = declare_config(
            self,
            [
                'vehicle',
                'mixer',
                'plant',
                'supervisor',
                'environment',
                'lidar',
                'diagnostics',
                'frames',
            ],
        )
        self._mixer = Mixer(cfg['vehicle'], cfg['mixer'].saturation_policy)
        self.rejected = 0
        self.saturated = 0
        self._sup = Supervisor(
            cfg['supervisor'],
            Bounds(Environment(cfg['environment']), cfg['vehicle'].hull_radius_m),
        )
        self._wrench_is_setpoint = self._declare_setpoint_from_wrench()
        lockstep = cfg['plant'].mode == 'lockstep'
        self._lidar_schedule = (
            LidarSchedule(cfg['plant'].control_rate_hz, cfg['lidar'].rate_hz) if lockstep else None
        )
        # Lockstep: the stamps of the inputs in hand, and the requests waiting for theirs.
        self._seen = StampsSeen(('imu', 'pose', 'front', 'left'))
        self._setpoint_ns: int | None = None
        # The newest mission/status stamp (None: no mission; lockstep waits for it after).
        self._mission_ns: int | None = None
        self._mission_stopped = False
        self._boundary_known = False
        self._gate: LockstepGate[bytes] | None = LockstepGate(self._missing) if lockstep else None
        self._last_now = -1
        self._create_supervisor_interface(cfg)
        self._create_diagnostics(cfg)
        self._create_outputs(cfg, lockstep)
        self._create_inputs(lockstep)
        self._create_timers(cfg, lockstep)

    def _declare_setpoint_from_wrench(self) -> bool:
        return bool(
            self.declare_parameter(
                'setpoint_from_wrench',
                False,
                ParameterDescriptor(
                    description='open loop (the scenario node sends cmd_wrench): each '
                    "request counts as the setpoint for the supervisor's "
                    'pre-arm check',
                    read_only=True,
                ),
            ).value
        )

    def _create_supervisor_interface(self, cfg: dict[str, Any]) -> None:
        """The supervisor's state and arming topics and its services; say how it arms."""
        self._state_key: tuple[str, str | None, str | None] | None = None
        self._pub_state = self.create_publisher(DiagnosticStatus, 'supervisor/state', qos.LATCHED)
        # The arming request of the boundary (a bridge forwards it to the Teensy): its own
        # latched topic, so a late bridge gets the newest value at once.
        self._pub_armed = self.create_publisher(Bool, 'motors/armed', qos.LATCHED)
        self._armed_sent: bool | None = None
        self.create_service(SetBool, 'arm', self._on_arm)
        self.create_service(Trigger, 'estop', self._on_estop)
        self.create_service(Trigger, 'reset_estop', self._on_reset_estop)
        self._publish_state()
        if cfg['supervisor'].auto_arm:
            self.get_logger().info(
                'supervisor: auto-arm on: arms once, when the pre-arm checks first pass'
            )
        else:
            self.get_logger().info(
                'supervisor: auto-arm off: only the arm service (std_srvs/SetBool) arms'
            )

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        # /diagnostics: rates, faults and the supervisor's entry (1 Hz of wall time).
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [('wrenches_saturated_total', self.saturated)],
            extra=lambda now: [self._supervisor_entry()],
        )
        health = self._diag.health
        control_hz, lidar_hz = cfg['plant'].control_rate_hz, cfg['lidar'].rate_hz
        for topic, hz in (
            ('cmd_wrench', control_hz),
            ('imu/data', control_hz),
            ('lidar/front/range', lidar_hz),
            ('lidar/left/range', lidar_hz),
            ('lidar/pose', lidar_hz),
            ('setpoint', None),
            ('mission/status', None),
        ):
            health.add_input(topic, hz)
        health.add_output('motors/thrust_cmd', control_hz)
        health.add_output('mixer/achieved_wrench', control_hz)
        health.add_fault('wrenches_rejected')
        health.add_fault('commands_rejected')
        self._health = health

    def _create_outputs(self, cfg: dict[str, Any], lockstep: bool) -> None:
        # Outputs written in place as CDR bytes, the input read from its bytes (a raw
        # subscription): no message objects on the per-tick path.
        self._cmd_out = messages.thrust_cmd_writer()
        self._achieved_out = messages.wrench_writer(cfg['frames'].prefix + BASE_LINK)
        self._pub_cmd = self.create_publisher(
            JointState,
            'motors/thrust_cmd',
            qos.command_pub(lockstep),
            qos_overriding_options=qos.OVERRIDABLE,
        )
        self._pub_achieved = self.create_publisher(
            WrenchStamped, 'mixer/achieved_wrench', qos.command_pub(lockstep)
        )

    def _create_inputs(self, lockstep: bool) -> None:
        """The request, and the supervisor's inputs."""
        self.create_subscription(
            WrenchStamped, 'cmd_wrench', self._on_cmd_wrench, qos.command_sub(lockstep), raw=True
        )
        # The supervisor's inputs.
        sensor = qos.sensor_sub(lockstep)
        self.create_subscription(Imu, 'imu/data', self._on_imu, sensor, raw=True)
        self.create_subscription(
            Range,
            'lidar/front/range',
            lambda data: self._on_range('front', data),
            sensor,
            raw=True,
        )
        self.create_subscription(
            Range, 'lidar/left/range', lambda data: self._on_range('left', data), sensor, raw=True
        )
        self.create_subscription(
            PoseWithCovarianceStamped, 'lidar/pose', self._on_pose, sensor, raw=True
        )
        self.create_subscription(PoseStamped, 'setpoint', self._on_setpoint, qos.SETPOINT)
        # A mission's holds and stops (a mission graph; none elsewhere: no cost a tick).
        self.create_subscription(
            DiagnosticArray,
            'mission/status',
            self._on_mission_status,
            qos.command_sub(lockstep),
            raw=True,
        )
        self.create_subscription(Bool, 'boundary/ready', self._on_boundary_ready, qos.LATCHED)
        # The vehicle's battery and IMU calibration (a bridge; a simulation has neither).
        self.create_subscription(BatteryState, 'battery', self._on_battery, qos.SENSOR_SUB)
        self.create_subscription(UInt8, 'imu/calibration', self._on_calibration, qos.LATCHED)

    def _create_timers(self, cfg: dict[str, Any], lockstep: bool) -> None:
        if lockstep:
            self.create_timer(
                0.05, self._on_sync_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        else:
            # Real time: timeouts trip even when no command comes (sim time).
            self.create_timer(
                period_ns(cfg['plant'].control_rate_hz) / messages.NS_PER_S, self._on_step
            )

    @property
    def supervisor(self) -> Supervisor:
        """The supervisor of this node (read by tests and diagnostics)."""
        return self._sup

    @property
    def boundary_known(self) -> bool:
        """Whether a ``boundary/ready`` message came in."""
        return self._boundary_known

    @property
    def requests_held(self) -> int:
        """Lockstep: the requests waiting for their inputs (0 in real time)."""
        return len(self._gate) if self._gate else 0

    def received(self, stream: str, ns: int) -> bool:
        """Whether a sample stamped ``ns`` of ``stream`` ('imu', 'pose', 'front',
        'left') is in (among the newest kept)."""
        return self._seen.has(stream, ns)

    def _mark(self, stream: str, ns: int) -> None:
        self._seen.add(stream, ns)
        if self._gate:
            self._release()

    def _on_imu(self, data: bytes) -> None:
        ns = messages.stamp_from_cdr(data)
        if ns is None:
            return
        self._health.seen_in('imu/data', ns)
        try:
            _, q, _, _, _ = messages.imu_sample_from_cdr(data)
            roll, pitch, _ = euler_from_quaternion(q)
            self._sup.imu_sample(ns, roll, pitch)
        except messages.MessageError:
            self._sup.imu_sample(ns, float('nan'), float('nan'), finite=False)
        self._mark('imu', ns)

    def _on_range(self, sensor: str, data: bytes) -> None:
        try:
            ns, range_m = messages.range_from_cdr(data)
        except messages.MessageError:
            return
        self._sup.lidar_range(sensor, ns, range_m)
        self._health.seen_in(f'lidar/{sensor}/range', ns)
        self._mark(sensor, ns)

    def _on_pose(self, data: bytes) -> None:
        try:
            ns, x, y, var_x, var_y = messages.planar_pose_from_cdr(data)
        except messages.MessageError:
            return
        # The controller's rule: the 'unobserved' variance on both axes = not measured.
        valid = var_x < UNOBSERVED_VARIANCE_M2 or var_y < UNOBSERVED_VARIANCE_M2
        self._sup.position_sample(ns, x, y, valid)
        self._health.seen_in('lidar/pose', ns)
        self._mark('pose', ns)

    def _on_boundary_ready(self, msg: Bool) -> None:
        # The plant (once it steps) or the bridge (while its link is up) says whether
        # the boundary takes commands: a pre-arm check.
        self._sup.set_boundary_ready(bool(msg.data))
        self._boundary_known = True
        self._release()
        self._log_events()

    def _on_battery(self, msg: BatteryState) -> None:
        self._sup.battery_sample(
            messages.stamp_to_ns(msg.header.stamp), float(msg.voltage), bool(msg.present)
        )
        self._log_events()

    def _on_calibration(self, msg: UInt8) -> None:
        c = Calibration.from_byte(int(msg.data))
        self._sup.imu_calibration(c.system, c.gyro, c.accel, c.mag)
        self._log_events()

    def _on_mission_status(self, data: bytes) -> None:
        stamp = messages.stamp_from_cdr(data)
        try:
            ns, level, message, values = messages.diagnostic_status_from_cdr(data, MISSION_KEYS)
            self._sup.mission_status(
                ns,
                level,
                values.get('phase', message),
                values.get('cause', ''),
                values.get('detail', ''),
            )
        except (messages.MessageError, SupervisorError) as exc:
            self.get_logger().error(f'mission/status ignored: {exc}', throttle_duration_sec=1.0)
        else:
            # A stop is final: lockstep has no later status to wait for.
            self._mission_stopped = self._mission_stopped or level == MISSION_STOPPED
        if stamp is None:
            return
        # A refused status still ends the wait for its tick: the error is logged, the
        # graph goes on.
        self._health.seen_in('mission/status', stamp)
        if self._mission_ns is None or stamp > self._mission_ns:
            self._mission_ns = stamp
        self._release()
        self._log_events()

    def _on_setpoint(self, msg: PoseStamped) -> None:
        ns = messages.stamp_to_ns(msg.header.stamp)
        self._health.seen_in('setpoint', ns)
        self._note_setpoint(ns)
        self._release()

    def _note_setpoint(self, ns: int) -> None:
        self._sup.setpoint_sample(ns)
        if self._setpoint_ns is None or ns < self._setpoint_ns:
            self._setpoint_ns = ns

    def _missing(self, t: int) -> Missing:
        """Lockstep: what the answer to the request stamped ``t`` still waits for.

        ``boundary/ready``, ``imu/data`` t, a setpoint stamped at or before t (unless
        ``setpoint_from_wrench``), once a mission's status came a status stamped t or
        later until one says ``stopped`` (a stop zeroes the answer to its own tick) and,
        at a LiDAR tick of the plant's schedule, ``lidar/pose`` t and both ranges t: the
        answer never depends on arrival order.
        """
        seen = self._seen
        missing: list[tuple[str, int | None]] = []
        if not seen.has('imu', t):
            missing.append(('imu/data', t))
        if not self._wrench_is_setpoint and (self._setpoint_ns is None or self._setpoint_ns > t):
            missing.append(('a setpoint', None))
        if not self._boundary_known:
            missing.append(('boundary/ready', None))
        if self._mission_ns is not None and self._mission_ns < t and not self._mission_stopped:
            missing.append(('mission/status', t))
        assert self._lidar_schedule is not None
        if self._lidar_schedule.is_sample(t):
            for stream, topic in (
                ('pose', 'lidar/pose'),
                ('front', 'lidar/front/range'),
                ('left', 'lidar/left/range'),
            ):
                if not seen.has(stream, t):
                    missing.append((topic, t))
        return missing

    def _release(self) -> None:
        """Lockstep: answer the requests whose inputs are all in now."""
        if self._gate:
            for _, data in self._gate.ready():
                self._answer(data)

    def _on_sync_watchdog(self) -> None:
        if self._gate and (line := self._gate.waiting_line(time.monotonic())):
            self.get_logger().warning(line, throttle_duration_sec=1.0)

    def _now(self, t: int) -> int:
        """Sim time of the answer to ``t``: the tick itself in lockstep (the clock may
        lag it), the newer of the two in real time."""
        if self._lidar_schedule is not None:
            return t
        return max(t, self.get_clock().now().nanoseconds)

    def _on_step(self) -> None:
        now = self.get_clock().now().nanoseconds
        if now > self._last_now:
            self._last_now = now
            self._sup.step(now)
            self._log_events()

    def _request_now(self) -> int:
        """Sim time of a service request: the newest tick answered (lockstep: the
        clock may lag it), or the clock if newer (real time)."""
        now = max(self._last_now, 0)
        if self._lidar_schedule is None:
            now = max(now, self.get_clock().now().nanoseconds)
        return now

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        now = self._request_now()
        result = self._sup.request_arm(now) if request.data else self._sup.disarm(now)
        response.success, response.message = result
        self._log_events(force=True)
        return response

    def _on_estop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self._sup.estop(self._request_now())
        self._log_events(force=True)
        return response

    def _on_reset_estop(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        response.success, response.message = self._sup.reset_estop(self._request_now())
        self._log_events(force=True)
        return response

    def _supervisor_entry(self) -> DiagnosticEntry:
        return supervisor_status(
            self._sup.status(),
            name=f'{self.get_fully_qualified_name()}: supervisor',
            hardware_id=self.get_namespace(),
        )

    def _publish_state(self) -> None:
        self._state_key = self._key()
        self._pub_state.publish(entry_to_msg(self._supervisor_entry()))
        armed = self._sup.motors_enabled
        if armed != self._armed_sent:
            self._armed_sent = armed
            self._pub_armed.publish(Bool(data=armed))

    def _key(self) -> tuple[str, str | None, str | None]:
        """What a new state is published on a change of: state, cause, failing check."""
        check = None
        if self._sup.state == 'disarmed':  # the failing check may change without an event
            prearm = self._sup.status().prearm
            check = None if prearm is None else prearm.check
        return (self._sup.state, self._sup.cause, check)

    def _log_events(self, force: bool = False) -> None:
        """Log the supervisor's events; publish its state when it changed."""
        log = self.get_logger()
        events = self._sup.pop_events()
        changed = force or any(e.kind != 'command_rejected' for e in events)
        for event in events:
            if event.kind in ('trip', 'command_rejected'):
                log.error(f'supervisor: {event.message}')
            elif event.kind in ('arm_refused', 'auto_arm_off', 'mission_hold'):
                log.warning(f'supervisor: {event.message}')
            else:
                log.info(f'supervisor: {event.message}')
        if changed or self._key() != self._state_key:
            self._publish_state()

    def _on_cmd_wrench(self, data: bytes) -> None:
        ns = messages.stamp_from_cdr(data)
        if ns is not None:
            self._health.seen_in('cmd_wrench', ns)
        if ns is not None and self._wrench_is_setpoint:
            self._note_setpoint(ns)
        if ns is not None and self._gate is not None:
            self._gate.hold(ns, data, time.monotonic())
            self._release()
            return
        self._answer(data)

    def _answer(self, data: bytes) -> None:
        try:
            ns, requested = messages.wrench_from_cdr(data)
            now = self._now(ns)
            wrench = self._sup.gate_wrench(now, check_wrench(requested))
            mix = self._mixer.allocate(wrench)
            thrusts = mix.thrusts_n
            if any(mix.saturated):
                self.saturated += 1
        except (CommandRejected, messages.MessageError) as exc:
            self.rejected += 1
            stamp = messages.stamp_from_cdr(data)
            if stamp is None:
                self.get_logger().error(f'cmd_wrench dropped: {exc}; no stamp to answer')
                return
            ns = stamp
            self.get_logger().error(f'cmd_wrench rejected: {exc}; motors to zero thrust')
            thrusts = ZERO_THRUST
            now = self._now(ns)
            self._health.fault('wrenches_rejected', now)
        out = self._sup.filter_thrust(now, ns, thrusts)
        thrusts = out.thrusts_n
        if out.rejected is not None:
            self._health.fault('commands_rejected', now)
        self._last_now = max(self._last_now, now)
        self._log_events()
        # The command first: the plant waits for it.  The achieved wrench still reaches
        # the controller before the next sample does in real time (a period later), and
        # in lockstep the controller answers the next sample only once it holds it.
        self._pub_cmd.publish(self._cmd_out.write(ns, thrusts))
        achieved = self._mixer.forward(thrusts)
        self._pub_achieved.publish(self._achieved_out.write(ns, cast('Sequence[float]', achieved)))
        self._health.seen_out('motors/thrust_cmd', ns)
        self._health.seen_out('mixer/achieved_wrench', ns)


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros mixer``."""
    return run_node('mixer', __doc__.splitlines()[0], MixerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
