# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Teensy wire protocol, host side: frames, their encoding and a streaming decoder.

docs/teensy_protocol.md is the specification and ``firmware/teensy/protocol/`` the same
protocol in C++ (a test checks they agree); the messages are in :mod:`.messages`, CRC,
COBS and sequence numbers in :mod:`.framing`, both re-exported here.  Pure Python; no
rclpy, no pyserial.
"""

from __future__ import annotations

from dataclasses import dataclass
import struct

# The byte layer and the messages, re-exported: ``protocol`` is the one module a user of
# the wire imports.
from quadfloat_ros.bridge.framing import (  # noqa: F401
    SEQ_MODULO,
    ProtocolError,
    SeqEvent,
    SequenceTracker,
    cobs_decode,
    cobs_encode,
    crc16_ccitt_false,
)
from quadfloat_ros.bridge.messages import (  # noqa: F401
    ACCEL_LSB_PER_MPS2,
    GYRO_LSB_PER_DPS,
    INT16_MAX,
    INT16_MIN,
    MESSAGE_CLASSES,
    MM_PER_M,
    MN_PER_N,
    MV_PER_V,
    PAYLOAD_SIZES,
    PROTOCOL_VERSION,
    QUAT_LSB,
    RAD_TO_DEG,
    UINT16_MAX,
    UINT32_MAX,
    AckFlag,
    ArmingState,
    ArmReason,
    ArmState,
    Battery,
    BatteryFlag,
    Fault,
    FaultFlag,
    Heartbeat,
    Hello,
    ImuSample,
    LidarRanges,
    Message,
    MotorCommand,
    MsgType,
    RangeStatus,
    ResetCause,
    quantise,
)

DELIMITER = 0x00
HEADER_SIZE = 3  # type u8, seq u16
CRC_SIZE = 2
MAX_PAYLOAD = 64  # bytes; the largest payload (THRUST_CURVE) is 48
MAX_RAW_FRAME = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE  # 69
MAX_ENCODED_FRAME = MAX_RAW_FRAME + (MAX_RAW_FRAME + 253) // 254  # 70, delimiters excluded

# ---- H2: sensor health, thrust curve, bring-up ----
from quadfloat_ros.bridge.messages import (  # noqa: E402, F401
    BRINGUP_CONFIRM,
    CURVE_POINTS,
    SENSOR_NAMES,
    BringupMode,
    BringupResult,
    BringupStatus,
    CalibrationStore,
    EscCalibration,
    FusionMode,
    MotorTest,
    SensorCause,
    SensorConfig,
    SensorHealth,
    SensorState,
    SensorStatus,
    ThrustCurve,
)

# ---- end H2 ----

# --- frames ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    """One decoded frame: its sequence number and its message."""

    seq: int
    message: Message

    @property
    def type(self) -> int:
        return int(self.message.TYPE)


def encode_raw(msg_type: int, seq: int, payload: bytes) -> bytes:
    """Header, payload and CRC (the frame before COBS)."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f'payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}')
    body = struct.pack('<BH', msg_type, seq % SEQ_MODULO) + payload
    return body + struct.pack('<H', crc16_ccitt_false(body))


def stuff(raw: bytes) -> bytes:
    """The bytes on the wire for one raw frame: ``0x00, COBS(raw), 0x00``."""
    return b'\x00' + cobs_encode(raw) + b'\x00'


def encode_payload(message: Message) -> bytes:
    """The payload of ``message`` (scaled, saturated, little-endian)."""
    return struct.pack(message.FORMAT, *message.to_fields())


def encode(message: Message, seq: int) -> bytes:
    """The bytes on the wire for ``message`` with sequence number ``seq`` (mod 2^16)."""
    return stuff(encode_raw(int(message.TYPE), seq, encode_payload(message)))


