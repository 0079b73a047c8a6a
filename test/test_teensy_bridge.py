# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The bridge's pure core: the clock map and the link state machine (no I/O, no ROS).

The clock map is checked against a simulated Teensy clock with a known offset, drift and
a delay with a floor and a long tail; the link against a scripted Teensy built from the
protocol's own encoder: handshake, version mismatch, restart, timeout and recovery,
garbage, CRC errors and short frames, and that nothing is released while not up.
"""

import math
import random

import pytest

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.clock import MIN_STAMP_RATE, ClockMap, StampUnwrapper, StreamStamps
from quadfloat_ros.bridge.link import Link, LinkParams, LinkState, range_value

S = 1_000_000_000
MS = 1_000_000


# ----------------------------------------------------------------------------- clock
def test_unwrap_counts_through_the_wrap_and_keeps_small_steps_back():
    u = StampUnwrapper()
    assert u.unwrap(2**32 - 10) == 2**32 - 10
    assert u.unwrap(5) == 2**32 + 5
    assert u.unwrap(2**32 - 3) == 2**32 - 3  # a late one from before the wrap
    assert u.unwrap(20) == 2**32 + 20


@pytest.mark.parametrize('drift_ppm', [-100.0, 0.0, 35.0, 100.0])
def test_clock_map_recovers_sample_times_of_a_drifting_clock(drift_ppm):
    """Offset 1.7e18 ns (a wall clock), the Teensy's stamps near the u32 wrap, delay 0.4
    ms + exponential jitter (mean 1 ms) and 2 % of samples 20 ms late: from 8 s on (the
    drift is fitted from 5 s of minima) every mapped stamp is within 0.2 ms of true
    sample time + 0.4 ms, and before within 0.6 ms."""
    rng = random.Random(7)
    clock = ClockMap(window_s=20.0, bin_s=0.5)
    offset_ns = 1_700_000_000_123_456_789
    floor_ns = 400_000
    start_us = 2**32 - 30_000_000  # wraps after 30 s
    worst_after_8s = worst_before = 0.0
    for i in range(6000):  # 60 s at 100 Hz
        true_ns = offset_ns + i * 10 * MS
        teensy_us = int(start_us + (i * 10_000) / (1 + drift_ppm * 1e-6)) % 2**32
        delay = floor_ns + int(rng.expovariate(1 / 1e6))
        if rng.random() < 0.02:
            delay += 20 * MS
        t_us = clock.observe(teensy_us, true_ns + delay)
        err = abs(clock.to_host_ns(t_us) - (true_ns + floor_ns))
        if i >= 800:
            worst_after_8s = max(worst_after_8s, err)
        elif i >= 100:
            worst_before = max(worst_before, err)
    assert worst_after_8s < 0.2 * MS, worst_after_8s
    assert worst_before < 0.6 * MS, worst_before
    est = clock.estimate
    assert est is not None
    # The Teensy clock slow by d ppm: host time per Teensy µs is 1 + d ppm.
    assert est.drift_ppm == pytest.approx(drift_ppm, abs=3.0)


def test_clock_map_inverse_and_reset():
    clock = ClockMap()
    with pytest.raises(RuntimeError, match='no clock estimate'):
        clock.to_host_ns(0)
    t = clock.observe(1000, 5 * S)
    assert clock.to_host_ns(t) == 5 * S
    assert clock.to_teensy_us(5 * S) == 1000
    clock.reset()
    assert clock.estimate is None and clock.resets == 1


def test_mapped_stamp_is_never_after_the_newest_arrival():
    clock = ClockMap()
    clock.observe(0, 10 * S)
    t = clock.observe(1_000_000, 10 * S + 100)  # arrived "early": jitter on the first one
    assert clock.to_host_ns(t) <= 10 * S + 100


def test_stamps_stay_in_order_when_the_map_moves_back():
    """The clock map lowers its offset by 40 ms at once (a lower minimum after a first
    estimate from delayed samples): mapped alone, the next sample would be stamped 30 ms
    before the previous one.  Kept in order, each stamp advances by half its spacing
    until the slew has worked the error off, then follows the map again."""
    stream = StreamStamps()
    spacing = 10_000_000
    published, mapped = [], []
    for k in range(40):
        offset = 5 * S + (40_000_000 if k < 10 else 0)
        mapped.append(offset + k * spacing)
        published.append(stream.stamp(k * 10_000, mapped[-1], 6 * S + k * spacing))
    assert mapped[10] < published[9]  # the map alone steps back
    steps = [b - a for a, b in zip(published, published[1:])]  # noqa: RUF007
    assert min(steps) == spacing * MIN_STAMP_RATE
    # 30 ms behind plus the first half step: 35 ms, 5 ms a sample: 7 stamps moved.
    assert stream.slewed == 7 and published[17:] == mapped[17:]


def test_a_backlog_read_in_one_chunk_keeps_its_spacing():
    """Ten IMU samples 10 ms apart read in one chunk (queued while the host was busy):
    stamped with the offset of the least-delayed one, 10 ms apart, none after the read,
    not all at the chunk's arrival."""
    link, teensy = up_link()
    read_ns = 50 * S
    chunk = b''.join(teensy.imu(1_000_000 + k * 10_000) for k in range(10))
    out = link.receive(chunk, read_ns)
    stamps = [o.stamp_ns for o in out]
    assert len(stamps) == 10 and stamps[-1] == read_ns
    assert [b - a for a, b in zip(stamps, stamps[1:])] == [10_000_000] * 9  # noqa: RUF007


