# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``teensy_bridge``: the real vehicle's Teensy 3.6 in place of the simulated plant.

A managed (lifecycle) node that, active, owns exactly the plant's boundary topics, read
from the serial link and stamped with the Teensy's sample time, and forwards
``motors/thrust_cmd``.  The protocol and every link rule are the pure
:class:`quadfloat_ros.bridge.link.Link` (docs/teensy_protocol.md).  Topics and
parameters: ``teensy_bridge --help``.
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
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import BatteryState, Imu, JointState, Range
import serial
from std_msgs.msg import Bool, UInt8

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.battery import battery_reading
from quadfloat_ros.bridge.bno055 import Calibration, imu_covariances
from quadfloat_ros.bridge.link import (
    BatteryOut,
    ImuOut,
    LidarOut,
    Link,
    LinkParams,
    LinkState,
    range_value,
)
from quadfloat_ros.bridge.thrust_curve import curve_message, sensor_config_message  # H2
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.cdr import ImuWriter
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
# Longest the reader thread takes to stop (it wakes every READ_WAIT_S).
READER_JOIN_S = 2.0
SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE


class TeensyBridgeNode(WatchesQos, LifecycleNode):
    """The serial link to the Teensy, a managed node: boundary topics out, thrust in.

    A managed (lifecycle) node, as ROS drivers are: built, it holds no port; **configure**
    opens ``teensy.port`` and waits for the handshake (the Teensy's HELLO within
    ``teensy.handshake_timeout_s``; a missing device, a port that cannot be opened, no
    HELLO or another protocol version: FAILURE, the reason logged); **activate** starts
    publishing and forwarding commands; **deactivate** sends zero thrust disarmed and
    stops both; **cleanup** and **shutdown** close the port (shutdown from active stops the
    motors first); an error closes it too.  ``quadfloat sim --bridge`` and the launch file
    drive configure then activate; ``autostart`` does it in the node itself (a node run
    alone: the pip stack has no ``ros2 lifecycle``).

    Active, it owns exactly the plant's boundary topics: publishes ``imu/raw``
    (sensor_msgs/Imu), ``lidar/front/range`` and ``lidar/left/range`` (sensor_msgs/Range),
    same frames, QoS and units as ``plant`` (the IMU's covariances are the real BNO055's,
    from its data sheet and its calibration status: :mod:`quadfloat_ros.bridge.bno055`),
    each stamped with its sample time (the Teensy's ``micros()`` mapped by the link's
    clock estimate, not the arrival time), and ``imu/calibration`` (std_msgs/UInt8, latched:
    the BNO055's CALIB_STAT byte, at each change); subscribes ``motors/thrust_cmd``
    (sensor_msgs/JointState) and forwards it as a MOTOR_COMMAND frame with the mixer's
    arming request (``motors/armed``, std_msgs/Bool, latched; activation never arms: a
    request already true when it activates is forwarded only after it went false and true
    again).  No ``/clock`` (real time:
    the nodes of the graph run on the wall clock) and no ground truth.  ``boundary/ready``
    (std_msgs/Bool, latched) is true while the node is active and the link is up.

    The serial port (pyserial; ``teensy.port``, ``teensy.baud``) is read by a thread of its
    own, which publishes as soon as a frame is complete; the protocol and every link rule
    are the pure :class:`quadfloat_ros.bridge.link.Link` (docs/teensy_protocol.md).  A port
    that disappears (unplugged) once configured is retried every
    ``teensy.reconnect_period_s``; while the link is not up nothing is published and no
    command is sent.  Link statistics (frames, errors by kind, resyncs, lost frames,
    restarts, clock offset and drift, transport lag) and the lifecycle state are the node's
    ``/diagnostics`` values, in every state.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('teensy_bridge', **kwargs)
        # Real time: the Teensy's stamps map to the wall clock, whatever the graph says.
        self.set_parameters([Parameter('use_sim_time', value=False)])
        cfg = declare_config(
            self,
            ['vehicle', 'imu', 'lidar', 'plant', 'teensy', 'supervisor', 'diagnostics', 'frames'],
        )
        self._cells = cfg['supervisor'].battery_cells
        self._prefix = cfg['frames'].prefix
        self._t = cfg['teensy']
        self._declare_parameters()
        #: Done (exit code 1) when ``autostart`` could not bring the node up.
        self.stopped: Future = Future()
        self._create_link(cfg)
        self._reset_state()
        self._create_outputs(cfg)
        self._create_inputs()
        self._create_diagnostics(cfg)
        # The reader thread's health events, applied on the executor's thread (the
        # health's meters are not thread-safe; deque appends and pops are).
        self._health_later: deque[tuple[str, str, int]] = deque(maxlen=10000)
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self.get_logger().info(
            f'teensy_bridge: unconfigured; configure opens teensy.port {self._t.port} at '
            f'{self._t.baud} baud'
        )
        if self._autostart:
            self._autostart_timer = self.create_timer(0.0, self._on_autostart)

    def _declare_parameters(self) -> None:
        self._stats_path: str = self.declare_parameter(
            'stats_path',
            '',
            ParameterDescriptor(
                description="write the link's counters and latencies (JSON) here at the end",
                read_only=True,
            ),
        ).value
        self._autostart = bool(
            self.declare_parameter(
                'autostart',
                False,
                ParameterDescriptor(
                    description='configure and activate at start, as a lifecycle manager '
                    'would (a bridge run alone; quadfloat sim and the launch file drive '
                    'the transitions themselves); a failed transition ends the node (exit 1)',
                    read_only=True,
                ),
            ).value
        )

    def _create_link(self, cfg: dict[str, Any]) -> None:
        """The protocol's link to the Teensy (the port opens at configure)."""
        self._vehicle = cfg['vehicle']
        self._command_timeout_s = cfg['plant'].command_timeout_s
        t = self._t
        self._link = Link(
            LinkParams(
                hello_period_s=t.hello_period_s,
                heartbeat_period_s=t.heartbeat_period_s,
                link_timeout_s=t.link_timeout_s,
                clock_window_s=t.clock_window_s,
                clock_bin_s=t.clock_bin_s,
                # H2: the thrust curve and the BNO055 fusion mode, at every handshake
                thrust_curve=curve_message(t.thrust_curve_pulse_us, t.thrust_curve_thrust_n),
                sensor_config=sensor_config_message(t.imu_fusion),
            )
        )

    def _reset_state(self) -> None:
        """The port, the arming and activation state, the counters."""
        self._lock = threading.Lock()  # the link and the port: reader thread + callbacks
        self._port: serial.Serial | None = None
        self._next_open = 0.0
        self._armed = False
        # Activation never arms: an arming request older than it is not forwarded until
        # motors/armed goes false and true again (a disarm, then an arm).
        self._arm_blocked = False
        self._ready: bool | None = None  # boundary/ready as last published
        self._active = False
        self._calibration: int | None = None  # the newest CALIB_STAT byte
        self._handshake = threading.Event()  # the link left 'waiting' (reader thread)
        self.inactive_commands = 0  # motors/thrust_cmd received while not active
        self.unpublished_inactive = 0  # samples received while not active
        self._open_errors = 0
        self._next_summary = 0.0
        self._last_summary: dict[str, float | int | str | None] = {}
        self.latencies_ns: list[int] = []  # frame complete -> published (bench)
        self.command_latencies_ns: list[int] = []  # command received -> frame written

    def _create_outputs(self, cfg: dict[str, Any]) -> None:
        imu_p, lp, prefix = cfg['imu'], cfg['lidar'], self._prefix
        # The real BNO055's covariances (data sheet and calibration status, bridge/
        # bno055.py), not the simulator's noise model: one writer per CALIB_STAT byte.
        self._imu_frame = prefix + imu_p.frame_id
        self._imu_writers: dict[int, ImuWriter] = {}
        self._out_front = messages.range_writer(
            prefix + 'lidar_front', lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
        )
        self._out_left = messages.range_writer(
            prefix + 'lidar_left', lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
        )
        # Lifecycle publishers: silent unless the node is active.  The vehicle runs in
        # real time: REP 2003's sensor-data QoS (qos.sensor_pub), overridable.
        sensor, overridable = qos.sensor_pub, qos.OVERRIDABLE
        self._pub_imu = self.create_lifecycle_publisher(
            Imu, 'imu/raw', sensor(False), qos_overriding_options=overridable
        )
        self._pub_front = self.create_lifecycle_publisher(
            Range, 'lidar/front/range', sensor(False), qos_overriding_options=overridable
        )
        self._pub_left = self.create_lifecycle_publisher(
            Range, 'lidar/left/range', sensor(False), qos_overriding_options=overridable
        )
        self._pub_calibration = self.create_lifecycle_publisher(
            UInt8, 'imu/calibration', qos.LATCHED
        )
        self._pub_battery = self.create_lifecycle_publisher(BatteryState, 'battery', qos.BATTERY)
        # Said in every state: false unless active with the link up.
        self._pub_ready = self.create_publisher(Bool, 'boundary/ready', qos.LATCHED)
        self._publish_ready()

    def _create_inputs(self) -> None:
        self.create_subscription(
            JointState, 'motors/thrust_cmd', self._on_thrust_cmd, qos.COMMAND, raw=True
        )
        self.create_subscription(Bool, 'motors/armed', self._on_armed, qos.LATCHED)

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self, cfg['diagnostics'], values=self._link_values, suffix='teensy link'
        )
        health = self._diag.health
        health.add_input('motors/thrust_cmd', cfg['plant'].control_rate_hz)
        health.add_output('imu/raw', cfg['imu'].rate_hz)
        health.add_output('lidar/front/range', cfg['lidar'].rate_hz)
        health.add_output('lidar/left/range', cfg['lidar'].rate_hz)
        for fault in ('frame_errors', 'commands_rejected', 'link_down'):
            health.add_fault(fault)
        self._health = health

    # ------------------------------------------------------------------ lifecycle
    @property
    def lifecycle_state(self) -> str:
        """``unconfigured``, ``inactive``, ``active``, ``finalized`` (or a transition's)."""
        return str(self._state_machine.current_state[1])

    def _on_autostart(self) -> None:
        self.destroy_timer(self._autostart_timer)
        for label, trigger in (
            ('configure', self.trigger_configure),
            ('activate', self.trigger_activate),
        ):
            if trigger() != SUCCESS:
                self.get_logger().error(f'autostart: {label} failed: stopping')
                self.stopped.set_result(1)
                return

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the port and wait for the Teensy's HELLO (``teensy.handshake_timeout_s``)."""
        log = self.get_logger()
        error = self._open(first=True)
        if error is not None:
            log.error(f'configure failed: {error}')
            return FAILURE
        self._stop.clear()
        self._handshake.clear()
        self._reader = threading.Thread(target=self._run, name='teensy-reader', daemon=True)
        self._reader.start()
        # The reader thread sets the event when the link leaves 'waiting' (a HELLO came).
        self._handshake.wait(self._t.handshake_timeout_s)
        with self._lock:
            link_state, hello = self._link.state, self._link.teensy_hello
        if link_state is LinkState.UP:
            log.info(f'configured: link up on {self._t.port}; activate to publish and command')
            return SUCCESS
        if link_state is LinkState.VERSION_MISMATCH and hello is not None:
            why = (
                f'the Teensy speaks protocol version {hello.protocol_version}, this bridge '
                f'{p.PROTOCOL_VERSION} (firmware {hello.firmware_major}.{hello.firmware_minor}.'
                f'{hello.firmware_patch} id {hello.firmware_id:08x}): flash the matching firmware'
            )
        else:
            why = (
                f'no HELLO from the Teensy on {self._t.port} within '
                f'teensy.handshake_timeout_s = {self._t.handshake_timeout_s} s (link '
                f'{link_state.value}): is the firmware running?'
            )
        log.error(f'configure failed: {why}')
        self._release()
        return FAILURE

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish the samples and forward the commands."""
        result = super().on_activate(state)  # the lifecycle publishers
        self._arm_blocked = self._armed
        if self._arm_blocked:
            self.get_logger().warning(
                'motors/armed was already true: the motors stay disarmed until it goes '
                'false and true again (disarm, then arm)'
            )
        self._active = True
        if self._calibration is not None:
            self._pub_calibration.publish(UInt8(data=self._calibration))
        self._publish_ready()
        self.get_logger().info('active: publishing, forwarding motors/thrust_cmd')
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Zero thrust, disarmed, at once; then publish and forward nothing."""
        self._active = False
        self._stop_motors()
        self._publish_ready()
        self.get_logger().info('inactive: zero thrust sent disarmed; nothing published')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the port."""
        self._release()
        self.get_logger().info(f'unconfigured: teensy.port {self._t.port} closed')
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: the motors stopped if it was active, the port closed."""
        was_active = self._active
        if was_active:
            super().on_deactivate(state)  # the lifecycle publishers
        self._stop_and_close(stop_motors=was_active)
        self.get_logger().info('finalized: port closed')
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: stop the motors, close the port, back to unconfigured."""
        self._stop_and_close()
        self.get_logger().error('error in a transition: motors stopped, port closed')
        return SUCCESS

    def _stop_and_close(self, stop_motors: bool = True) -> None:
        """Inactive; the motors told to stop (zero thrust, disarmed), the port closed,
        ``boundary/ready`` false: what shutdown and an error leave."""
        self._active = False
        if stop_motors:
            self._stop_motors()
        self._release()
        self._publish_ready()

    def _stop_motors(self) -> None:
        with self._lock:
            # The firmware would stop them within its watchdog; this tells it at once.
            self._write_locked(self._link.command(ZERO_THRUST, False, None))

    def _release(self) -> None:
        """Stop the reader thread and close the port (the link closed)."""
        self._stop.set()
        if self._reader is not None:
            self._reader.join(READER_JOIN_S)
            self._reader = None
        self._close_port()
        self._link.pop_events()  # 'port closed: link lost' is not news here
        self._handshake.clear()

    def _publish_ready(self) -> None:
        ready = self._active and self._link.up
        if ready != self._ready:
            self._ready = ready
            self._pub_ready.publish(Bool(data=ready))

    # ------------------------------------------------------------------ port
    def _open(self, first: bool = False) -> str | None:
        """Open the port and send HELLO; return why it failed (None: open).

        Every ``teensy.reconnect_period_s`` at most (the reader's retries; ``first``: at
        once, from configure, which reports the failure itself).
        """
        now = time.monotonic()
        if not first and now < self._next_open:
            return 'retry not due'
        self._next_open = now + self._t.reconnect_period_s
        try:
            port = serial.Serial(
                self._t.port, self._t.baud, timeout=0, write_timeout=WRITE_TIMEOUT_S
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            self._open_errors += 1
            why = f'teensy.port {self._t.port}: cannot open ({exc})'
            if self._open_errors == 1 and not first:
                self.get_logger().error(f'{why}; retrying every {self._t.reconnect_period_s} s')
            return why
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
        return None

    def _close(self, why: str) -> None:
        if self._close_port():
            self.get_logger().error(f'teensy.port {self._t.port}: {why}')

    def _close_port(self) -> bool:
        """Close the link and the port; return whether a port was open."""
        with self._lock:
            port, self._port = self._port, None
            self._link.close(time.time_ns())
        if port is None:
            return False
        try:
            port.close()
        except (serial.SerialException, OSError):
            pass
        return True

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
        if self._link.state is not LinkState.WAITING and self._port is not None:
            self._handshake.set()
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
        self._publish_ready()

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

    def _publish_battery(self, item: BatteryOut) -> None:
        b = item.battery
        r = battery_reading(b.voltage_v, b.esc_power_present, self._cells)
        nan = float('nan')
        msg = BatteryState(
            voltage=r.voltage_v,
            temperature=nan,
            current=nan,
            charge=nan,
            capacity=nan,
            design_capacity=nan,
            percentage=nan,
            power_supply_status=r.power_supply_status,
            power_supply_health=r.power_supply_health,
            power_supply_technology=r.power_supply_technology,
            present=r.present,
            cell_voltage=list(r.cell_voltage_v),
            cell_temperature=[nan] * len(r.cell_voltage_v),
        )
        msg.header.stamp = messages.ns_to_stamp(item.stamp_ns)
        msg.header.frame_id = self._prefix + 'base_link'
        self._pub_battery.publish(msg)

    def _publish(self, item: ImuOut | LidarOut | BatteryOut) -> None:
        if not self._active:
            self.unpublished_inactive += 1  # the reader thread's own counter
            return
        if isinstance(item, BatteryOut):
            self._publish_battery(item)
        elif isinstance(item, ImuOut):
            s = item.sample
            if s.calibration != self._calibration:
                self._calibration = s.calibration
                self._pub_calibration.publish(UInt8(data=s.calibration))
            w, x, y, z = s.quaternion_wxyz
            self._pub_imu.publish(
                self._imu_writer(s.calibration).write(
                    item.stamp_ns, (x, y, z, w), s.gyro_rad_s, s.accel_mps2
                )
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

    def _imu_writer(self, calibration: int) -> ImuWriter:
        writer = self._imu_writers.get(calibration)
        if writer is None:
            cov = imu_covariances(Calibration.from_byte(calibration))
            writer = self._imu_writers[calibration] = messages.imu_writer(
                self._imu_frame,
                list(cov.orientation_rad2),
                list(cov.angular_velocity_rad2_s2),
                list(cov.linear_acceleration_m2_s4),
            )
        return writer

    # ------------------------------------------------------------------ commands
    def _on_armed(self, msg: Bool) -> None:
        armed = bool(msg.data)
        if not armed:
            self._arm_blocked = False  # a disarm: the next arming request is a fresh one
        if armed != self._armed:
            self._armed = armed
            self.get_logger().info(f'motors/armed: {"armed" if armed else "disarmed"}')

    def _on_thrust_cmd(self, data: bytes) -> None:
        received = time.time_ns()
        if not self._active:
            self.inactive_commands += 1  # forwarded only while active
            return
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
            armed = self._armed and not self._arm_blocked
            self._write_locked(self._link.command(thrusts, armed, stamp_ns))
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
        stats['lifecycle_state'] = self.lifecycle_state
        stats['motors_armed'] = self._armed
        stats['commands_while_inactive'] = self.inactive_commands
        stats['samples_while_inactive'] = self.unpublished_inactive
        if self._calibration is not None:
            c = Calibration.from_byte(self._calibration)
            stats['imu_calibration'] = c.text()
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
        """Stop the motors, stop the reader, close the port; log (and write) the stats."""
        if self._active:
            self._active = False
            self._stop_motors()  # a clean stop tells the firmware at once
        self._release()
        stats = self.stats()
        self.get_logger().info(f'teensy link stats: {json.dumps(stats)}')
        if self._stats_path:
            Path(self._stats_path).write_text(json.dumps(stats, indent=2))


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros teensy_bridge``."""
    return run_node(
        'teensy_bridge', __doc__.splitlines()[0], TeensyBridgeNode, args, done_attr='stopped'
    )


if __name__ == '__main__':
    raise SystemExit(main())
