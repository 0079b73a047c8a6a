# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The host side of the Teensy link: handshake, liveness, restarts, samples to publish.

:class:`Link` implements docs/teensy_protocol.md section 4 without any I/O: the shell
hands it the bytes read and the time, writes the bytes it returns and publishes the
samples it releases.  Its states and the arming latch: docs/bridge.md, The link.
Pure Python; no rclpy, no pyserial.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import enum
import math

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.clock import NS_PER_S, NS_PER_US, ClockMap, StreamStamps

__all__ = [
    'LinkState',
    'LinkParams',
    'ImuOut',
    'LidarOut',
    'BatteryOut',
    'LinkEvent',
    'Link',
    'range_value',
    'reset_cause_name',
]


class LinkState(enum.StrEnum):
    """Where the link is (section 4 of the protocol document)."""

    CLOSED = 'closed'
    WAITING = 'waiting'
    UP = 'up'
    VERSION_MISMATCH = 'version_mismatch'
    DOWN = 'down'


@dataclass(frozen=True)
class LinkParams:
    """Timing of the link (``teensy`` section of the YAML, see ``params/interfaces.py``)."""

    hello_period_s: float = 1.0
    heartbeat_period_s: float = 0.1
    link_timeout_s: float = 0.3
    clock_window_s: float = 20.0
    clock_bin_s: float = 0.5
    host_version: tuple[int, int, int] = (0, 1, 0)
    host_id: int = 0
    # ---- H2: sent after every host HELLO (the firmware refuses to arm without a curve) ----
    thrust_curve: p.ThrustCurve | None = None
    sensor_config: p.SensorConfig | None = None
    # ---- end H2 ----


@dataclass(frozen=True)
class ImuOut:
    """An IMU sample to publish, stamped with its sample time (host ns)."""

    stamp_ns: int
    sample: p.ImuSample
    arrival_ns: int


@dataclass(frozen=True)
class LidarOut:
    """A LiDAR pair to publish, stamped with its sample time (host ns)."""

    stamp_ns: int
    ranges: p.LidarRanges
    arrival_ns: int


@dataclass(frozen=True)
class BatteryOut:
    """A BATTERY reading to publish, stamped with its sample time (host ns)."""

    stamp_ns: int
    battery: p.Battery
    arrival_ns: int


@dataclass(frozen=True)
class LinkEvent:
    """Something to log: ``level`` is ``info``, ``warning`` or ``error``."""

    level: str
    kind: str
    message: str


def range_value(status: int, range_m: float) -> float | None:
    """The ``sensor_msgs/Range.range`` of a VL53L0X reading, or None: not to publish.

    Status 0: the range; 4 (phase fail, beyond the maximum): +inf; 3 (below the
    minimum): -inf (REP 117); anything else (sigma/signal/hardware fail, no update):
    nothing.
    """
    if status == p.RangeStatus.VALID:
        return range_m
    if status == p.RangeStatus.PHASE_FAIL:
        return math.inf
    if status == p.RangeStatus.MIN_RANGE_FAIL:
        return -math.inf
    return None


def reset_cause_name(cause: int) -> str:
    """The name of a HELLO's ``reset_cause`` (:class:`~.messages.ResetCause`), lower case."""
    try:
        return p.ResetCause(cause).name.lower()
    except ValueError:
        return f'cause {cause}'


LAG_WINDOW = 500  # samples of the transport lag kept for its median
#: The stamped samples published, each with the counter of how many were.
_PUBLISHED_COUNTER = {
    p.ImuSample: 'imu_published',
    p.LidarRanges: 'lidar_published',
    p.Battery: 'battery_published',
}