def test_stamps_of_a_burst_beyond_its_arrival_stay_in_order():
    stream = StreamStamps()
    a = stream.stamp(0, 10 * S, 10 * S)
    b = stream.stamp(1000, 10 * S - 5, 10 * S)  # the map moved back, read in one chunk
    assert a < b <= 10 * S + 1


# ----------------------------------------------------------------------------- link
class FakeTeensy:
    """A Teensy session as frames from the protocol encoder, with its own sequence."""

    def __init__(self, version: int = p.PROTOCOL_VERSION) -> None:
        self.seq = 0
        self.version = version

    def frame(self, msg: p.Message) -> bytes:
        data = p.encode(msg, self.seq)
        self.seq += 1
        return data

    def hello(self) -> bytes:
        return self.frame(p.Hello(self.version, 1, 0, 0, 0xABCD))

    def imu(self, stamp_us: int) -> bytes:
        return self.frame(p.ImuSample(stamp_us, (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0, 0, 9.81)))

    def lidar(self, stamp_us: int, status: int = 0) -> bytes:
        return self.frame(p.LidarRanges(stamp_us, 0.5, status, 0.7, 0))


def up_link() -> tuple[Link, FakeTeensy]:
    link = Link(LinkParams(link_timeout_s=0.3))
    hello = link.open(0)
    assert p.decode(hello).message == p.Hello(p.PROTOCOL_VERSION, 0, 1, 0, 0)  # no ack yet
    teensy = FakeTeensy()
    assert link.receive(teensy.imu(0), 1 * MS) == []  # before its HELLO: not published
    link.receive(teensy.hello(), 2 * MS)
    assert link.state is LinkState.UP
    return link, teensy


def test_handshake_then_samples_with_sample_times():
    link, teensy = up_link()
    out = link.receive(teensy.imu(10_000) + teensy.lidar(10_000), 12 * MS)
    assert [type(o).__name__ for o in out] == ['ImuOut', 'LidarOut']
    assert out[0].stamp_ns == 12 * MS  # the first sample defines the offset
    out = link.receive(teensy.imu(20_000), 25 * MS)  # 3 ms late: stamped at the sample time
    assert out[0].stamp_ns == 22 * MS
    assert link.count('unpublished_not_up') == 1
    link.receive(teensy.frame(p.ArmingState(20_000, p.ArmState.ARMED, 1)), 26 * MS)
    cmd = p.decode(link.command((1.0, 2.0, 3.0, 4.0), True, 22 * MS)).message
    assert cmd == p.MotorCommand((1.0, 2.0, 3.0, 4.0), True, 20_000)


def test_battery_frames_are_released_with_their_sample_times_only_while_up():
    """BATTERY (0x14) is published as the samples are: stamped through the clock map
    (not its arrival), counted, and not while the link waits for the HELLO."""
    link = Link(LinkParams(link_timeout_s=0.3))
    link.open(0)
    teensy = FakeTeensy()
    battery = p.Battery(5_000, 15.2, p.BatteryFlag.ESC_POWER_PRESENT)
    assert link.receive(teensy.frame(battery), 1 * MS) == []  # before the HELLO
    link.receive(teensy.hello(), 2 * MS)
    link.receive(teensy.imu(10_000), 12 * MS)  # the offset: 2 ms
    (out,) = link.receive(teensy.frame(p.Battery(20_000, 15.1, 1)), 30 * MS)
    assert type(out).__name__ == 'BatteryOut' and out.stamp_ns == 22 * MS
    assert out.battery.voltage_v == 15.1 and out.battery.esc_power_present
    assert link.count('battery_published') == 1 and link.teensy_battery == out.battery


