# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Teensy wire protocol's messages: type bytes, enums, scaling and payload layouts.

``docs/teensy_protocol.md`` (message types and payloads) specifies them.  Each message is
a frozen dataclass in SI units with its type byte (``TYPE``), its ``struct`` layout
(``FORMAT``) and the conversion to and from the wire integers (``to_fields``,
``from_fields``): :func:`quantise` rounds half away from zero and saturates to the
field's range; non-finite values raise :class:`ValueError`.  :mod:`.protocol` frames
them and re-exports everything here.  Pure Python (``struct``): no rclpy, no pyserial.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
import struct

from quadfloat_ros.bridge.framing import ProtocolError

PROTOCOL_VERSION = 2

# Scaling (wire LSB per SI unit), the BNO055's own output units.
QUAT_LSB = 16384.0  # Q14: 1.0 = 2^14 LSB (BNO055 datasheet 3.6.5.5)
GYRO_LSB_PER_DPS = 16.0  # 1 dps = 16 LSB (BNO055 datasheet table 3-22)
RAD_TO_DEG = 180.0 / math.pi
ACCEL_LSB_PER_MPS2 = 100.0  # 1 m/s^2 = 100 LSB (BNO055 datasheet table 3-17)
MM_PER_M = 1000.0
MN_PER_N = 1000.0
MV_PER_V = 1000.0

INT16_MIN, INT16_MAX = -32768, 32767
UINT16_MAX = 0xFFFF
UINT32_MAX = 0xFFFFFFFF


class MsgType(enum.IntEnum):
    """The type byte of each frame (``docs/teensy_protocol.md``, message types)."""

    HELLO = 0x01  # both directions
    HEARTBEAT = 0x02  # both directions
    IMU = 0x10  # Teensy -> host
    LIDAR = 0x11  # Teensy -> host
    ARMING_STATE = 0x12  # Teensy -> host
    FAULT = 0x13  # Teensy -> host
    BATTERY = 0x14  # Teensy -> host
    MOTOR_COMMAND = 0x20  # host -> Teensy


class RangeStatus(enum.IntEnum):
    """VL53L0X ``RangeStatus`` (ST API ``VL53L0X_GetRangeStatusString``), plus no update."""

    VALID = 0
    SIGMA_FAIL = 1
    SIGNAL_FAIL = 2
    MIN_RANGE_FAIL = 3
    PHASE_FAIL = 4  # out of range
    HARDWARE_FAIL = 5
    NO_UPDATE = 255


class ArmState(enum.IntEnum):
    """What the firmware does with thrust."""

    DISARMED = 0
    ARMED = 1


class ArmReason(enum.IntEnum):
    """Why the firmware is in its arming state (the cause of the last change)."""

    BOOT = 0
    HOST_REQUEST = 1
    COMMAND_TIMEOUT = 2
    FAULT = 3
    ESC_POWER_LOST = 4


class FaultFlag(enum.IntFlag):
    """Bits of :class:`Fault` ``flags``; set while the condition holds."""

    IMU_NOT_RESPONDING = 1 << 0
    TOF_FRONT_FAIL = 1 << 1
    TOF_LEFT_FAIL = 1 << 2
    COMMAND_TIMEOUT = 1 << 3
    COMMAND_REJECTED = 1 << 4
    HOST_VERSION_MISMATCH = 1 << 5
    RX_OVERFLOW = 1 << 6
    LOOP_OVERRUN = 1 << 7
    ESC_NOT_READY = 1 << 8
    # arming and the transmit path (bits 9-15)
    TX_OVERFLOW = 1 << 9  # a frame could not be queued in the last second
    ARM_LATCHED = 1 << 10  # stop until armed = 0, then armed = 1 with all thrusts zero
    NO_HOST = 1 << 11  # no valid host HELLO yet: no output
    ARM_THRUST_NOT_ZERO = 1 << 12  # armed = 1 refused: a thrust was not zero


class ResetCause(enum.IntEnum):
    """Why the Teensy booted (its reset controller, RCM_SRS0/1), in its HELLO."""

    UNKNOWN = 0
    POWER_ON = 1
    PIN = 2  # the reset pin / button (also the Teensy Loader's reboot)
    WATCHDOG = 3  # the K66 watchdog: the loop stopped completing passes
    LOW_VOLTAGE = 4  # brown-out
    LOCKUP = 5  # a fault inside the fault handler
    SOFTWARE = 6
    FAULT = 7  # the watchdog, after the fault handler had stopped the ESCs
    CLOCK_LOSS = 8


class AckFlag(enum.IntFlag):
    """Which acknowledgement fields of a host HELLO / HEARTBEAT hold a seq."""

    ARMING = 1 << 0
    FAULT = 1 << 1