class Link:
    """The link state machine and the Teensy session's counters.

    :param params: timing and the host's identity.
    """

    def __init__(self, params: LinkParams | None = None) -> None:
        self.params = params or LinkParams()
        self.state = LinkState.CLOSED
        self.clock = ClockMap(self.params.clock_window_s, self.params.clock_bin_s)
        self._stamps = {kind: StreamStamps() for kind in _PUBLISHED_COUNTER}
        self._unmapped: list[tuple[p.ImuSample | p.LidarRanges | p.Battery, int, int]] = []
        self._released: list[ImuOut | LidarOut | BatteryOut] = []
        self.decoder = p.FrameDecoder()
        self.rx_seq = p.SequenceTracker()
        self._tx_seq = 0
        self._events: list[LinkEvent] = []
        self._logged: set[str] = set()
        self._last_valid_ns: int | None = None
        self._next_hello_ns = 0
        self._next_heartbeat_ns = 0
        self._pending_reply = False  # a Teensy HELLO that starts a session waits for ours
        self._lags_ns: deque[int] = deque(maxlen=LAG_WINDOW)
        self.teensy_hello: p.Hello | None = None
        self.teensy_arming: p.ArmingState | None = None
        self.teensy_fault: p.Fault | None = None
        self.teensy_battery: p.Battery | None = None
        # Acknowledgement: seq of the last ARMING_STATE / FAULT received (None: none yet).
        self._ack_arming_seq: int | None = None
        self._ack_fault_seq: int | None = None
        # Arming (see the module docstring): the last request, whether it is fresh, and
        # whether its release (armed = 0) has gone out.
        self._arm_requested = False
        self._arm_fresh = False
        self._arm_released = False
        # ---- H2: the Teensy's sensor health and bring-up state (last frame of each) ----
        self.teensy_sensors: p.SensorStatus | None = None
        self.teensy_bringup: p.BringupStatus | None = None
        # ---- end H2 ----
        self.counters: dict[str, int] = dict.fromkeys(
            (
                'opens',
                'closes',
                'teensy_hellos',
                'teensy_restarts',
                'version_mismatches',
                'link_timeouts',
                'recoveries',
                'imu_published',
                'lidar_published',
                'battery_published',
                'unpublished_not_up',
                'ranges_not_published',
                'commands_sent',
                'commands_not_sent',
                'write_timeouts',
                'decoder_errors_seen',
                'arming_handshakes',
                'teensy_self_disarms',
            ),
            0,
        )

    # ------------------------------------------------------------------ port
    def open(self, now_ns: int) -> bytes:
        """The port was (re)opened: new decoder, sequence 0, HELLO out.

        :return: the bytes to write (the host's HELLO).
        """
        self.counters['opens'] += 1
        self.decoder = p.FrameDecoder()
        self.rx_seq = p.SequenceTracker()
        self._reset_clock()
        self._tx_seq = 0
        self.teensy_hello = None
        self.teensy_arming = None
        self._ack_arming_seq = self._ack_fault_seq = None
        self._arm_requested = self._arm_fresh = self._arm_released = False
        self._last_valid_ns = None
        self._set_state(LinkState.WAITING, 'info', 'port open: HELLO sent, waiting for the Teensy')
        self._next_heartbeat_ns = now_ns
        return self._hello(now_ns)

    def _reset_clock(self) -> None:
        if self._unmapped:
            self._map_unmapped()  # samples of the old session keep its estimate
        self.clock.reset()
        for stream in self._stamps.values():
            stream.reset()

    def close(self, now_ns: int) -> None:
        """The port is gone (unplugged, an I/O error): nothing is published until it is
        open again and the Teensy has said HELLO."""
        if self.state is LinkState.CLOSED:
            return
        self.counters['closes'] += 1
        self._set_state(LinkState.CLOSED, 'error', 'port closed: link lost')

    # ------------------------------------------------------------------ in
    def receive(self, chunk: bytes, now_ns: int) -> list[ImuOut | LidarOut | BatteryOut]:
        """Decode ``chunk`` (read at ``now_ns``); return the samples to publish.

        Every sample of the chunk enters the clock estimate before any is mapped: a
        backlog read in one go (samples queued while the host was busy or the port
        closed) is then stamped with the offset its least-delayed sample shows, at its
        own spacing, instead of each at the chunk's arrival.
        """
        for item in self.decoder.feed(chunk):
            if isinstance(item, p.DecodeFailure):
                self.counters['decoder_errors_seen'] += 1
                self._event('warning', item.kind, f'frame dropped ({item.kind}): {item.message}')
                continue
            self._on_frame(item, now_ns)
        self._map_unmapped()
        out, self._released = self._released, []
        return out

    def _map_unmapped(self) -> None:
        """Stamp the samples observed since the last mapping (each stream in order)."""
        for msg, t_us, arrival_ns in self._unmapped:
            stamp_ns = self._stamps[type(msg)].stamp(t_us, self.clock.to_host_ns(t_us), arrival_ns)
            self._lags_ns.append(arrival_ns - stamp_ns)
            if isinstance(msg, p.ImuSample):
                self._released.append(ImuOut(stamp_ns, msg, arrival_ns))
            elif isinstance(msg, p.Battery):
                self._released.append(BatteryOut(stamp_ns, msg, arrival_ns))
            else:
                self._released.append(LidarOut(stamp_ns, msg, arrival_ns))
        self._unmapped.clear()

    def _on_frame(self, frame: p.Frame, now_ns: int) -> None:
        msg = frame.message
        is_hello = isinstance(msg, p.Hello)
        event = self.rx_seq.observe(frame.seq, is_hello=is_hello)
        if event is p.SeqEvent.RESTART:
            self.counters['teensy_restarts'] += 1
            self._reset_clock()
            self._ack_arming_seq = self._ack_fault_seq = None
            self.teensy_arming = None
            self._arm_fresh = False  # it rebooted disarmed: re-arming needs a fresh request
            self._event(
                'error',
                'teensy_restart',
                f'Teensy restarted (sequence {frame.seq}): clock estimate reset',
                once=False,
            )
            if self.state is LinkState.UP and not is_hello:
                # A reset whose HELLO was lost: its version is unknown until the next one.
                self._set_state(LinkState.WAITING, 'warning', 'waiting for the HELLO')
        elif event is p.SeqEvent.GAP:
            self._event('warning', 'sequence_gap', f'{self.rx_seq.last_lost} frame(s) lost')
        self._last_valid_ns = now_ns
        if is_hello:
            assert isinstance(msg, p.Hello)
            self._on_hello(msg, event)
            return
        if self.state is LinkState.DOWN:
            self.counters['recoveries'] += 1
            self._set_state(LinkState.UP, 'info', 'link up again (frames resumed)')
        if isinstance(msg, p.ArmingState):
            self._ack_arming_seq = frame.seq
            self._on_arming(msg, now_ns)
        elif isinstance(msg, p.Fault):
            self._ack_fault_seq = frame.seq
            self._on_fault(msg, now_ns)
        elif isinstance(msg, p.SensorStatus):
            self._on_sensor_status(msg)
        elif isinstance(msg, p.BringupStatus):
            self.teensy_bringup = msg
        elif isinstance(msg, (p.ImuSample, p.LidarRanges, p.Battery)):
            if isinstance(msg, p.Battery):
                self.teensy_battery = msg
            if self.state is not LinkState.UP:
                self.counters['unpublished_not_up'] += 1
                return
            self._unmapped.append((msg, self.clock.observe(msg.stamp_us, now_ns), now_ns))
            self.counters[_PUBLISHED_COUNTER[type(msg)]] += 1

    def _on_hello(self, msg: p.Hello, event: p.SeqEvent) -> None:
        self.counters['teensy_hellos'] += 1
        self.teensy_hello = msg
        fw = (
            f'firmware {msg.firmware_major}.{msg.firmware_minor}.{msg.firmware_patch} '
            f'id {msg.firmware_id:08x}, reset cause {reset_cause_name(msg.reset_cause)}'
        )
        if msg.protocol_version != p.PROTOCOL_VERSION:
            self.counters['version_mismatches'] += 1
            self._set_state(
                LinkState.VERSION_MISMATCH,
                'error',
                f'Teensy speaks protocol version {msg.protocol_version}, this bridge '
                f'{p.PROTOCOL_VERSION} ({fw}): nothing published, no command sent',
            )
        elif self.state is not LinkState.UP:
            self._set_state(LinkState.UP, 'info', f'link up: protocol {p.PROTOCOL_VERSION}, {fw}')
        if event in (p.SeqEvent.FIRST, p.SeqEvent.RESTART):
            self._pending_reply = True  # a new session: it waits for our HELLO

    def _on_arming(self, msg: p.ArmingState, now_ns: int) -> None:
        old = self.teensy_arming
        self.teensy_arming = msg
        if old is None or (old.state, old.reason) != (msg.state, msg.reason):
            self._next_heartbeat_ns = now_ns  # acknowledge the change at once
        if old is None or old.state != msg.state:
            try:
                reason = p.ArmReason(msg.reason).name.lower()
            except ValueError:
                reason = str(msg.reason)
            state = 'armed' if msg.state == p.ArmState.ARMED else 'disarmed'
            self._event('info', 'arming', f'Teensy {state} ({reason})', once=False)
            if (
                old is not None
                and old.state == p.ArmState.ARMED
                and msg.state != p.ArmState.ARMED
                and msg.reason != p.ArmReason.HOST_REQUEST
            ):
                # Disarmed by itself: no thrust until the shell asks afresh.
                self._arm_fresh = False
                self.counters['teensy_self_disarms'] += 1

    def _on_fault(self, msg: p.Fault, now_ns: int) -> None:
        old = 0 if self.teensy_fault is None else self.teensy_fault.flags
        self.teensy_fault = msg
        if msg.flags != old:
            self._next_heartbeat_ns = now_ns  # acknowledge the change at once
            names = [f.name or '' for f in p.FaultFlag if msg.flags & f] or ['none']
            self._event(
                'warning' if msg.flags else 'info',
                'fault',
                f'Teensy fault flags: {", ".join(n.lower() for n in names)}',
                once=False,
            )

    # ---- H2 ----
    def _on_sensor_status(self, msg: p.SensorStatus) -> None:
        old = self.teensy_sensors
        self.teensy_sensors = msg
        for name, h, was in zip(
            p.SENSOR_NAMES, msg.sensors, old.sensors if old else (None,) * 3, strict=True
        ):
            if was is not None and (was.state, was.cause) == (h.state, h.cause):
                continue
            state = p.SensorState(h.state).name.lower() if h.state <= 2 else str(h.state)
            cause = p.SensorCause(h.cause).name.lower() if h.cause <= 11 else str(h.cause)
            if was is None and h.state == p.SensorState.UP:
                continue  # nothing to say about a sensor that is fine from the start
            self._event(
                'info' if h.state == p.SensorState.UP else 'warning',
                'sensor',
                f'Teensy {name}: {state}' + ('' if h.cause == 0 else f' ({cause})'),
                once=False,
            )

    # ---- end H2 ----

    # ------------------------------------------------------------------ out
    def poll(self, now_ns: int) -> bytes:
        """Timers: the link timeout, HELLO while waiting (or in answer), heartbeats.

        :return: the bytes to write now (possibly none).
        """
        if self.state is LinkState.CLOSED:
            return b''
        out = b''
        if (
            self.state is LinkState.UP
            and self._last_valid_ns is not None
            and now_ns - self._last_valid_ns > self.params.link_timeout_s * NS_PER_S
        ):
            self.counters['link_timeouts'] += 1
            self._set_state(
                LinkState.DOWN,
                'error',
                f'no valid frame for {self.params.link_timeout_s} s: link down, nothing published',
            )
        # HELLO again while waiting, and while the version is wrong (a reflashed Teensy
        # answers with the right one).
        waiting = self.state in (LinkState.WAITING, LinkState.VERSION_MISMATCH)
        if self._pending_reply or (waiting and now_ns >= self._next_hello_ns):
            self._pending_reply = False
            out += self._hello(now_ns)
        if now_ns >= self._next_heartbeat_ns:
            self._next_heartbeat_ns = now_ns + int(self.params.heartbeat_period_s * NS_PER_S)
            out += self._send(p.Heartbeat((now_ns // NS_PER_US) & p.UINT32_MAX, *self._ack()))
        return out

    def _ack(self) -> tuple[int, int, int]:
        """``ack_flags, ack_arming_seq, ack_fault_seq`` of the next HELLO / HEARTBEAT."""
        flags = 0
        if self._ack_arming_seq is not None:
            flags |= p.AckFlag.ARMING
        if self._ack_fault_seq is not None:
            flags |= p.AckFlag.FAULT
        return int(flags), self._ack_arming_seq or 0, self._ack_fault_seq or 0

    def command(self, thrusts_n: tuple[float, ...], armed: bool, stamp_ns: int | None) -> bytes:
        """The MOTOR_COMMAND frame of checked thrusts, or nothing while not up.

        :param thrusts_n: motor_1 .. motor_4 (N), finite, already checked and clamped.
        :param armed: the supervisor's arming state (the firmware's latch handshake is
            done here: see the module docstring).
        :param stamp_ns: the command's stamp: sent back as the Teensy stamp it answers.
        """
        armed = bool(armed)
        if armed and not self._arm_requested:
            self._arm_fresh, self._arm_released = True, False  # a fresh request
        self._arm_requested = armed
        if self.state is not LinkState.UP:
            self.counters['commands_not_sent'] += 1
            return b''
        sample_us = 0
        if stamp_ns is not None and self.clock.estimate is not None:
            sample_us = self.clock.to_teensy_us(stamp_ns)
        t = tuple(float(v) for v in thrusts_n)
        thrusts = (t[0], t[1], t[2], t[3])
        zero = (0.0, 0.0, 0.0, 0.0)
        self.counters['commands_sent'] += 1
        teensy_armed = (
            self.teensy_arming is not None and self.teensy_arming.state == p.ArmState.ARMED
        )
        if not armed or teensy_armed:
            return self._send(p.MotorCommand(thrusts, armed, sample_us))
        out = b''
        if self._arm_fresh and not self._arm_released:
            # The latch's release: armed = 0 first (once per fresh request).
            self._arm_released = True
            self.counters['arming_handshakes'] += 1
            out += self._send(p.MotorCommand(zero, False, sample_us))
        # Armed = 1 at zero thrust until the Teensy reports armed (a request that is not
        # fresh stays refused by the latch: zero thrust either way).
        return out + self._send(p.MotorCommand(zero, True, sample_us))

    def _hello(self, now_ns: int) -> bytes:
        self._next_hello_ns = now_ns + int(self.params.hello_period_s * NS_PER_S)
        major, minor, patch = self.params.host_version
        out = self._send(
            p.Hello(p.PROTOCOL_VERSION, major, minor, patch, self.params.host_id, 0, *self._ack())
        )
        # H2: the handshake's configuration follows each HELLO (a Teensy that restarted
        # gets it again with the HELLO that answers its own).
        for extra in (self.params.thrust_curve, self.params.sensor_config):
            if extra is not None:
                out += self._send(extra)
        return out

    def send(self, message: p.Message) -> bytes:
        """Any message with the session's next sequence number (H2: bring-up frames)."""
        return self._send(message)

    def _send(self, message: p.Message) -> bytes:
        data = p.encode(message, self._tx_seq)
        self._tx_seq = (self._tx_seq + 1) % p.SEQ_MODULO
        return data

    # ------------------------------------------------------------------ reporting
    def _set_state(self, state: LinkState, level: str, message: str) -> None:
        if state is not self.state:
            self.state = state
            self._events.append(LinkEvent(level, f'state_{state.value}', message))

    def _event(self, level: str, kind: str, message: str, once: bool = True) -> None:
        if once and kind in self._logged:
            return
        self._logged.add(kind)
        suffix = ' (first of its kind; the rest are counted in /diagnostics)' if once else ''
        self._events.append(LinkEvent(level, kind, message + suffix))

    def pop_events(self) -> list[LinkEvent]:
        """The events since the last call (state changes, restarts, first errors)."""
        events, self._events = self._events, []
        return events

    @property
    def up(self) -> bool:
        """Whether samples are published and commands sent."""
        return self.state is LinkState.UP

    def count(self, name: str) -> int:
        """One counter of :meth:`stats` by name (link, decoder, sequence or clock).

        :raises KeyError: naming an unknown counter.
        """
        value = self.stats()[name]
        if not isinstance(value, int):
            raise KeyError(f'{name!r} is not a counter')
        return value

    def stats(self) -> dict[str, float | int | str | None]:
        """Every counter, the decoder's, the sequence's, the clock estimate and lag."""
        d = self.decoder.stats
        est = self.clock.estimate
        lags = sorted(self._lags_ns)
        out: dict[str, float | int | str | None] = {'state': self.state.value}
        out.update(self.counters)
        out.update(
            {
                'frames': d.frames,
                'bytes_in': d.bytes_in,
                'errors': d.errors(),
                'resyncs': d.resyncs,
                'bytes_discarded': d.bytes_discarded,
            }
        )
        out.update({k: getattr(d, k) for k in p.ERROR_KINDS})
        out.update(
            {
                'frames_lost': self.rx_seq.lost,
                'sequence_gaps': self.rx_seq.gaps,
                'clock_offset_s': None if est is None else est.offset_ns / NS_PER_S,
                'clock_drift_ppm': None if est is None else est.drift_ppm,
                'clock_resets': self.clock.resets,
                'stamps_slewed': sum(stream.slewed for stream in self._stamps.values()),
                'lag_median_ms': lags[len(lags) // 2] / 1e6 if lags else None,
                'teensy_armed': None
                if self.teensy_arming is None
                else bool(self.teensy_arming.state),
                'teensy_fault_flags': None
                if self.teensy_fault is None
                else self.teensy_fault.flags,
                'teensy_rx_crc_errors': None
                if self.teensy_fault is None
                else self.teensy_fault.rx_crc_errors,
                'teensy_rx_bad_frames': None
                if self.teensy_fault is None
                else self.teensy_fault.rx_bad_frames,
                'teensy_tx_dropped': None
                if self.teensy_fault is None
                else self.teensy_fault.tx_dropped,
                'teensy_firmware_id': None
                if self.teensy_hello is None
                else f'{self.teensy_hello.firmware_id:08x}',
                'teensy_reset_cause': None
                if self.teensy_hello is None
                else reset_cause_name(self.teensy_hello.reset_cause),
                'teensy_battery_v': None
                if self.teensy_battery is None
                else self.teensy_battery.voltage_v,
                'teensy_esc_power': None
                if self.teensy_battery is None
                else self.teensy_battery.esc_power_present,
            }
        )
        out.update(self._sensor_stats())  # H2
        return out

    # ---- H2 ----
    def _sensor_stats(self) -> dict[str, float | int | str | None]:
        """The Teensy's last SENSOR_STATUS as diagnostics values (None before one)."""
        st = self.teensy_sensors
        out: dict[str, float | int | str | None] = {}
        for i, name in enumerate(p.SENSOR_NAMES):
            value = None
            if st is not None:
                h = st.sensors[i]
                value = p.SensorState(h.state).name.lower() if h.state <= 2 else str(h.state)
                if h.cause:
                    cause = p.SensorCause(h.cause).name.lower() if h.cause <= 11 else h.cause
                    value += f' ({cause})'
            out[f'teensy_{name}'] = value
        out['teensy_i2c_khz'] = None if st is None else st.i2c_khz
        out['teensy_loop_max_us'] = None if st is None else st.loop_max_us
        out['teensy_loop_overruns'] = None if st is None else st.loop_overruns
        out['teensy_imu_fusion'] = None if st is None else p.FusionMode(st.fusion).name.lower()
        return out

    # ---- end H2 ----