def frames(data: bytes) -> list[p.Message]:
    return [f.message for f in p.FrameDecoder().feed(data) if isinstance(f, p.Frame)]


ZERO = (0.0, 0.0, 0.0, 0.0)


def test_a_fresh_arming_request_releases_the_latch_then_arms_at_zero_thrust():
    """Protocol 2's arming: for a fresh request ``armed = 0`` once, then ``armed = 1`` at
    zero thrust until the Teensy reports armed, then the thrusts."""
    link, teensy = up_link()
    first = frames(link.command((1.0,) * 4, True, None))
    assert first == [p.MotorCommand(ZERO, False), p.MotorCommand(ZERO, True)]
    assert frames(link.command((1.0,) * 4, True, None)) == [p.MotorCommand(ZERO, True)]
    link.receive(teensy.frame(p.ArmingState(1, p.ArmState.ARMED, 1)), 5 * MS)
    assert frames(link.command((1.0,) * 4, True, None)) == [p.MotorCommand((1.0,) * 4, True)]
    assert link.count('arming_handshakes') == 1


def test_after_the_teensy_disarmed_by_itself_the_host_does_not_re_arm_it():
    link, teensy = up_link()
    link.command(ZERO, True, None)
    link.receive(teensy.frame(p.ArmingState(1, p.ArmState.ARMED, 1)), 5 * MS)
    # The Teensy's command watchdog tripped: disarmed, latched.
    link.receive(teensy.frame(p.ArmingState(2, p.ArmState.DISARMED, 2)), 6 * MS)
    assert link.count('teensy_self_disarms') == 1
    for _ in range(5):  # still asked for thrust: zero thrust, no release of the latch
        assert frames(link.command((1.0,) * 4, True, None)) == [p.MotorCommand(ZERO, True)]
    link.command(ZERO, False, None)  # the request afresh
    assert frames(link.command((1.0,) * 4, True, None))[0] == p.MotorCommand(ZERO, False)
    # And after a Teensy restart (it boots latched) the same.
    link.receive(teensy.frame(p.ArmingState(3, p.ArmState.ARMED, 1)), 7 * MS)
    restarted = FakeTeensy()
    link.receive(restarted.hello(), 8 * MS)
    assert frames(link.command((1.0,) * 4, True, None)) == [p.MotorCommand(ZERO, True)]


def test_heartbeats_acknowledge_the_last_arming_state_and_fault_at_once():
    link, teensy = up_link()
    hb = [m for m in frames(link.poll(3 * MS)) if isinstance(m, p.Heartbeat)]
    assert hb and hb[0].ack_flags == 0  # nothing to acknowledge yet
    teensy.frame(p.Heartbeat(0))  # seq 2 (not received: a gap, no matter)
    seq_arming = teensy.seq
    link.receive(teensy.frame(p.ArmingState(1, p.ArmState.DISARMED, 0)), 4 * MS)
    seq_fault = teensy.seq
    link.receive(teensy.frame(p.Fault(1, p.FaultFlag.ARM_LATCHED)), 4 * MS)
    # A changed report is acknowledged by the next poll, not 100 ms later.
    hb = [m for m in frames(link.poll(5 * MS)) if isinstance(m, p.Heartbeat)]
    assert hb == [p.Heartbeat(5000, p.AckFlag.ARMING | p.AckFlag.FAULT, seq_arming, seq_fault)]
    assert frames(link.poll(6 * MS)) == []  # unchanged: at the heartbeat period again
    link.receive(teensy.frame(p.Battery(2, 15.9, p.BatteryFlag.ESC_POWER_PRESENT)), 7 * MS)
    stats = link.stats()
    assert stats['teensy_battery_v'] == 15.9 and stats['teensy_esc_power'] is True
    assert stats['teensy_firmware_id'] == '0000abcd' and stats['teensy_reset_cause'] == 'unknown'


def test_host_answers_a_new_session_hello_once():
    link = Link()
    link.open(0)
    teensy = FakeTeensy()
    link.receive(teensy.hello(), 1 * MS)
    replies = [p.decode(b'\x00' + f) for f in link.poll(2 * MS).split(b'\x00') if f]
    assert any(isinstance(f.message, p.Hello) for f in replies)
    link.receive(teensy.hello(), 3 * MS)  # the Teensy's answer: in order, not a session
    replies = [p.decode(b'\x00' + f) for f in link.poll(4 * MS).split(b'\x00') if f]
    assert not any(isinstance(f.message, p.Hello) for f in replies)


