# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``teensy_bridge``: the real vehicle's Teensy 3.6 in place of the simulated plant.

Owns exactly the plant's boundary topics: publishes ``imu/raw`` (sensor_msgs/Imu),
``lidar/front/range`` and ``lidar/left/range`` (sensor_msgs/Range), same frames, QoS,
units and covariances as ``plant``, each stamped with its sample time (the Teensy's
``micros()`` mapped by the link's clock estimate, not the arrival time); subscribes
``motors/thrust_cmd`` (sensor_msgs/JointState) and forwards it as a MOTOR_COMMAND frame
with the supervisor's arming state (``supervisor/state``, its ``motors_enabled``).
No ``/clock`` (real time: the nodes of the graph run on the wall clock) and no ground
truth.  ``boundary/ready`` (std_msgs/Bool, latched) is true while the link is up.

The serial port (pyserial; ``teensy.port``, ``teensy.baud``) is read by a thread of its
own, which publishes as soon as a frame is complete; the protocol and every link rule
are the pure :class:`quadfloat_ros.bridge.link.Link` (docs/teensy_protocol.md).  A port
that disappears (unplugged) is retried every ``teensy.reconnect_period_s``; while the
link is not up nothing is published and no command is sent.  Link statistics (frames,
errors by kind, resyncs, lost frames, restarts, clock offset and drift, transport lag)
are the node's ``/diagnostics`` values.
"""

from __future__ import annotations

from collections import deque
import json
import math
import os
from pathlib import Path
import select
from termios import error as termios_error
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState, Range
import serial
from std_msgs.msg import Bool

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.link import ImuOut, LidarOut, Link, LinkParams, range_value
from quadfloat_ros.model.sensors import ImuModel
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.safety.limits import ZERO_THRUST, CommandRejected, check_thrust_command

# How long the reader waits for bytes before running the link's timers.
READ_WAIT_S = 0.01
READ_CHUNK = 4096
# Error totals logged at most this often (and only when they changed).
SUMMARY_PERIOD_S = 10.0
SUMMARY_KEYS = (
    *p.ERROR_KINDS,
    'frames_lost',
    'teensy_restarts',
    'version_mismatches',
    'link_timeouts',
    'closes',
    'write_timeouts',
)
# Longest a write may block the command callback (a Teensy that does not read).
WRITE_TIMEOUT_S = 0.02


class TeensyBridgeNode(WatchesQos, Node):
    """The serial link to the Teensy: boundary topics out, thrust commands in."""

    def __init__(self, **kwargs) -> None:
        super().__init__('teensy_bridge', **kwargs)
        # Real time: the Teensy's stamps map to the wall clock, whatever the graph says.
        self.set_parameters([Parameter('use_sim_time', value=False)])
        cfg = declare_config(
            self, ['vehicle', 'imu', 'lidar', 'plant', 'teensy', 'diagnostics', 'frames']
        )
        prefix = cfg['frames'].prefix
        self._t = t = cfg['teensy']
        self._stats_path: str = self.declare_parameter(
            'stats_path',
            '',
            ParameterDescriptor(
                description="write the link's counters and latencies (JSON) here at the end",
                read_only=True,
            ),
        ).value
        self._vehicle = cfg['vehicle']
        self._command_timeout_s = cfg['plant'].command_timeout_s
        self._link = Link(
            LinkParams(
                hello_period_s=t.hello_period_s,
                heartbeat_period_s=t.heartbeat_period_s,
                link_timeout_s=t.link_timeout_s,
                clock_window_s=t.clock_window_s,
                clock_bin_s=t.clock_bin_s,
            )
        )
        self._lock = threading.Lock()  # the link and the port: reader thread + callbacks
        self._port: serial.Serial | None = None
        self._next_open = 0.0
        self._armed = False
        self._was_up = False
        self._open_errors = 0
        self._next_summary = 0.0
        self._last_summary: dict[str, float | int | str | None] = {}
        self.latencies_ns: list[int] = []  # frame complete -> published (bench)
        self.command_latencies_ns: list[int] = []  # command received -> frame written

        imu_p, lp = cfg['imu'], cfg['lidar']
        # The plant's covariances: the same IMU parameters give the same diagonals.
        s0 = ImuModel(imu_p, seed=0).sample(
            [0.0] * 12, (0.0, 0.0, self._vehicle.gravity_m_s2), (0.0, 0.0, 0.0)
        )
        self._out_imu = messages.imu_writer(
            prefix + imu_p.frame_id,
            list(s0.orientation_covariance_diag),
            list(s0.angular_velocity_covariance_diag),
            list(s0.linear_acceleration_covariance_diag),
        )
        self._out_front = messages.range_writer(
            prefix + 'lidar_front', lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
        )
        self._out_left = messages.range_writer(
            prefix + 'lidar_left', lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
        )
        self._pub_imu = self.create_publisher(Imu, 'imu/raw', qos.SENSOR_PUB)
        self._pub_front = self.create_publisher(Range, 'lidar/front/range', qos.SENSOR_PUB)
        self._pub_left = self.create_publisher(Range, 'lidar/left/range', qos.SENSOR_PUB)
        self._pub_ready = self.create_publisher(Bool, 'boundary/ready', qos.LATCHED)
        self._pub_ready.publish(Bool(data=False))
        self.create_subscription(
            JointState, 'motors/thrust_cmd', self._on_thrust_cmd, qos.COMMAND, raw=True
        )
        self.create_subscription(
            DiagnosticStatus, 'supervisor/state', self._on_supervisor, qos.LATCHED
        )
        self._diag = NodeDiagnostics(
            self, cfg['diagnostics'], values=self._link_values, suffix='teensy link'
        )
        health = self._diag.health
        health.add_input('motors/thrust_cmd', cfg['plant'].control_rate_hz)
        health.add_output('imu/raw', imu_p.rate_hz)
        health.add_output('lidar/front/range', lp.rate_hz)
        health.add_output('lidar/left/range', lp.rate_hz)
        for fault in ('frame_errors', 'commands_rejected', 'link_down'):
            health.add_fault(fault)
        self._health = health
        # The reader thread's health events, applied on the executor's thread (the
        # health's meters are not thread-safe; deque appends and pops are).
        self._health_later: deque[tuple[str, str, int]] = deque(maxlen=10000)
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._run, name='teensy-reader', daemon=True)
        self._reader.start()
        self.get_logger().info(f'teensy_bridge: port {t.port} at {t.baud} baud')

    # ------------------------------------------------------------------ port
    def _open(self) -> None:
        now = time.monotonic()
        if now < self._next_open:
            return
        self._next_open = now + self._t.reconnect_period_s
        try:
            port = serial.Serial(
                self._t.port, self._t.baud, timeout=0, write_timeout=WRITE_TIMEOUT_S
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            self._open_errors += 1
            if self._open_errors == 1:
                self.get_logger().error(
                    f'teensy.port {self._t.port}: cannot open ({exc}); retrying every '
                    f'{self._t.reconnect_period_s} s'
                )
            return
        try:
            # What the Teensy sent while nobody read waits in the buffers: stale, so never
            # published (its stamps would map to its arrival).
            port.reset_input_buffer()
        except (serial.SerialException, OSError, termios_error):
            pass
        with self._lock:
            self._port = port
            self._write_locked(self._link.open(time.time_ns()))
        self._open_errors = 0

    def _close(self, why: str) -> None:
        with self._lock:
            port, self._port = self._port, None
            self._link.close(time.time_ns())
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
            self.get_logger().error(f'teensy.port {self._t.port}: {why}')

    def _write_locked(self, data: bytes) -> None:
        """Write to the port (the lock is held); an error closes it (handled by the reader)."""
        if data and self._port is not None:
            try:
                self._port.write(data)
            except serial.SerialTimeoutException:
                # The Teensy is not reading (its buffer full): this frame is lost and
                # counted; the next command comes in one control period.
                self._link.counters['write_timeouts'] += 1
            except (serial.SerialException, OSError) as exc:
                self._write_error = str(exc)

    _write_error: str | None = None

    # ------------------------------------------------------------------ reader
    def _run(self) -> None:
        while not self._stop.is_set():
            port = self._port
            if port is None:
                self._open()
                self._after_io()
                if self._port is None:
                    self._stop.wait(0.05)
                continue
            try:
                ready, _, _ = select.select([port.fileno()], [], [], READ_WAIT_S)
                data = os.read(port.fileno(), READ_CHUNK) if ready else b''
                if ready and not data:
                    raise OSError('end of file')
            except (OSError, ValueError, serial.SerialException) as exc:
                self._close(f'read failed ({exc}): link lost; reconnecting')
                self._after_io()
                continue
            now = time.time_ns()
            with self._lock:
                released = self._link.receive(data, now) if data else []
                self._write_locked(self._link.poll(now))
            for item in released:
                self._publish(item)
            self._after_io()

    def _after_io(self) -> None:
        if self._write_error is not None:
            why, self._write_error = self._write_error, None
            self._close(f'write failed ({why}): link lost; reconnecting')
        log = self.get_logger()
        for event in self._link.pop_events():
            if event.kind in p.ERROR_KINDS:
                self._health_later.append(('fault', 'frame_errors', time.time_ns()))
            if event.kind == 'state_down':
                self._health_later.append(('fault', 'link_down', time.time_ns()))
            text = f'teensy link: {event.message}'
            # One call site per severity: rclpy refuses a site that changes it.
            if event.level == 'error':
                log.error(text)
            elif event.level == 'warning':
                log.warning(text)
            else:
                log.info(text)
        self._log_summary()
        up = self._link.up
        if up != self._was_up:
            self._was_up = up
            self._pub_ready.publish(Bool(data=up))

    def _log_summary(self) -> None:
        """Every SUMMARY_PERIOD_S, one line of the error totals if they changed (the
        first error of each kind was logged when it came)."""
        now = time.monotonic()
        if now < self._next_summary:
            return
        self._next_summary = now + SUMMARY_PERIOD_S
        with self._lock:
            stats = self._link.stats()
        totals = {k: stats[k] for k in SUMMARY_KEYS if stats.get(k)}
        if totals != self._last_summary:
            self._last_summary = totals
            self.get_logger().warning(
                'teensy link totals: ' + ', '.join(f'{k} {v}' for k, v in totals.items())
            )

    def _publish(self, item: ImuOut | LidarOut) -> None:
        if isinstance(item, ImuOut):
            s = item.sample
            w, x, y, z = s.quaternion_wxyz
            self._pub_imu.publish(
                self._out_imu.write(item.stamp_ns, (x, y, z, w), s.gyro_rad_s, s.accel_mps2)
            )
            self._health_later.append(('out', 'imu/raw', item.stamp_ns))
        else:
            r = item.ranges
            for pub, out, topic, status, value in (
                (self._pub_front, self._out_front, 'lidar/front/range', r.front_status, r.front_m),
                (self._pub_left, self._out_left, 'lidar/left/range', r.left_status, r.left_m),
            ):
                v = range_value(status, value)
                if v is None:
                    with self._lock:
                        self._link.counters['ranges_not_published'] += 1
                    continue
                pub.publish(out.write(item.stamp_ns, v))
                self._health_later.append(('out', topic, item.stamp_ns))
        self.latencies_ns.append(time.time_ns() - item.arrival_ns)
        if len(self.latencies_ns) > 100000:
            del self.latencies_ns[:50000]

    # ------------------------------------------------------------------ commands
    def _on_supervisor(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        armed = values.get('motors_enabled') == 'true'
        if armed != self._armed:
            self._armed = armed
            self.get_logger().info(f'supervisor: motors {"enabled" if armed else "disabled"}')

    def _on_thrust_cmd(self, data: bytes) -> None:
        received = time.time_ns()
        try:
            stamp_ns, names, effort = messages.thrust_cmd_from_cdr(data)
            self._health.seen_in('motors/thrust_cmd', stamp_ns)
            checked = check_thrust_command(
                names,
                effort,
                self._vehicle.motor_thrust_max_n,
                (received - stamp_ns) / 1e9,
                self._command_timeout_s,
            )
            thrusts = tuple(checked.thrusts_n)
        except (messages.MessageError, CommandRejected) as exc:
            # A NaN never reaches a motor: a bad command is zero thrust.
            self._health.fault('commands_rejected', received)
            self.get_logger().error(
                f'motors/thrust_cmd rejected: {exc}; zero thrust', throttle_duration_sec=1.0
            )
            stamp_ns, thrusts = None, ZERO_THRUST
        if not all(math.isfinite(v) for v in thrusts):
            thrusts = ZERO_THRUST
        with self._lock:
            self._write_locked(self._link.command(thrusts, self._armed, stamp_ns))
            written = self._link.up
        if written:
            self.command_latencies_ns.append(time.time_ns() - received)
            if len(self.command_latencies_ns) > 100000:
                del self.command_latencies_ns[:50000]

    # ------------------------------------------------------------------ reporting
    def _apply_health_events(self) -> None:
        while self._health_later:
            kind, name, ns = self._health_later.popleft()
            if kind == 'out':
                self._health.seen_out(name, ns)
            else:
                self._health.fault(name, ns)

    def _link_values(self) -> list[tuple[str, str | bool | int | float | None]]:
        # Called by the diagnostics timer just before it reads the health.
        self._apply_health_events()
        with self._lock:
            stats = self._link.stats()
        stats['port'] = self._t.port
        stats['supervisor_motors_enabled'] = self._armed
        return list(stats.items())

    def link_stats(self) -> dict[str, float | int | str | None]:
        """The link's counters now (tests, the bench)."""
        with self._lock:
            return self._link.stats()

    def stats(self) -> dict[str, object]:
        """The link's counters and the bridge's own latencies (ms: median, p99)."""

        def pct(values: list[int], q: float) -> float | None:
            if not values:
                return None
            ordered = sorted(values)
            return ordered[min(len(ordered) - 1, int(math.ceil(q * len(ordered))) - 1)] / 1e6

        out: dict[str, object] = dict(self.link_stats())
        for name, values in (
            ('publish', list(self.latencies_ns)),
            ('command', list(self.command_latencies_ns)),
        ):
            out[f'{name}_latency_median_ms'] = pct(values, 0.5)
            out[f'{name}_latency_p99_ms'] = pct(values, 0.99)
            out[f'{name}_latency_samples'] = len(values)
        return out

    def close(self) -> None:
        """Disarm the Teensy, stop the reader, close the port; log (and write) the stats."""
        with self._lock:
            # A clean stop tells the firmware at once (its watchdog would in 100 ms).
            self._write_locked(self._link.command(ZERO_THRUST, False, None))
        self._stop.set()
        self._reader.join(2.0)
        if self._port is not None:
            try:
                self._port.close()
            except (serial.SerialException, OSError):
                pass
        stats = self.stats()
        self.get_logger().info(f'teensy link stats: {json.dumps(stats)}')
        if self._stats_path:
            Path(self._stats_path).write_text(json.dumps(stats, indent=2))


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros teensy_bridge``."""
    return run_node('teensy_bridge', __doc__.splitlines()[0], TeensyBridgeNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
