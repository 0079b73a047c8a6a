# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Teensy wire protocol's messages: type bytes, enums, scaling and payload layouts.

Each message is a frozen dataclass in SI units with its ``TYPE``, its ``struct`` layout
and its conversion to and from the wire (:func:`quantise`: half away from zero,
saturated), as docs/teensy_protocol.md specifies.  Pure Python; no rclpy, no pyserial.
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
    # ---- H2: sensor health, thrust curve, bring-up (0x15-0x1F, 0x21-0x2F) ----
    SENSOR_STATUS = 0x15  # Teensy -> host
    BRINGUP_STATUS = 0x16  # Teensy -> host
    THRUST_CURVE = 0x21  # host -> Teensy
    SENSOR_CONFIG = 0x22  # host -> Teensy
    MOTOR_TEST = 0x23  # host -> Teensy
    ESC_CALIBRATION = 0x24  # host -> Teensy
    # ---- end H2 ----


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
    # ---- H2: bits 16-23 ----
    I2C_SLOW = 1 << 16
    SENSOR_RESTARTING = 1 << 17
    IMU_UNCALIBRATED = 1 << 18
    NO_CALIBRATION_STORED = 1 << 19
    NO_THRUST_CURVE = 1 << 20
    BRINGUP_ACTIVE = 1 << 21
    # ---- end H2 ----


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


# ---- H2: sensor health and bring-up enums ----
SENSOR_NAMES = ('imu', 'tof_front', 'tof_left')  # SENSOR_STATUS order
CURVE_POINTS = 11  # THRUST_CURVE table size (qf::proto::kCurvePoints)
BRINGUP_CONFIRM = 0x50524F50  # b'PROP' little-endian: "the props are off"


class SensorState(enum.IntEnum):
    """A sensor's health in SENSOR_STATUS."""

    UP = 0
    DOWN = 1  # failed; restarted after a back-off
    STARTING = 2


class SensorCause(enum.IntEnum):
    """Why a sensor read or start failed (1..4: Wire ``endTransmission`` codes)."""

    NONE = 0
    I2C_TOO_LONG = 1
    I2C_ADDRESS_NACK = 2
    I2C_DATA_NACK = 3
    I2C_BUS = 4
    I2C_SHORT_READ = 5
    CHIP_ID = 6
    STUCK_DATA = 7
    BAD_DATA = 8
    RANGE_TIMEOUT = 9
    INIT_FAILED = 10
    START_TIMEOUT = 11


class FusionMode(enum.IntEnum):
    """BNO055 fusion: NDOF (with magnetometer) or IMUPLUS (gyro + accelerometer only)."""

    NDOF = 0
    IMUPLUS = 1


class CalibrationStore(enum.IntEnum):
    """What happened to the BNO055 offsets in EEPROM this boot."""

    NONE = 0
    RESTORED = 1
    SAVED = 2


class BringupMode(enum.IntEnum):
    IDLE = 0
    MOTOR_TEST = 1
    ESC_HIGH = 2
    ESC_LOW = 3


class BringupResult(enum.IntEnum):
    RUNNING = 0
    DONE = 1
    REFUSED_ARMED = 2
    REFUSED_CONFIRM = 3
    REFUSED_LIMIT = 4
    STOPPED_LINK_LOSS = 5
    STOPPED_TIME_LIMIT = 6
    ABORTED = 7
    REFUSED_BAD_REQUEST = 8


# ---- end H2 ----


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


# ---- H2: sensor health, thrust curve, bring-up (docs/teensy_protocol.md, 3.x) ----


@dataclass(frozen=True)
class SensorHealth:
    """One sensor in SENSOR_STATUS: state, last cause, errors and starts since boot."""

    state: int = SensorState.DOWN
    cause: int = SensorCause.NONE
    errors: int = 0
    starts: int = 0