def test_version_mismatch_publishes_nothing_and_sends_no_command():
    link = Link()
    link.open(0)
    teensy = FakeTeensy(version=3)
    link.receive(teensy.hello(), 1 * MS)
    assert link.state is LinkState.VERSION_MISMATCH
    assert link.receive(teensy.imu(1000), 2 * MS) == []
    assert link.command((1.0,) * 4, True, 2 * MS) == b''
    events = link.pop_events()
    assert any('protocol version 3' in e.message for e in events)
    assert link.count('version_mismatches') == 1


def test_teensy_restart_resets_the_clock_and_is_counted():
    link, teensy = up_link()
    link.receive(teensy.imu(5_000_000), 10 * S)
    rebooted = FakeTeensy()
    link.receive(rebooted.hello(), 11 * S)
    out = link.receive(rebooted.imu(1000), 11 * S + 2 * MS)
    assert link.count('teensy_restarts') == 1
    assert link.count('clock_resets') >= 2
    assert out[0].stamp_ns == 11 * S + 2 * MS  # mapped from the new session, not the old
    # A restart whose HELLO was lost: the sequence goes back; wait for the HELLO.
    back = FakeTeensy()
    back.seq = 0
    assert link.receive(back.imu(10), 12 * S) == []
    assert link.state is LinkState.WAITING
    assert link.count('teensy_restarts') == 2


def test_timeout_takes_the_link_down_and_frames_bring_it_back():
    link, teensy = up_link()
    link.receive(teensy.imu(0), 10 * MS)
    link.poll(200 * MS)
    assert link.state is LinkState.UP
    link.poll(400 * MS)
    assert link.state is LinkState.DOWN
    assert link.command((1.0,) * 4, True, None) == b''
    out = link.receive(teensy.imu(400_000), 401 * MS)  # fresh: published at its time
    assert link.state is LinkState.UP and out[0].stamp_ns == 401 * MS
    counts = [link.count(k) for k in ('link_timeouts', 'recoveries', 'commands_not_sent')]
    assert counts == [1, 1, 1]


def test_garbage_crc_and_short_frames_are_counted_and_logged_once():
    link, teensy = up_link()
    good = teensy.imu(1000)
    bad_crc = bytearray(teensy.imu(2000))
    bad_crc[10] ^= 0x01
    stream = b'\x00\x13\x37garbage\x00' + bytes(bad_crc) + b'\x00\x02\x05\x00' + good
    out = link.receive(stream + bytes(bad_crc), 5 * MS)
    assert len(out) == 1  # only the good frame
    assert link.count('crc_errors') == 2 and link.count('short_frames') == 1
    assert link.count('errors') >= 4
    kinds = [e.kind for e in link.pop_events()]
    assert kinds.count('crc_errors') == 1  # logged once, counted twice


def test_close_publishes_nothing_until_reopened_and_hello():
    link, teensy = up_link()
    link.close(1 * S)
    assert link.state is LinkState.CLOSED and link.poll(2 * S) == b''
    link.open(3 * S)
    assert link.receive(teensy.imu(10), 3 * S) == []
    link.receive(teensy.hello(), 3 * S + MS)
    assert link.up and link.receive(teensy.imu(20), 3 * S + 2 * MS)


def test_range_status_mapping():
    assert range_value(0, 0.5) == 0.5
    assert range_value(4, 0.0) == math.inf
    assert range_value(3, 0.0) == -math.inf
    for status in (1, 2, 5, 255):
        assert range_value(status, 0.5) is None


# ----------------------------------------------------------------------------- BNO055
def test_calibration_byte_round_trips_and_a_non_byte_is_refused():
    from quadfloat_ros.bridge.bno055 import Calibration

    assert Calibration.from_byte(0b11_10_01_00) == Calibration(3, 2, 1, 0)
    assert all(Calibration.from_byte(b).to_byte() == b for b in range(256))
    assert Calibration.from_byte(0xFF).text() == 'sys 3, gyro 3, accel 3, mag 3'
    for bad in (-1, 256, 1.0, True):
        with pytest.raises(ValueError, match='must be a byte'):
            Calibration.from_byte(bad)


