# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A fault-injecting serial relay between the (emulated) Teensy and the bridge.

:class:`FaultRelay` forwards bytes both ways and, on request, injects the protocol's
link faults (a CRC error, garbage, a short frame, another version's HELLO) or unplugs and
replugs the port behind a stable path.  For tests and drills; pure Python, no rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path
import select
import threading

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.emulator import open_pty

__all__ = ['FaultRelay']


class FaultRelay:
    """Bytes both ways between ``upstream_fd`` and a pty behind ``link``, with faults.

    :param upstream_fd: the Teensy side (e.g. :attr:`Emulator.slave`); not closed here.
    :param link: the device path the bridge opens (a symlink, replaced if it exists).
    """

    def __init__(self, upstream_fd: int, link: Path) -> None:
        self._up = upstream_fd
        os.set_blocking(upstream_fd, False)  # never stall on a Teensy that does not read
        self.link = Path(link)
        self._lock = threading.Lock()
        self._down: int | None = None
        self._down_slave: int | None = None
        self._pending: list[str] = []  # faults to inject into the next frames
        self._carry = b''  # an unfinished candidate frame from upstream
        self.injected: dict[str, int] = {}
        self.plugs = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='fault-relay', daemon=True)
        self.replug()

    # ------------------------------------------------------------------ control
    def start(self) -> FaultRelay:
        """Start forwarding."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop forwarding; remove the link and close the relay's pty."""
        self._stop.set()
        self._thread.join(2.0)
        self.unplug()

    def inject(self, kind: str) -> None:
        """Queue a fault: ``crc``, ``garbage``, ``short`` or ``version``.

        :raises ValueError: naming an unknown kind.
        """
        if kind not in ('crc', 'garbage', 'short', 'version'):
            raise ValueError(f'fault {kind!r}: must be crc, garbage, short or version')
        with self._lock:
            self._pending.append(kind)

    def unplug(self) -> None:
        """The cable is pulled: the device path disappears and the port hangs up."""
        with self._lock:
            if self.link.is_symlink():
                self.link.unlink()
            for fd in (self._down, self._down_slave):
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
            self._down = self._down_slave = None

    def replug(self) -> None:
        """The cable is back: a new pty behind the same device path."""
        self.unplug()
        master, slave, path = open_pty()
        os.set_blocking(master, False)
        with self._lock:
            self._down, self._down_slave = master, slave
            if self.link.is_symlink() or self.link.exists():
                self.link.unlink()
            self.link.symlink_to(path)
            self.plugs += 1

    @property
    def plugged(self) -> bool:
        """Whether the device path exists."""
        return self._down is not None

    # ------------------------------------------------------------------ forwarding
    def _count(self, kind: str) -> None:
        self.injected[kind] = self.injected.get(kind, 0) + 1

    def _faulted(self, data: bytes) -> bytes:
        """Apply the pending faults to whole frames of ``data`` (upstream bytes)."""
        if not self._pending:
            return data
        data = self._carry + data
        cut = data.rfind(b'\x00')
        if cut < 0:
            self._carry = data
            return b''
        head, self._carry = data[: cut + 1], data[cut + 1 :]
        out = bytearray()
        for piece in head.split(b'\x00')[:-1]:
            if piece and self._pending:
                piece = self._apply(piece, out)
            out += piece + b'\x00'
        return bytes(out)

    def _apply(self, piece: bytes, out: bytearray) -> bytes:
        kind = self._pending[0]
        if kind == 'crc':
            try:
                raw = bytearray(p.cobs_decode(piece))
            except p.ProtocolError:
                return piece
            if raw[0] != p.MsgType.IMU:
                return piece
            raw[10] ^= 0x04  # inside the quaternion: only the CRC can tell
            piece = p.cobs_encode(bytes(raw))
        elif kind == 'garbage':
            out += b'\x00' + bytes(range(0x41, 0x41 + 23)) + b'\x00'
        elif kind == 'short':
            out += b'\x00\x02\x05\x00'
        elif kind == 'version':
            out += p.encode(p.Hello(protocol_version=p.PROTOCOL_VERSION + 1), 0)
        self._pending.pop(0)
        self._count(kind)
        return piece

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                down = self._down
            fds = [self._up] + ([down] if down is not None else [])
            try:
                ready, _, _ = select.select(fds, [], [], 0.05)
            except (OSError, ValueError):
                continue  # the downstream fd was closed under us (unplug)
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    data = b''  # EIO: nobody on the other side
                if not data:
                    continue
                if fd == self._up:
                    with self._lock:
                        data = self._faulted(data)
                        target = self._down
                    if target is not None and data:
                        try:
                            os.write(target, data)
                        except OSError:
                            pass  # not read (no bridge): lost, as on a USB port
                else:
                    try:
                        os.write(self._up, data)
                    except OSError:
                        pass