@dataclass(frozen=True)
class SensorStatus:
    """The sensors' health, the I2C clock and the loop timing (Teensy -> host)."""

    stamp_us: int
    sensors: tuple[SensorHealth, SensorHealth, SensorHealth]
    i2c_khz: int = 0
    loop_max_us: int = 0
    loop_overruns: int = 0
    fusion: int = FusionMode.NDOF
    calibration: int = CalibrationStore.NONE

    TYPE = MsgType.SENSOR_STATUS
    FORMAT = '<I' + 'BBHH' * 3 + 'HHHBB'

    def to_fields(self) -> tuple[int, ...]:
        per: tuple[int, ...] = ()
        for h in self.sensors:
            per += (h.state, h.cause, min(h.errors, UINT16_MAX), min(h.starts, UINT16_MAX))
        return (
            (self.stamp_us & UINT32_MAX,)
            + per
            + (
                self.i2c_khz,
                min(self.loop_max_us, UINT16_MAX),
                min(self.loop_overruns, UINT16_MAX),
                self.fusion,
                self.calibration,
            )
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> SensorStatus:
        h = [SensorHealth(*f[1 + 4 * i : 5 + 4 * i]) for i in range(3)]
        return cls(f[0], (h[0], h[1], h[2]), *f[13:18])


@dataclass(frozen=True)
class BringupStatus:
    """A motor test or ESC calibration: what drives which ESC, for how long more."""

    stamp_us: int
    mode: int
    motor: int
    pulse_us: int
    remaining_ms: int
    result: int

    TYPE = MsgType.BRINGUP_STATUS
    FORMAT = '<IBBHHB'

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.stamp_us & UINT32_MAX,
            self.mode,
            self.motor,
            self.pulse_us,
            self.remaining_ms,
            self.result,
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> BringupStatus:
        return cls(*f)


@dataclass(frozen=True)
class ThrustCurve:
    """The thrust curve (N at ESC pulse µs), host -> Teensy at the handshake.

    ``thrust_n`` goes as mN on the wire; ``curve_id`` names it (the bridge sends a hash
    of the table).  The firmware refuses a table that is not strictly increasing from
    (0 N, 1000 µs) to at most 2000 µs, and refuses to arm until it has a valid one.
    """

    thrust_n: tuple[float, ...]
    pulse_us: tuple[int, ...]
    curve_id: int = 0

    TYPE = MsgType.THRUST_CURVE
    FORMAT = '<I11H11H'

    def to_fields(self) -> tuple[int, ...]:
        if len(self.thrust_n) != CURVE_POINTS or len(self.pulse_us) != CURVE_POINTS:
            raise ValueError(f'a thrust curve has {CURVE_POINTS} points')
        t = tuple(quantise(v, MN_PER_N, 0, UINT16_MAX) for v in self.thrust_n)
        return (self.curve_id & UINT32_MAX,) + t + tuple(int(u) for u in self.pulse_us)

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> ThrustCurve:
        return cls(tuple(v / MN_PER_N for v in f[1:12]), tuple(f[12:23]), curve_id=f[0])


@dataclass(frozen=True)
class SensorConfig:
    """The BNO055 fusion mode the host wants (host -> Teensy at the handshake)."""

    fusion: int = FusionMode.NDOF

    TYPE = MsgType.SENSOR_CONFIG
    FORMAT = '<B'

    def to_fields(self) -> tuple[int, ...]:
        return (self.fusion,)

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> SensorConfig:
        if f[0] not in (0, 1):
            raise ProtocolError('bad_fields', f'fusion mode {f[0]} is neither 0 nor 1')
        return cls(f[0])


@dataclass(frozen=True)
class MotorTest:
    """Spin one motor, props off (host -> Teensy; repeated while it runs).

    ``motor`` 1..4 (0 stops any test); ``value`` a pulse in µs, or with ``by_thrust`` a
    thrust in mN; ``limit_mn`` the props-off limit the firmware checks the request
    against; ``confirm`` must be :data:`BRINGUP_CONFIRM`.
    """

    motor: int
    by_thrust: bool
    value: int
    duration_ms: int
    limit_mn: int
    confirm: int = 0

    TYPE = MsgType.MOTOR_TEST
    FORMAT = '<BBHHHI'

    def to_fields(self) -> tuple[int, ...]:
        return (
            self.motor,
            1 if self.by_thrust else 0,
            self.value,
            self.duration_ms,
            self.limit_mn,
            self.confirm & UINT32_MAX,
        )

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> MotorTest:
        if f[0] > 4 or f[1] > 1:
            raise ProtocolError('bad_fields', f'motor test motor {f[0]} / mode {f[1]}')
        return cls(f[0], bool(f[1]), f[2], f[3], f[4], f[5])


@dataclass(frozen=True)
class EscCalibration:
    """ESC throttle-range calibration stage: 0 abort, 1 high (max pulse), 2 low (stop)."""

    stage: int
    confirm: int = 0

    TYPE = MsgType.ESC_CALIBRATION
    FORMAT = '<BI'

    def to_fields(self) -> tuple[int, ...]:
        return (self.stage, self.confirm & UINT32_MAX)

    @classmethod
    def from_fields(cls, f: tuple[int, ...]) -> EscCalibration:
        if f[0] > 2:
            raise ProtocolError('bad_fields', f'ESC calibration stage {f[0]} is not 0, 1 or 2')
        return cls(f[0], f[1])


# ---- end H2 ----

Message = (
    Hello
    | Heartbeat
    | ImuSample
    | LidarRanges
    | MotorCommand
    | ArmingState
    | Fault
    | Battery
    | SensorStatus  # H2
    | BringupStatus  # H2
    | ThrustCurve  # H2
    | SensorConfig  # H2
    | MotorTest  # H2
    | EscCalibration  # H2
)
MESSAGE_CLASSES: dict[int, type[Message]] = {
    int(c.TYPE): c
    for c in (
        Hello,
        Heartbeat,
        ImuSample,
        LidarRanges,
        MotorCommand,
        ArmingState,
        Fault,
        Battery,
        SensorStatus,  # H2
        BringupStatus,  # H2
        ThrustCurve,  # H2
        SensorConfig,  # H2
        MotorTest,  # H2
        EscCalibration,  # H2
    )
}
PAYLOAD_SIZES: dict[int, int] = {t: struct.calcsize(c.FORMAT) for t, c in MESSAGE_CLASSES.items()}