class BatteryFlag(enum.IntFlag):
    """Bits of :class:`Battery` ``flags``."""

    ESC_POWER_PRESENT = 1 << 0


# --- rounding and saturation -------------------------------------------------------------


def quantise(value: float, lsb_per_unit: float, lo: int, hi: int) -> int:
    """``value * lsb_per_unit`` rounded half away from zero and clamped to ``[lo, hi]``.

    The C++ side (``qf::proto::quantise``) computes the same double expression and rounds
    the same way, so both sides give the same integer for every input.

    :raises ValueError: if ``value`` is not finite.
    """
    if not math.isfinite(value):
        raise ValueError(f'non-finite value {value!r} cannot be encoded')
    scaled = value * lsb_per_unit
    if scaled >= hi:
        return hi
    if scaled <= lo:
        return lo
    magnitude = abs(scaled)
    whole = math.floor(magnitude)
    if magnitude - whole >= 0.5:  # exact: no ``+ 0.5`` rounding error at 0.49999...
        whole += 1
    return int(whole) if scaled >= 0 else -int(whole)


# --- messages ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Hello:
    """Handshake: the sender's protocol version and software identity.

    From the Teensy also why it booted (:class:`ResetCause`); from the host also the
    acknowledgement of the last ARMING_STATE and FAULT frames received (their seq, valid
    where ``ack_flags`` (:class:`AckFlag`) says), as in :class:`Heartbeat`.
    """

    protocol_version: int = PROTOCOL_VERSION
    firmware_major: int = 0
    firmware_minor: int = 0
    firmware_patch: int = 0
    firmware_id: int = 0  # build id: a hash of the firmware sources (0 = unknown)
    reset_cause: int = 0
    ack_flags: int = 0
    ack_arming_seq: int = 0
    ack_fault_seq: int = 0

    TYPE = MsgType.HELLO
    FORMAT = '<BBBBIBBHH'

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.protocol_version,
            self.firmware_major,
            self.firmware_minor,
            self.firmware_patch,
            self.firmware_id,
            self.reset_cause,
            self.ack_flags,
            self.ack_arming_seq % 65536,
            self.ack_fault_seq % 65536,
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> Hello:
        return cls(*f)


@dataclass(frozen=True)
class Heartbeat:
    """Liveness, both directions; ``stamp_us`` is the sender's microsecond clock (mod 2^32).

    From the host it also acknowledges the last ARMING_STATE and FAULT frames received
    (their seq; ``ack_flags``, :class:`AckFlag`, says which are valid); the Teensy sends 0.
    """

    stamp_us: int = 0
    ack_flags: int = 0
    ack_arming_seq: int = 0
    ack_fault_seq: int = 0

    TYPE = MsgType.HEARTBEAT
    FORMAT = '<IBHH'

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.stamp_us & UINT32_MAX,
            self.ack_flags,
            self.ack_arming_seq % 65536,
            self.ack_fault_seq % 65536,
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> Heartbeat:
        return cls(*f)


@dataclass(frozen=True)
class ImuSample:
    """One BNO055 sample in SI units (orientation quaternion w, x, y, z; rad/s; m/s^2).

    ``calibration`` is the BNO055 CALIB_STAT byte (sys << 6 | gyr << 4 | acc << 2 | mag).
    """

    stamp_us: int
    quaternion_wxyz: tuple[float, float, float, float]
    gyro_rad_s: tuple[float, float, float]
    accel_mps2: tuple[float, float, float]
    calibration: int = 0

    TYPE = MsgType.IMU
    FORMAT = '<I4h3h3hB'

    def to_fields(self) -> tuple[int, ...]:
        q = tuple(quantise(v, QUAT_LSB, INT16_MIN, INT16_MAX) for v in self.quaternion_wxyz)
        g = tuple(
            quantise(v * RAD_TO_DEG, GYRO_LSB_PER_DPS, INT16_MIN, INT16_MAX)
            for v in self.gyro_rad_s
        )
        a = tuple(quantise(v, ACCEL_LSB_PER_MPS2, INT16_MIN, INT16_MAX) for v in self.accel_mps2)
        return (self.stamp_us & UINT32_MAX,) + q + g + a + (self.calibration,)

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> ImuSample:
        def gyro(raw: int) -> float:
            return raw / GYRO_LSB_PER_DPS / RAD_TO_DEG

        return cls(
            stamp_us=f[0],
            quaternion_wxyz=(f[1] / QUAT_LSB, f[2] / QUAT_LSB, f[3] / QUAT_LSB, f[4] / QUAT_LSB),
            gyro_rad_s=(gyro(f[5]), gyro(f[6]), gyro(f[7])),
            accel_mps2=(
                f[8] / ACCEL_LSB_PER_MPS2,
                f[9] / ACCEL_LSB_PER_MPS2,
                f[10] / ACCEL_LSB_PER_MPS2,
            ),
            calibration=f[11],
        )


