# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Teensy wire protocol: known answers, framing edge cases, and Python == C++.

``docs/teensy_protocol.md`` specifies the frames; ``quadfloat_ros/bridge/protocol.py`` is
the host side and ``firmware/teensy/protocol/`` the firmware side.  The C++ is compiled
with g++ into the test's tmp dir and driven through ``firmware/teensy/host/
protocol_roundtrip.cpp`` (one command a line on stdin): frames encoded by either side
decode to the same fields on the other, byte-identically re-encoded, and one byte
stream with garbage, truncations and corruptions gives both decoders the same frames,
errors and counters.
"""

from dataclasses import asdict
import math
from pathlib import Path
import random
import shutil
import struct
import subprocess
from typing import Any

import pytest

from quadfloat_ros.bridge import protocol as p

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE = ROOT / 'firmware' / 'teensy'

IMU = p.ImuSample(
    stamp_us=123456,
    quaternion_wxyz=(1.0, 0.0, 0.0, 0.0),
    gyro_rad_s=(0.1, -0.2, 0.3),
    accel_mps2=(0.0, 0.0, 9.81),
    calibration=0xFF,
)
# The IMU frame above, seq 7, worked out by hand from the tables of the document.
IMU_RAW = bytes(
    [
        0x10,
        0x07,
        0x00,  # type IMU, seq 7
        0x40,
        0xE2,
        0x01,
        0x00,  # stamp 123456 us
        0x00,
        0x40,
        0x00,
        0x00,
        0x00,
        0x00,
        0x00,
        0x00,  # q = (16384, 0, 0, 0) / 2^14
        0x5C,
        0x00,
        0x49,
        0xFF,
        0x13,
        0x01,  # gyro 92, -183, 275 (0.1, -0.2, 0.3 rad/s * 16 dps)
        0x00,
        0x00,
        0x00,
        0x00,
        0xD5,
        0x03,  # accel 0, 0, 981 (9.81 m/s^2 * 100)
        0xFF,  # CALIB_STAT: all 3
    ]
)
IMU_CRC = 0x28E5
IMU_WIRE = bytes.fromhex('000310070440e2010102400101010101025c0549ff130101010106d503ffe52800')

SAMPLES: list[p.Message] = [
    p.Hello(
        protocol_version=2,
        firmware_major=0,
        firmware_minor=3,
        firmware_patch=12,
        firmware_id=0xDEADBEEF,
        reset_cause=p.ResetCause.WATCHDOG,
    ),
    p.Heartbeat(stamp_us=0xFFFFFFFF),
    IMU,
    p.ImuSample(
        stamp_us=0,
        quaternion_wxyz=(0.7071067811865476, 0.0, -0.7071067811865476, 0.0),
        gyro_rad_s=(-40.0, 40.0, 1e-9),
        accel_mps2=(-400.0, 400.0, -9.80665),
        calibration=0b00111111,
    ),
    p.LidarRanges(
        stamp_us=4_000_000_000,
        front_m=0.25,
        front_status=p.RangeStatus.VALID,
        left_m=8.19,
        left_status=p.RangeStatus.PHASE_FAIL,
    ),
    p.LidarRanges(
        stamp_us=1,
        front_m=-1.0,
        front_status=p.RangeStatus.NO_UPDATE,
        left_m=1e6,
        left_status=p.RangeStatus.SIGMA_FAIL,
    ),
    p.MotorCommand(thrusts_n=(2.04, 0.0, 8.0, 2.0395), armed=True, sample_stamp_us=123456),
    p.MotorCommand(thrusts_n=(-1.0, 70.0, 0.0005, 0.0), armed=False),
    p.ArmingState(stamp_us=42, state=p.ArmState.ARMED, reason=p.ArmReason.HOST_REQUEST),
    p.Fault(
        stamp_us=99,
        flags=p.FaultFlag.COMMAND_TIMEOUT | p.FaultFlag.TOF_LEFT_FAIL,
        rx_crc_errors=3,
        rx_bad_frames=70000,
        tx_dropped=12,
    ),
    p.Battery(stamp_us=1_000_000, voltage_v=14.8, flags=p.BatteryFlag.ESC_POWER_PRESENT),
    p.Battery(stamp_us=0, voltage_v=-1.0, flags=0),
    p.Battery(stamp_us=7, voltage_v=70.0, flags=0),
    p.Hello(ack_flags=p.AckFlag.ARMING | p.AckFlag.FAULT, ack_arming_seq=65535, ack_fault_seq=7),
    p.Heartbeat(stamp_us=5, ack_flags=p.AckFlag.FAULT, ack_arming_seq=0, ack_fault_seq=513),
    # ---- H2: sensor health, thrust curve, bring-up ----
    p.SensorStatus(
        stamp_us=77,
        sensors=(
            p.SensorHealth(p.SensorState.UP, p.SensorCause.NONE, 0, 1),
            p.SensorHealth(p.SensorState.DOWN, p.SensorCause.STUCK_DATA, 70000, 3),
            p.SensorHealth(p.SensorState.STARTING, p.SensorCause.I2C_ADDRESS_NACK, 5, 65535),
        ),
        i2c_khz=400,
        loop_max_us=25819,
        loop_overruns=2,
        fusion=p.FusionMode.IMUPLUS,
        calibration=p.CalibrationStore.SAVED,
    ),
    p.BringupStatus(123, p.BringupMode.MOTOR_TEST, 2, 1150, 1900, p.BringupResult.RUNNING),
    p.ThrustCurve(
        thrust_n=tuple(8.0 * (i / 10) ** 2 for i in range(11)),
        pulse_us=tuple(1000 + 100 * i for i in range(11)),
        curve_id=0xC0FFEE,
    ),
    p.SensorConfig(p.FusionMode.IMUPLUS),
    p.MotorTest(3, True, 1500, 2000, 2000, p.BRINGUP_CONFIRM),
    p.EscCalibration(1, p.BRINGUP_CONFIRM),
]


def quantised(msg: p.Message) -> Any:
    """What ``msg`` reads as after the wire (the host's own quantisation); typed Any: the
    tests read the fields of the type they sent."""
    return type(msg).from_fields(struct.unpack(msg.FORMAT, p.encode_payload(msg)))


# --- known answers -----------------------------------------------------------------------


def test_crc16_ccitt_false_check_value():
    assert p.crc16_ccitt_false(b'123456789') == 0x29B1
    assert p.crc16_ccitt_false(b'') == 0xFFFF


COBS_VECTORS = [  # Cheshire and Baker's examples (as on Wikipedia's COBS page)
    (b'\x00', b'\x01\x01'),
    (b'\x00\x00', b'\x01\x01\x01'),
    (b'\x00\x11\x00', b'\x01\x02\x11\x01'),
    (b'\x11\x22\x00\x33', b'\x03\x11\x22\x02\x33'),
    (b'\x11\x22\x33\x44', b'\x05\x11\x22\x33\x44'),
    (b'\x11\x00\x00\x00', b'\x02\x11\x01\x01\x01'),
    (bytes(range(1, 255)), b'\xff' + bytes(range(1, 255))),
    (bytes(range(255)), b'\x01\xff' + bytes(range(1, 255))),
    (bytes(range(1, 256)), b'\xff' + bytes(range(1, 255)) + b'\x02\xff'),
]


@pytest.mark.parametrize('data, encoded', COBS_VECTORS)
def test_cobs_known_vectors(data, encoded):
    assert p.cobs_encode(data) == encoded
    assert p.cobs_decode(encoded) == data


def test_hand_computed_imu_frame():
    assert p.crc16_ccitt_false(IMU_RAW) == IMU_CRC
    assert p.encode_raw(p.MsgType.IMU, 7, p.encode_payload(IMU)) == IMU_RAW + struct.pack(
        '<H', IMU_CRC
    )
    assert p.encode(IMU, 7) == IMU_WIRE
    frame = p.decode(IMU_WIRE)
    assert frame.seq == 7 and frame.type == 0x10
    m = frame.message
    assert isinstance(m, p.ImuSample)
    assert m.stamp_us == 123456 and m.calibration == 0xFF
    assert m.quaternion_wxyz == (1.0, 0.0, 0.0, 0.0)
    assert m.gyro_rad_s == tuple(v / 16.0 / p.RAD_TO_DEG for v in (92, -183, 275))
    assert m.accel_mps2 == (0.0, 0.0, 9.81)


def test_payload_sizes_are_the_documented_ones():
    assert p.PAYLOAD_SIZES == {
        0x01: 14,
        0x02: 9,
        0x10: 25,
        0x11: 10,
        0x12: 6,
        0x13: 14,
        0x14: 7,
        0x20: 13,
        # H2
        0x15: 30,
        0x16: 11,
        0x21: 48,
        0x22: 1,
        0x23: 12,
        0x24: 5,
    }
    assert p.MAX_ENCODED_FRAME == 70
    # THRUST_CURVE (H2): 48 payload bytes, 56 on the wire.
    assert max(len(p.encode(m, 0)) for m in SAMPLES) == 2 + 1 + 3 + 48 + 2


def test_battery_payload_is_stamp_millivolts_and_flags():
    """BATTERY (0x14): stamp_us u32, voltage_mv u16, flags u8 (bit 0: ESC power present),
    little-endian: 14.8 V at 1 s with the ESCs powered."""
    msg = p.Battery(stamp_us=1_000_000, voltage_v=14.8, flags=p.BatteryFlag.ESC_POWER_PRESENT)
    assert p.encode_payload(msg) == bytes.fromhex('40420f00d03901')
    back = p.decode(p.encode(msg, 3)).message
    assert isinstance(back, p.Battery) and back.esc_power_present and back.voltage_v == 14.8


def test_host_acknowledgement_fields_of_hello_and_heartbeat():
    """Version 2: HELLO carries the reset cause and, like HEARTBEAT, the host's
    acknowledgement (flags u8, seq of the last ARMING_STATE u16, of the last FAULT u16)."""
    hb = p.Heartbeat(7, p.AckFlag.ARMING | p.AckFlag.FAULT, 0x1234, 0xBEEF)
    assert p.encode_payload(hb) == bytes.fromhex('07000000033412efbe')
    hello = p.Hello(2, 0, 1, 0, 0xCAFEF00D, p.ResetCause.FAULT, p.AckFlag.FAULT, 0, 9)
    assert p.encode_payload(hello) == bytes.fromhex('020001000df0feca070200000900')


# --- round trips, scaling, saturation ----------------------------------------------------


@pytest.mark.parametrize('msg', SAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip_every_type(msg):
    wire = p.encode(msg, 513)
    frame = p.decode(wire)
    assert frame.seq == 513
    assert frame.message == quantised(msg)
    assert p.encode(frame.message, 513) == wire  # decoded values re-encode exactly
    assert wire[0] == 0 and wire[-1] == 0 and 0 not in wire[1:-1]


def test_quantisation_error_is_half_an_lsb():
    msg = SAMPLES[3]
    assert isinstance(msg, p.ImuSample)
    back = quantised(msg)
    for sent, got in zip(msg.quaternion_wxyz, back.quaternion_wxyz):
        assert abs(sent - got) <= 0.5 / p.QUAT_LSB
    assert abs(back.accel_mps2[2] - -9.80665) <= 0.005
    assert back.gyro_rad_s[2] == 0.0


def test_saturation_at_the_field_limits():
    back = quantised(SAMPLES[3])
    fields = back.to_fields()
    assert fields[5:7] == (-32768, 32767)  # gyro +-40 rad/s > 2048 dps
    assert fields[8:10] == (-32768, 32767)  # accel +-400 m/s^2 > 327.67
    assert back.gyro_rad_s[1] == 32767 / 16.0 / p.RAD_TO_DEG
    q = p.ImuSample(0, (2.0, -2.0, 1.99996, -2.00001), (0, 0, 0), (0, 0, 0)).to_fields()
    assert q[1:5] == (32767, -32768, 32767, -32768)
    lidar = quantised(SAMPLES[5])
    assert (lidar.front_m, lidar.left_m) == (0.0, 65.535)  # negative -> 0, beyond -> 65535 mm
    motor = quantised(SAMPLES[7])
    assert motor.thrusts_n == (0.0, 65.535, 0.001, 0.0)  # 0.5 mN rounds away from zero
    assert quantised(SAMPLES[9]).rx_bad_frames == 0xFFFF


@pytest.mark.parametrize(
    'value, lsb, expected',
    [
        (0.5, 1.0, 1),
        (-0.5, 1.0, -1),
        (1.5, 1.0, 2),
        (2.5, 1.0, 3),
        (-2.5, 1.0, -3),
        (0.49999999999999994, 1.0, 0),
        (-0.49999999999999994, 1.0, 0),
        (32766.5, 1.0, 32767),
        (-32767.5, 1.0, -32768),
        (1e300, 1.0, 32767),
        (-1e300, 1.0, -32768),
    ],
)
def test_rounding_half_away_from_zero(value, lsb, expected):
    assert p.quantise(value, lsb, -32768, 32767) == expected


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_refused(bad):
    with pytest.raises(ValueError):
        p.encode(p.MotorCommand((1.0, bad, 1.0, 1.0), armed=True), 0)
    with pytest.raises(ValueError):
        p.encode(p.ImuSample(0, (1.0, 0.0, 0.0, 0.0), (0.0, bad, 0.0), (0.0, 0.0, 0.0)), 0)
    with pytest.raises(ValueError):
        p.encode(p.LidarRanges(0, bad, 0, 1.0, 0), 0)


def test_stamp_and_sequence_wrap():
    late = p.decode(p.encode(p.Heartbeat(stamp_us=2**32 + 5), 65536 + 9))
    assert isinstance(late.message, p.Heartbeat)
    assert late.message.stamp_us == 5 and late.seq == 9
    last = p.decode(p.encode(p.Heartbeat(stamp_us=2**32 - 1), 65535)).message
    assert isinstance(last, p.Heartbeat) and last.stamp_us == 2**32 - 1
    tracker = p.SequenceTracker()
    events = [tracker.observe(s) for s in (65534, 65535, 0, 1)]
    assert events == [p.SeqEvent.FIRST] + [p.SeqEvent.IN_ORDER] * 3
    assert tracker.lost == 0


def test_sequence_gaps_and_restarts():
    t = p.SequenceTracker()
    assert t.observe(0, is_hello=True) is p.SeqEvent.FIRST
    assert t.observe(1) is p.SeqEvent.IN_ORDER
    assert t.observe(5) is p.SeqEvent.GAP and t.last_lost == 3
    assert t.observe(6, is_hello=True) is p.SeqEvent.IN_ORDER  # a repeated HELLO in order
    assert t.observe(0, is_hello=True) is p.SeqEvent.RESTART  # Teensy reset, HELLO seen
    assert t.observe(1) is p.SeqEvent.IN_ORDER
    for s in range(2, 1000):
        t.observe(s)
    assert t.observe(3) is p.SeqEvent.RESTART  # reset whose HELLO was lost
    assert (t.gaps, t.lost, t.restarts) == (1, 3, 2)
    # ... unless the old session had gone more than half the sequence space: then the
    # new seq looks ahead, a gap; the HELLO the Teensy repeats until answered re-bases it
    for s in range(4, 40000):
        t.observe(s)
    assert t.observe(3) is p.SeqEvent.GAP
    assert t.observe(0, is_hello=True) is p.SeqEvent.RESTART


def test_bad_arming_flag_is_a_bad_field():
    raw = p.encode_raw(p.MsgType.MOTOR_COMMAND, 0, struct.pack('<I4HB', 0, 0, 0, 0, 0, 2))
    with pytest.raises(p.ProtocolError) as err:
        p.decode_raw(raw)
    assert err.value.kind == 'bad_fields'


# --- streaming decoder -------------------------------------------------------------------


def frames_of(items):
    return [i for i in items if isinstance(i, p.Frame)]


def errors_of(items):
    return [(i.kind, i.nbytes) for i in items if isinstance(i, p.DecodeFailure)]


def stream(*msgs: p.Message, seq0: int = 0) -> list[bytes]:
    return [p.encode(m, seq0 + k) for k, m in enumerate(msgs)]


def test_arbitrary_chunks_give_the_same_frames():
    wire = b''.join(stream(*SAMPLES))
    whole = p.FrameDecoder().feed(wire)
    for size in (1, 2, 7, 33):
        dec = p.FrameDecoder()
        items = []
        for i in range(0, len(wire), size):
            items += dec.feed(wire[i : i + size])
        assert items == whole
    assert [f.message for f in frames_of(whole)] == [quantised(m) for m in SAMPLES]
    assert [f.seq for f in frames_of(whole)] == list(range(len(SAMPLES)))


def test_garbage_between_frames_costs_no_frame():
    a, b, c = stream(SAMPLES[1], IMU, SAMPLES[4])
    dec = p.FrameDecoder()
    items = dec.feed(a + b'\x13\x37\xff\x42' + b + b'\x55\x00\x66\x77' + c)
    assert [f.message for f in frames_of(items)] == [
        quantised(m) for m in (SAMPLES[1], IMU, SAMPLES[4])
    ]
    # '13 37 FF 42' is one candidate, '55' and '66 77' two more (split by the 0x00)
    assert errors_of(items) == [('cobs_errors', 4), ('cobs_errors', 1), ('cobs_errors', 2)]
    assert (dec.stats.resyncs, dec.stats.bytes_discarded, dec.stats.frames) == (3, 7, 3)


def test_garbage_that_cobs_decodes_is_a_crc_error():
    dec = p.FrameDecoder()
    items = dec.feed(b'\x06\x11\x22\x33\x44\x55' + p.encode(IMU, 1))
    assert errors_of(items) == [('crc_errors', 6)]
    assert [f.seq for f in frames_of(items)] == [1]


def test_truncated_frame_then_the_next_one():
    a, b = stream(IMU, SAMPLES[6])
    dec = p.FrameDecoder()
    items = dec.feed(a[:20] + b)  # the link lost the end of a
    assert errors_of(items) == [('cobs_errors', 19)]  # its COBS code points past the end
    assert [f.message for f in frames_of(items)] == [quantised(SAMPLES[6])]
    # a frame cut after a complete COBS block: COBS is fine, the CRC is not
    items = p.FrameDecoder().feed(b'\x00' + p.cobs_encode(b'\x10\x07\x00\x40\x00') + b'\x00')
    assert errors_of(items) == [('crc_errors', 6)]


def test_corrupted_byte_is_a_crc_error_and_the_next_frame_decodes():
    a, b = stream(IMU, SAMPLES[8], seq0=100)
    bad = bytearray(a)
    assert bad[5] == 0x40  # the stamp's low byte (not a COBS code)
    bad[5] ^= 0x04  # one bit of it
    dec = p.FrameDecoder()
    items = dec.feed(bytes(bad) + b)
    assert errors_of(items) == [('crc_errors', len(a) - 2)]
    assert [(f.seq, f.message) for f in frames_of(items)] == [(101, SAMPLES[8])]
    assert dec.stats.crc_errors == 1 and dec.stats.frames == 1


def test_short_unknown_and_wrong_length_frames_are_counted():
    def wire(raw):
        return b'\x00' + p.cobs_encode(raw) + b'\x00'

    crc = struct.pack('<H', p.crc16_ccitt_false(b'\x02\x00'))
    imu_long = p.encode_raw(p.MsgType.IMU, 3, p.encode_payload(IMU) + b'\x01')
    imu_short = p.encode_raw(p.MsgType.IMU, 3, p.encode_payload(IMU)[:-1])
    dec = p.FrameDecoder()
    items = dec.feed(
        wire(b'\x02\x00' + crc[:1])
        + wire(p.encode_raw(0x7E, 1, b'abc'))
        + wire(imu_long)
        + wire(imu_short)
        + p.encode(IMU, 4)
    )
    assert [e[0] for e in errors_of(items)] == [
        'short_frames',
        'unknown_types',
        'length_errors',
        'short_frames',
    ]
    assert [f.seq for f in frames_of(items)] == [4]
    s = dec.stats
    assert (s.short_frames, s.unknown_types, s.length_errors, s.errors()) == (2, 1, 1, 4)


def test_max_length_frame_and_one_byte_more():
    longest = p.encode_raw(0x7F, 1, bytes(range(1, p.MAX_PAYLOAD + 1)))
    assert len(longest) == p.MAX_RAW_FRAME and len(p.stuff(longest)) == p.MAX_ENCODED_FRAME + 2
    dec = p.FrameDecoder()
    # framing accepts it: it reaches the type check (no v1 type is this long)
    assert errors_of(dec.feed(p.stuff(longest))) == [('unknown_types', p.MAX_ENCODED_FRAME)]
    body = b'\x7f\x01\x00' + b'\x01' * (p.MAX_PAYLOAD + 1)
    too_long = p.cobs_encode(body + struct.pack('<H', p.crc16_ccitt_false(body)))
    items = dec.feed(b'\x00' + too_long + b'\x00' + p.encode(IMU, 2))
    assert errors_of(items) == [('overlong_frames', p.MAX_ENCODED_FRAME + 1)]
    assert [f.seq for f in frames_of(items)] == [2]
    with pytest.raises(ValueError):
        p.encode_raw(0x7F, 1, bytes(p.MAX_PAYLOAD + 1))


def test_long_garbage_without_a_delimiter_then_a_frame():
    dec = p.FrameDecoder()
    junk = bytes((k % 255) + 1 for k in range(500))
    items = []
    for i in range(0, 500, 64):  # arrives in chunks, the decoder keeps no more
        items += dec.feed(junk[i : i + 64])  # than one frame's worth of it
    assert items == [] and dec.buffered == 0
    items = dec.feed(p.encode(SAMPLES[2], 9))
    assert errors_of(items) == [('overlong_frames', 500)]
    assert [f.seq for f in frames_of(items)] == [9]
    assert (dec.stats.overlong_frames, dec.stats.bytes_discarded) == (1, 500)


def test_idle_delimiters_are_not_errors():
    dec = p.FrameDecoder()
    items = dec.feed(b'\x00' * 10 + p.encode(IMU, 0) + b'\x00' * 3)
    assert len(frames_of(items)) == 1 and dec.stats.errors() == 0 and dec.stats.resyncs == 0


# --- Python == C++ -----------------------------------------------------------------------


@pytest.fixture(scope='module')
def cpp(tmp_path_factory):
    """The host build of firmware/teensy/protocol with its stdin driver."""
    gxx = shutil.which('g++')
    if gxx is None:
        pytest.skip('g++ not found: the C++ side of the protocol cannot be built here')
    exe = tmp_path_factory.mktemp('teensy_protocol') / 'protocol_roundtrip'
    subprocess.run(
        [
            gxx,
            '-std=c++17',
            '-O1',
            '-Wall',
            '-Wextra',
            '-Werror',
            '-I',
            str(FIRMWARE / 'protocol'),
            str(FIRMWARE / 'host' / 'protocol_roundtrip.cpp'),
            str(FIRMWARE / 'protocol' / 'protocol.cpp'),
            '-o',
            str(exe),
        ],
        check=True,
        timeout=120,
    )

    def run(lines: list[str]) -> list[str]:
        out = subprocess.run(
            [str(exe)],
            input='\n'.join(lines) + '\n',
            text=True,
            capture_output=True,
            check=True,
            timeout=30,
        )
        return out.stdout.splitlines()

    return run


def kv(line: str) -> dict[str, str]:
    return dict(tok.split('=', 1) for tok in line.split()[1:])


def cpp_fields(frame: p.Frame) -> dict[str, str]:
    """The key=value fields the C++ driver prints for ``frame`` (ints and %.17g SI)."""
    m, f = frame.message, frame.message.to_fields()
    d: dict[str, object] = {'type': frame.type, 'seq': frame.seq}
    if isinstance(m, p.ImuSample):
        d['stamp_us'] = f[0]
        for k, name in enumerate(('qw', 'qx', 'qy', 'qz')):
            d[name], d[name + '_si'] = f[1 + k], m.quaternion_wxyz[k]
        for k, axis in enumerate('xyz'):
            d['g' + axis], d['g' + axis + '_si'] = f[5 + k], m.gyro_rad_s[k]
            d['a' + axis], d['a' + axis + '_si'] = f[8 + k], m.accel_mps2[k]
        d['calibration'] = f[11]
    elif isinstance(m, p.LidarRanges):
        d.update(
            stamp_us=f[0],
            front_mm=f[1],
            front_si=m.front_m,
            front_status=f[2],
            left_mm=f[3],
            left_si=m.left_m,
            left_status=f[4],
        )
    elif isinstance(m, p.MotorCommand):
        d['sample_stamp_us'] = f[0]
        for k in range(4):
            d[f't{k + 1}'], d[f't{k + 1}_si'] = f[1 + k], m.thrusts_n[k]
        d['armed'] = f[5]
    elif isinstance(m, p.Battery):
        d.update(stamp_us=f[0], voltage_mv=f[1], voltage_si=m.voltage_v, flags=f[2])
    # ---- H2 ----
    elif isinstance(m, p.SensorStatus):
        d['stamp_us'] = f[0]
        for i in range(3):
            for k, name in enumerate(('state', 'cause', 'errors', 'starts')):
                d[f's{i}_{name}'] = f[1 + 4 * i + k]
        for k, name in enumerate(('i2c_khz', 'loop_max_us', 'loop_overruns', 'fusion')):
            d[name] = f[13 + k]
        d['calibration'] = f[17]
    elif isinstance(m, p.ThrustCurve):
        d['curve_id'] = f[0]
        for i in range(p.CURVE_POINTS):
            d[f't{i}'], d[f't{i}_si'], d[f'u{i}'] = f[1 + i], m.thrust_n[i], f[12 + i]
    elif isinstance(m, (p.BringupStatus, p.SensorConfig, p.MotorTest, p.EscCalibration)):
        names = {
            p.BringupStatus: ('stamp_us', 'mode', 'motor', 'pulse_us', 'remaining_ms', 'result'),
            p.SensorConfig: ('fusion',),
            p.MotorTest: ('motor', 'by_thrust', 'value', 'duration_ms', 'limit_mn', 'confirm'),
            p.EscCalibration: ('stage', 'confirm'),
        }[type(m)]
        d.update(zip(names, f))
    # ---- end H2 ----
    else:
        d.update({k: int(v) for k, v in asdict(m).items()})  # all integer fields
    return {k: (repr(v) if isinstance(v, float) else str(v)) for k, v in d.items()}


def parse_cpp_frame(line: str) -> tuple[dict[str, str], bytes]:
    assert line.startswith('frame '), line
    fields = kv(line)
    wire = bytes.fromhex(fields.pop('wire'))
    floats = {k: repr(float(v)) for k, v in fields.items() if k.endswith('_si')}
    fields.update(floats)
    return fields, wire


def cpp_encode_args(msg: p.Message, seq: int) -> str:
    if isinstance(msg, p.Hello):
        args = ['hello', *map(str, msg.to_fields())]
    elif isinstance(msg, p.Heartbeat):
        args = ['heartbeat', *map(str, msg.to_fields())]
    elif isinstance(msg, p.ImuSample):
        args = [
            'imu',
            str(msg.stamp_us),
            *map(repr, msg.quaternion_wxyz),
            *map(repr, msg.gyro_rad_s),
            *map(repr, msg.accel_mps2),
            str(msg.calibration),
        ]
    elif isinstance(msg, p.LidarRanges):
        args = [
            'lidar',
            str(msg.stamp_us),
            repr(msg.front_m),
            str(msg.front_status),
            repr(msg.left_m),
            str(msg.left_status),
        ]
    elif isinstance(msg, p.MotorCommand):
        args = ['motor', str(msg.sample_stamp_us), *map(repr, msg.thrusts_n), str(int(msg.armed))]
    elif isinstance(msg, p.ArmingState):
        args = ['arming', *map(str, msg.to_fields())]
    elif isinstance(msg, p.Battery):
        args = ['battery', str(msg.stamp_us), repr(msg.voltage_v), str(msg.flags)]
    # ---- H2 ----
    elif isinstance(msg, p.SensorStatus):
        args = ['sensor_status', *map(str, msg.to_fields())]
    elif isinstance(msg, p.BringupStatus):
        args = ['bringup', *map(str, msg.to_fields())]
    elif isinstance(msg, p.ThrustCurve):
        args = ['curve', str(msg.curve_id), *map(repr, msg.thrust_n), *map(str, msg.pulse_us)]
    elif isinstance(msg, p.SensorConfig):
        args = ['sensor_config', str(msg.fusion)]
    elif isinstance(msg, p.MotorTest):
        args = ['motor_test', *map(str, msg.to_fields())]
    elif isinstance(msg, p.EscCalibration):
        args = ['esc_cal', *map(str, msg.to_fields())]
    # ---- end H2 ----
    else:
        args = ['fault', *map(str, msg.to_fields())]
    return ' '.join(['encode', args[0], str(seq), *args[1:]])


def random_messages(rng: random.Random, n: int) -> list[p.Message]:
    def u(scale):
        return rng.uniform(-scale, scale)

    out: list[p.Message] = []
    for _ in range(n):
        kind = rng.randrange(14)
        if kind == 0:
            out.append(
                p.ImuSample(
                    rng.getrandbits(32),
                    tuple(u(1.0) for _ in range(4)),
                    tuple(u(40.0) for _ in range(3)),
                    tuple(u(400.0) for _ in range(3)),
                    rng.getrandbits(8),
                )
            )
        elif kind == 1:
            out.append(
                p.LidarRanges(
                    rng.getrandbits(32),
                    rng.uniform(-1, 70),
                    rng.choice(list(p.RangeStatus)),
                    rng.uniform(-1, 70),
                    rng.choice(list(p.RangeStatus)),
                )
            )
        elif kind == 2:
            out.append(
                p.MotorCommand(
                    (
                        rng.uniform(-1, 70),
                        rng.uniform(-1, 70),
                        rng.uniform(-1, 70),
                        rng.uniform(-1, 70),
                    ),
                    rng.random() < 0.5,
                    rng.getrandbits(32),
                )
            )
        elif kind == 3:
            v = [rng.getrandbits(8) for _ in range(6)]
            out.append(
                p.Hello(
                    *v[:4],
                    rng.getrandbits(32),
                    v[4],
                    v[5],
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                )
            )
        elif kind == 4:
            out.append(
                p.Heartbeat(
                    rng.getrandbits(32),
                    rng.getrandbits(8),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                )
            )
        elif kind == 7:
            out.append(p.Battery(rng.getrandbits(32), rng.uniform(-1, 70), rng.getrandbits(8)))
        elif kind == 5:
            out.append(p.ArmingState(rng.getrandbits(32), rng.randrange(2), rng.randrange(4)))
        elif kind == 6:
            out.append(
                p.Fault(
                    rng.getrandbits(32),
                    rng.getrandbits(32),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                )
            )
        # ---- H2 ----
        elif kind == 8:
            hs = [
                p.SensorHealth(
                    rng.randrange(3), rng.randrange(12), rng.getrandbits(16), rng.getrandbits(16)
                )
                for _ in range(3)
            ]
            out.append(
                p.SensorStatus(
                    rng.getrandbits(32),
                    (hs[0], hs[1], hs[2]),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                    rng.randrange(2),
                    rng.randrange(3),
                )
            )
        elif kind == 9:
            out.append(
                p.BringupStatus(
                    rng.getrandbits(32),
                    rng.randrange(4),
                    rng.randrange(5),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                    rng.randrange(9),
                )
            )
        elif kind == 10:
            out.append(
                p.ThrustCurve(
                    tuple(rng.uniform(-1, 70) for _ in range(p.CURVE_POINTS)),
                    tuple(rng.getrandbits(16) for _ in range(p.CURVE_POINTS)),
                    rng.getrandbits(32),
                )
            )
        elif kind == 11:
            out.append(p.SensorConfig(rng.randrange(2)))
        elif kind == 12:
            out.append(
                p.MotorTest(
                    rng.randrange(5),
                    rng.random() < 0.5,
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                    rng.getrandbits(16),
                    rng.getrandbits(32),
                )
            )
        else:
            out.append(p.EscCalibration(rng.randrange(3), rng.getrandbits(32)))
        # ---- end H2 ----
    return out


def test_cpp_crc_and_cobs_known_answers(cpp):
    lines = ['crc ' + b'123456789'.hex(), 'crc ' + IMU_RAW.hex()]
    lines += [f'cobs {d.hex()}' for d, _ in COBS_VECTORS]
    lines += [f'uncobs {e.hex()}' for _, e in COBS_VECTORS]
    out = cpp(lines)
    assert out[:2] == ['crc 0x29B1', f'crc 0x{IMU_CRC:04X}']
    n = len(COBS_VECTORS)
    assert out[2 : 2 + n] == [f'cobs {e.hex()}' for _, e in COBS_VECTORS]
    assert out[2 + n :] == [f'uncobs {d.hex()}' for d, _ in COBS_VECTORS]


def test_cpp_encodes_the_hand_computed_imu_frame(cpp):
    assert cpp([cpp_encode_args(IMU, 7)]) == ['wire ' + IMU_WIRE.hex()]


def _python_to_cpp(cpp, msgs):
    wires = [p.encode(m, (1000 * k + 65000) % 65536) for k, m in enumerate(msgs)]
    out = cpp([f'feed {w.hex()}' for w in wires])
    lines = [ln for ln in out if ln != 'end']
    assert len(lines) == len(wires)
    for wire, line in zip(wires, lines):
        fields, rewire = parse_cpp_frame(line)
        assert fields == cpp_fields(p.decode(wire))
        assert rewire == wire


def test_python_encoded_frames_decode_in_cpp_to_the_same_fields(cpp):
    _python_to_cpp(cpp, SAMPLES)


def test_cpp_encoded_frames_decode_in_python_to_the_same_fields_and_bytes(cpp):
    out = cpp([cpp_encode_args(m, k * 7919) for k, m in enumerate(SAMPLES)])
    for k, (msg, line) in enumerate(zip(SAMPLES, out)):
        assert line.startswith('wire '), line
        wire = bytes.fromhex(line[5:])
        assert wire == p.encode(msg, k * 7919)
        frame = p.decode(wire)
        assert frame.message == quantised(msg) and frame.seq == (k * 7919) % 65536


def test_random_messages_agree_both_ways(cpp):
    msgs = random_messages(random.Random(20261215), 300)
    _python_to_cpp(cpp, msgs)
    out = cpp([cpp_encode_args(m, k) for k, m in enumerate(msgs)])
    assert out == ['wire ' + p.encode(m, k).hex() for k, m in enumerate(msgs)]


def test_cpp_refuses_non_finite_values(cpp):
    out = cpp(
        [
            'encode motor 0 0 1.0 nan 1.0 1.0 1',
            'encode imu 0 0 1 0 0 0 inf 0 0 0 0 0 0',
            'encode lidar 0 0 -inf 0 1.0 0',
        ]
    )
    assert out == ['error nonfinite'] * 3


def _edge_stream() -> list[bytes]:
    """Chunks of one byte stream with every framing fault of the document."""
    a, b, c, d, e = stream(IMU, SAMPLES[4], SAMPLES[6], SAMPLES[8], SAMPLES[9], seq0=40)
    bad = bytearray(b)
    bad[9] ^= 0x80
    longest = p.stuff(p.encode_raw(0x7F, 1, bytes(range(1, p.MAX_PAYLOAD + 1))))
    imu_long = p.stuff(p.encode_raw(p.MsgType.IMU, 3, p.encode_payload(IMU) + b'\x01'))
    motor_bad = p.stuff(
        p.encode_raw(p.MsgType.MOTOR_COMMAND, 5, struct.pack('<I4HB', 0, 1, 2, 3, 4, 9))
    )
    body = b'\x7f\x01\x00' + b'\x01' * (p.MAX_PAYLOAD + 1)  # one byte over the limit
    too_long = p.stuff(body + struct.pack('<H', p.crc16_ccitt_false(body)))
    data = (
        b'\x42\x17'
        + a
        + b'\x13\x37\x00\x42'
        + bytes(bad)
        + c[:15]
        + d
        + bytes(range(1, 256)) * 2
        + e
        + longest
        + too_long
        + imu_long
        + motor_bad
        + b'\x00\x00\x00\x03\x02\x00'
        + a
    )
    rng = random.Random(7)
    chunks, i = [], 0
    while i < len(data):
        n = rng.randint(1, 40)
        chunks.append(data[i : i + n])
        i += n
    return chunks


def _compare_streams(cpp, chunks):
    dec = p.FrameDecoder()
    expected: list[str] = []
    for ch in chunks:
        for item in dec.feed(ch):
            if isinstance(item, p.Frame):
                expected.append('frame ' + p.encode(item.message, item.seq).hex())
            else:
                expected.append(f'error {item.kind} {item.nbytes}')
    out = cpp([f'feed {ch.hex()}' for ch in chunks] + ['stats'])
    got = []
    for line in out[:-1]:
        if line.startswith('frame '):
            got.append('frame ' + parse_cpp_frame(line)[1].hex())
        elif line.startswith('error '):
            f = kv(line)
            got.append(f'error {f["kind"]} {f["nbytes"]}')
    assert got == expected
    stats = {k: int(v) for k, v in kv(out[-1]).items()}
    assert stats == asdict(dec.stats)
    return dec


def test_both_decoders_agree_on_a_faulty_stream(cpp):
    dec = _compare_streams(cpp, _edge_stream())
    s = dec.stats
    assert s.frames == 4  # a, d, e, a again; b corrupted, c truncated
    assert (s.crc_errors, s.overlong_frames, s.unknown_types, s.length_errors, s.bad_fields) == (
        1,
        2,
        1,
        1,
        1,
    )
    assert s.resyncs == s.errors()


def test_both_decoders_agree_on_random_noise_and_frames(cpp):
    rng = random.Random(11)
    msgs = random_messages(rng, 120)
    data = bytearray()
    for k, m in enumerate(msgs):
        w = bytearray(p.encode(m, k))
        r = rng.random()
        if r < 0.1:
            w[rng.randrange(len(w))] = rng.getrandbits(8)  # a corrupted byte
        elif r < 0.2:
            w = w[: rng.randrange(1, len(w))]  # a truncated frame
        elif r < 0.3:
            w = bytearray(rng.getrandbits(8) for _ in range(rng.randrange(1, 90))) + w
        data += w
    chunks = [bytes(data[i : i + 57]) for i in range(0, len(data), 57)]
    dec = _compare_streams(cpp, chunks)
    assert dec.stats.frames >= 80 and dec.stats.errors() > 0


def test_both_sequence_trackers_agree(cpp):
    seqs = [
        (0, 1),
        (1, 0),
        (2, 0),
        (9, 0),
        (10, 1),
        (0, 1),
        (1, 0),
        (65535, 0),
        (0, 0),
        (5, 0),
        (2, 0),
        (3, 1),
    ]
    t = p.SequenceTracker()
    expected = []
    for s, hello in seqs:
        ev = t.observe(s, bool(hello))
        expected.append(
            f'event gap lost={t.last_lost}' if ev is p.SeqEvent.GAP else f'event {ev.value}'
        )
    assert cpp([f'seq {s} {h}' for s, h in seqs]) == expected


# ---- H2: the new frames' field rules, both sides ----
BAD_H2_FIELDS = [
    (p.MsgType.SENSOR_CONFIG, struct.pack('<B', 2)),  # fusion neither NDOF nor IMUPLUS
    (p.MsgType.MOTOR_TEST, struct.pack('<BBHHHI', 5, 0, 1100, 1000, 1000, 0)),  # motor 5
    (p.MsgType.MOTOR_TEST, struct.pack('<BBHHHI', 1, 2, 1100, 1000, 1000, 0)),  # mode 2
    (p.MsgType.ESC_CALIBRATION, struct.pack('<BI', 3, 0)),  # stage 3
]


@pytest.mark.parametrize('msg_type, payload', BAD_H2_FIELDS)
def test_h2_frames_with_a_field_out_of_range_are_bad_fields_on_both_sides(cpp, msg_type, payload):
    wire = p.stuff(p.encode_raw(msg_type, 9, payload))
    with pytest.raises(p.ProtocolError) as err:
        p.decode(wire)
    assert err.value.kind == 'bad_fields'
    out = cpp(['reset', f'feed {wire.hex()}'])
    assert out[1] == f'error kind=bad_fields nbytes={len(wire) - 2}'