def decode_raw(raw: bytes) -> Frame:
    """Decode one frame after COBS (header, payload, CRC).

    :raises ProtocolError: kind ``short_frames``, ``crc_errors``, ``unknown_types``,
        ``length_errors`` or ``bad_fields``.
    """
    if len(raw) < HEADER_SIZE + CRC_SIZE:
        raise ProtocolError(
            'short_frames', f'frame of {len(raw)} bytes is shorter than {HEADER_SIZE + CRC_SIZE}'
        )
    body, (crc,) = raw[:-CRC_SIZE], struct.unpack('<H', raw[-CRC_SIZE:])
    if crc16_ccitt_false(body) != crc:
        raise ProtocolError('crc_errors', f'CRC 0x{crc:04X} != 0x{crc16_ccitt_false(body):04X}')
    msg_type, seq = struct.unpack_from('<BH', body)
    cls = MESSAGE_CLASSES.get(msg_type)
    if cls is None:
        raise ProtocolError('unknown_types', f'unknown message type 0x{msg_type:02X}')
    payload = body[HEADER_SIZE:]
    size = PAYLOAD_SIZES[msg_type]
    if len(payload) < size:
        raise ProtocolError(
            'short_frames', f'{cls.__name__} payload of {len(payload)} bytes, {size} expected'
        )
    if len(payload) > size:
        raise ProtocolError(
            'length_errors', f'{cls.__name__} payload of {len(payload)} bytes, {size} expected'
        )
    return Frame(seq, cls.from_fields(struct.unpack(cls.FORMAT, payload)))


def decode(wire: bytes) -> Frame:
    """Decode exactly one frame from its wire bytes (delimiters optional)."""
    return decode_raw(cobs_decode(wire.strip(b'\x00')))


# --- streaming decoder -------------------------------------------------------------------

ERROR_KINDS = (
    'cobs_errors',
    'short_frames',
    'crc_errors',
    'unknown_types',
    'length_errors',
    'bad_fields',
    'overlong_frames',
)


@dataclass(frozen=True)
class DecodeFailure:
    """Bytes that did not become a frame: the counter ``kind`` and how many bytes."""

    kind: str
    nbytes: int
    message: str


@dataclass
class DecoderStats:
    """Counters of :class:`FrameDecoder`.

    ``resyncs`` counts the times bytes were discarded and the decoder restarted at the
    next delimiter (one per :class:`DecodeFailure`); ``bytes_discarded`` the bytes (between
    delimiters, delimiters excluded) that did not become a frame.
    """

    frames: int = 0
    bytes_in: int = 0
    cobs_errors: int = 0
    short_frames: int = 0
    crc_errors: int = 0
    unknown_types: int = 0
    length_errors: int = 0
    bad_fields: int = 0
    overlong_frames: int = 0
    resyncs: int = 0
    bytes_discarded: int = 0

    def errors(self) -> int:
        """All frame errors together."""
        return sum(getattr(self, k) for k in ERROR_KINDS)


class FrameDecoder:
    """Turns arbitrary chunks of the byte stream into frames and counted errors.

    A candidate frame is the bytes between two 0x00 delimiters; an empty one (two
    delimiters in a row, as every frame starts and ends with one) is idle and not
    counted.  A candidate longer than :data:`MAX_ENCODED_FRAME` is discarded as
    ``overlong_frames`` and everything up to the next delimiter with it.
    """

    def __init__(self) -> None:
        self.stats = DecoderStats()
        self._buf = bytearray()
        self._hunting = False  # discarding an overlong candidate until the next 0x00
        self._hunted = 0

    @property
    def buffered(self) -> int:
        """Bytes of an unfinished candidate held (at most :data:`MAX_ENCODED_FRAME`)."""
        return len(self._buf)

    def feed(self, chunk: bytes) -> list[Frame | DecodeFailure]:
        """Consume ``chunk``; return the frames and errors it completed, in order."""
        out: list[Frame | DecodeFailure] = []
        self.stats.bytes_in += len(chunk)
        start = 0
        n = len(chunk)
        while start < n:
            end = chunk.find(b'\x00', start)
            piece = chunk[start : n if end < 0 else end]
            if self._hunting:
                self._hunted += len(piece)
            else:
                self._buf += piece
                if len(self._buf) > MAX_ENCODED_FRAME:
                    self._hunting = True
                    self._hunted = len(self._buf)
                    self._buf.clear()
            if end < 0:
                break
            start = end + 1
            if self._hunting:
                out.append(
                    self._error(
                        'overlong_frames',
                        self._hunted,
                        f'{self._hunted} bytes without a delimiter',
                    )
                )
                self._hunting = False
                self._hunted = 0
            elif self._buf:
                data = bytes(self._buf)
                self._buf.clear()
                try:
                    frame = decode_raw(cobs_decode(data))
                except ProtocolError as exc:
                    out.append(self._error(exc.kind, len(data), str(exc)))
                else:
                    self.stats.frames += 1
                    out.append(frame)
        return out

    def _error(self, kind: str, nbytes: int, message: str) -> DecodeFailure:
        setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        self.stats.resyncs += 1
        self.stats.bytes_discarded += nbytes
        return DecodeFailure(kind, nbytes, message)