def test_bno055_covariances_are_the_data_sheets_and_worse_uncalibrated():
    """Known answers from the data sheet's figures (bridge/bno055.py): gyro 0.014
    dps/sqrt(Hz) over 32 Hz plus the 1/16 dps LSB; accelerometer 150 ug/sqrt(Hz) over
    62.5 Hz plus the 0.01 m/s^2 LSB; roll and pitch the accelerometer's noise over g;
    uncalibrated: + (1 dps)^2, + (80 mg)^2 and + (0.08 rad)^2, yaw unknown (pi^2 / 3)."""
    from quadfloat_ros.bridge.bno055 import Calibration, imu_covariances

    g = 9.80665
    gyro = math.radians(0.014) ** 2 * 32.0 + math.radians(1 / 16) ** 2 / 12
    accel_noise = (150e-6 * g) ** 2 * 62.5
    cal = imu_covariances(Calibration(3, 3, 3, 3))
    assert cal.angular_velocity_rad2_s2 == pytest.approx((gyro,) * 3, rel=1e-12)
    assert cal.angular_velocity_rad2_s2[0] == pytest.approx(2.0097e-6, rel=1e-4)
    assert cal.linear_acceleration_m2_s4 == pytest.approx((accel_noise + 1e-4 / 12,) * 3)
    assert cal.orientation_rad2 == pytest.approx((accel_noise / g**2,) * 3)
    assert cal.orientation_rad2[0] == pytest.approx(1.406e-6, rel=1e-3)
    raw = imu_covariances(Calibration(0, 0, 0, 0))
    assert raw.angular_velocity_rad2_s2[0] == pytest.approx(gyro + math.radians(1.0) ** 2)
    assert raw.linear_acceleration_m2_s4[0] == pytest.approx(
        accel_noise + 1e-4 / 12 + (0.08 * g) ** 2
    )
    assert raw.orientation_rad2 == pytest.approx(
        (accel_noise / g**2 + 0.0064, accel_noise / g**2 + 0.0064, math.pi**2 / 3)
    )
    # Each sensor's level acts on its own terms only; IMU-only fusion (mag 0): yaw unknown.
    imu_only = imu_covariances(Calibration(3, 3, 3, 0))
    assert imu_only.orientation_rad2[:2] == cal.orientation_rad2[:2]
    assert imu_only.orientation_rad2[2] == pytest.approx(math.pi**2 / 3)
    assert imu_covariances(Calibration(3, 1, 3, 3)).linear_acceleration_m2_s4 == (
        cal.linear_acceleration_m2_s4
    )


# ----------------------------------------------------------------------------- graph
def test_graph_with_a_bridge_has_no_plant_and_runs_on_the_wall_clock():
    from quadfloat_ros.graph.description import GraphOptions, describe_graph
    from quadfloat_ros.params import ConfigError

    graph = describe_graph(GraphOptions(mode='realtime', bridge='/dev/ttyACM0'))
    names = [n.name for n in graph.nodes]
    assert 'plant' not in names and names[-1] == 'teensy_bridge'
    assert graph.node('teensy_bridge').overrides['teensy.port'] == '/dev/ttyACM0'
    assert graph.node('scenario').overrides['wall_clock'] is True
    assert all(n.overrides['use_sim_time'] is False for n in graph.nodes)
    # The host never arms a real vehicle by itself (the file's auto-arm is for the sim).
    assert graph.node('mixer').overrides['supervisor.auto_arm'] is False
    assert 'supervisor.auto_arm' not in describe_graph(GraphOptions()).node('mixer').overrides
    with pytest.raises(ConfigError, match='real time, not in lockstep'):
        describe_graph(GraphOptions(mode='lockstep', bridge='/dev/ttyACM0'))


# ----------------------------------------------------------------------------- battery
def test_battery_reading_is_a_battery_state_that_says_what_is_not_measured():
    from sensor_msgs.msg import BatteryState

    from quadfloat_ros.bridge import battery as b

    assert (b.POWER_SUPPLY_STATUS_UNKNOWN, b.POWER_SUPPLY_STATUS_DISCHARGING) == (
        BatteryState.POWER_SUPPLY_STATUS_UNKNOWN,
        BatteryState.POWER_SUPPLY_STATUS_DISCHARGING,
    )
    assert b.POWER_SUPPLY_HEALTH_UNKNOWN == BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN
    assert b.POWER_SUPPLY_TECHNOLOGY_LIPO == BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO
    r = b.battery_reading(14.812, True, 4)
    assert r.voltage_v == 14.812 and r.present
    assert len(r.cell_voltage_v) == 4 and all(math.isnan(v) for v in r.cell_voltage_v)
    assert r.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    off = b.battery_reading(0.2, False, 4)
    assert not off.present and off.power_supply_status == 0
    for bad in ({'cells': 0}, {'voltage_v': float('nan')}):
        args = {'voltage_v': 14.8, 'esc_power_present': True, 'cells': 4, **bad}
        with pytest.raises(ValueError, match='must be'):
            b.battery_reading(**args)
