# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Teensy wire protocol's byte layer: CRC-16, COBS and sequence numbers.

``docs/teensy_protocol.md`` (sections 1 and 5) specifies them; :mod:`.messages` and
:mod:`.protocol` build the messages and frames on top; protocol re-exports everything
here.  Pure Python (``binascii``): no rclpy, no pyserial.
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass
import enum

from quadfloat_ros.bridge.errors import ProtocolError

SEQ_MODULO = 1 << 16


# --- CRC and COBS ------------------------------------------------------------------------


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.

    ``binascii.crc_hqx`` is exactly this CRC when started at 0xFFFF; check value
    ``crc16_ccitt_false(b'123456789') == 0x29B1``.
    """
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing (Cheshire and Baker 1999): no 0x00 in the output."""
    out = bytearray()
    block = bytearray()
    full = False  # the last byte completed a 254-byte block (code 0xFF)
    for byte in data:
        full = False
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
                full = True
    if not full:  # canonical: no empty block after a final 0xFF block
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Invert :func:`cobs_encode`.

    :raises ProtocolError: (kind ``cobs_errors``) on a 0x00 or a code past the end.
    """
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ProtocolError('cobs_errors', f'0x00 inside a COBS block at {i}')
        end = i + code
        if end > n:
            raise ProtocolError('cobs_errors', f'COBS code {code} at {i} runs past the end')
        block = data[i + 1 : end]
        if 0 in block:
            raise ProtocolError('cobs_errors', '0x00 inside a COBS block')
        out += block
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


# --- sequence tracking -------------------------------------------------------------------


class SeqEvent(enum.Enum):
    """What one received sequence number means."""

    FIRST = 'first'  # the first frame seen from this peer
    IN_ORDER = 'in_order'
    GAP = 'gap'  # frames were lost (``lost`` of them)
    RESTART = 'restart'  # the peer restarted (a HELLO, or the sequence went back)


@dataclass
class SequenceTracker:
    """Sequence-gap and restart detection for the frames of one peer.

    A HELLO starts a new session: the peer sends one at boot with seq 0, so any HELLO
    re-bases the tracker (``RESTART`` if a session was running).  A sequence number
    behind the expected one (by 1..32768 modulo 2^16) cannot happen on a serial link
    except after a reset whose HELLO was lost, so it also counts as a restart.
    """

    expected: int | None = None
    received: int = 0
    lost: int = 0
    gaps: int = 0
    restarts: int = 0
    last_event: SeqEvent = SeqEvent.FIRST
    last_lost: int = 0

    def observe(self, seq: int, is_hello: bool = False) -> SeqEvent:
        """Account for a frame with sequence number ``seq``; return what it means."""
        self.received += 1
        self.last_lost = 0
        if self.expected is None:
            event = SeqEvent.FIRST
        else:
            delta = (seq - self.expected) % SEQ_MODULO
            if is_hello and not (delta == 0 and seq != 0):
                event = SeqEvent.RESTART
            elif delta == 0:
                event = SeqEvent.IN_ORDER
            elif delta < SEQ_MODULO // 2:
                event = SeqEvent.GAP
                self.gaps += 1
                self.lost += delta
                self.last_lost = delta
            else:
                event = SeqEvent.RESTART
        if event is SeqEvent.RESTART:
            self.restarts += 1
        self.expected = (seq + 1) % SEQ_MODULO
        self.last_event = event
        return event