@dataclass(frozen=True)
class LidarRanges:
    """The two VL53L0X ranges (m) with their :class:`RangeStatus` and the sample stamp."""

    stamp_us: int
    front_m: float
    front_status: int
    left_m: float
    left_status: int

    TYPE = MsgType.LIDAR
    FORMAT = '<IHBHB'

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.stamp_us & UINT32_MAX,
            quantise(self.front_m, MM_PER_M, 0, UINT16_MAX),
            self.front_status,
            quantise(self.left_m, MM_PER_M, 0, UINT16_MAX),
            self.left_status,
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> LidarRanges:
        return cls(f[0], f[1] / MM_PER_M, f[2], f[3] / MM_PER_M, f[4])


@dataclass(frozen=True)
class MotorCommand:
    """Thrust of motor_1..motor_4 in N and the arming request (host -> Teensy).

    On the wire: mN, uint16.  The firmware inverts its thrust curve (N -> ESC value).
    ``sample_stamp_us`` echoes the Teensy stamp of the sample this command answers
    (0 when there is none), so the firmware can measure the loop latency.
    """

    thrusts_n: tuple[float, float, float, float]
    armed: bool
    sample_stamp_us: int = 0

    TYPE = MsgType.MOTOR_COMMAND
    FORMAT = '<I4HB'

    def to_fields(self) -> tuple[int, ...]:
        t = tuple(quantise(v, MN_PER_N, 0, UINT16_MAX) for v in self.thrusts_n)
        return (self.sample_stamp_us & UINT32_MAX,) + t + (1 if self.armed else 0,)

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> MotorCommand:
        if f[5] not in (0, 1):
            raise ProtocolError('bad_fields', f'arming flag {f[5]} is neither 0 nor 1')
        return cls(
            thrusts_n=(f[1] / MN_PER_N, f[2] / MN_PER_N, f[3] / MN_PER_N, f[4] / MN_PER_N),
            armed=bool(f[5]),
            sample_stamp_us=f[0],
        )


@dataclass(frozen=True)
class ArmingState:
    """The firmware's arming state and the reason of its last change."""

    stamp_us: int
    state: int
    reason: int

    TYPE = MsgType.ARMING_STATE
    FORMAT = '<IBB'

    def to_fields(self) -> tuple[int, ...]:
        return (self.stamp_us & UINT32_MAX, self.state, self.reason)

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> ArmingState:
        return cls(*f)


@dataclass(frozen=True)
class Fault:
    """Fault flags (:class:`FaultFlag`), the firmware's receive error counters and the
    frames it could not queue for sending (``tx_dropped``), since boot."""

    stamp_us: int
    flags: int
    rx_crc_errors: int = 0
    rx_bad_frames: int = 0
    tx_dropped: int = 0

    TYPE = MsgType.FAULT
    FORMAT = '<IIHHH'

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.stamp_us & UINT32_MAX,
            self.flags & UINT32_MAX,
            min(self.rx_crc_errors, UINT16_MAX),
            min(self.rx_bad_frames, UINT16_MAX),
            min(self.tx_dropped, UINT16_MAX),
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> Fault:
        return cls(*f)


@dataclass(frozen=True)
class Battery:
    """The battery voltage the Teensy measures (V; mV on the wire) and its flags
    (:class:`BatteryFlag`: bit 0, the ESCs' power is present)."""

    stamp_us: int
    voltage_v: float
    flags: int = 0

    TYPE = MsgType.BATTERY
    FORMAT = '<IHB'

    @property
    def esc_power_present(self) -> bool:
        return bool(self.flags & BatteryFlag.ESC_POWER_PRESENT)

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.stamp_us & UINT32_MAX,
            quantise(self.voltage_v, MV_PER_V, 0, UINT16_MAX),
            self.flags,
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> Battery:
        return cls(f[0], f[1] / MV_PER_V, f[2])


Message = (
    Hello | Heartbeat | ImuSample | LidarRanges | MotorCommand | ArmingState | Fault | Battery
)
MESSAGE_CLASSES: dict[int, type[Message]] = {
    int(c.TYPE): c
    for c in (Hello, Heartbeat, ImuSample, LidarRanges, MotorCommand, ArmingState, Fault, Battery)
}
PAYLOAD_SIZES: dict[int, int] = {t: struct.calcsize(c.FORMAT) for t, c in MESSAGE_CLASSES.items()}
