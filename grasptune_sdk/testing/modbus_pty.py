"""A Modbus-RTU slave on a pseudo-terminal, and a simulated Jodell gripper to put behind it.

:class:`ModbusPtySlave` opens a pty pair; clients (pymodbus, minimalmodbus, pyserial) open ``.path``
as if it were a USB-RS485 adapter. Frames are RTU: slave id, function code, data, CRC-16 (poly
0xA001, low byte first). Function codes 3 and 4 (read), 6 and 16 (write) are served from a
:class:`RegisterModel`; frames for other slave ids are ignored as on a real bus. Faults:
``silent = True`` (reads, never answers) and ``corrupt_crc = True``.
"""

from __future__ import annotations

import os
import select
import struct
import threading
import time
import tty
from typing import Protocol


def crc16(frame: bytes) -> bytes:
    """Modbus CRC-16, as the two bytes appended to a frame (low byte first)."""
    crc = 0xFFFF
    for byte in frame:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return struct.pack("<H", crc)


class RegisterModel(Protocol):
    def read(self, function: int, address: int, count: int) -> list[int] | None: ...

    def write(self, address: int, values: list[int]) -> bool: ...


def _frame_length(buf: bytes) -> int | None:
    """Length of the request frame at the start of ``buf``, or None if more bytes are needed."""
    if len(buf) < 2:
        return None
    if buf[1] in (3, 4, 6):
        return 8
    if buf[1] == 16:
        return 9 + buf[6] if len(buf) >= 7 else None
    return 4  # unknown function: id, fc, crc -> answered with an exception


class ModbusPtySlave:
    """Serves ``model`` as slave ``slave_id`` on a pseudo-terminal at ``path`` (bounded by ``lifetime_s``)."""

    def __init__(self, model: RegisterModel, slave_id: int = 9, *, lifetime_s: float = 120.0) -> None:
        self.model, self.slave_id = model, slave_id
        self.silent = False
        self.corrupt_crc = False
        self.requests: list[bytes] = []
        self._master, self._slave = os.openpty()
        tty.setraw(self._master)
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._deadline = time.monotonic() + lifetime_s
        self._thread = threading.Thread(target=self._run, daemon=True, name="modbus-pty")
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "ModbusPtySlave":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run(self) -> None:
        buf = b""
        while not self._stop.is_set() and time.monotonic() < self._deadline:
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                buf = b""  # a silent gap ends a frame (RTU's 3.5-character rule, generously)
                continue
            try:
                buf += os.read(self._master, 256)
            except OSError:
                return
            while (n := _frame_length(buf)) is not None and len(buf) >= n:
                frame, buf = buf[:n], buf[n:]
                self._handle(frame)

    def _handle(self, frame: bytes) -> None:
        if crc16(frame[:-2]) != frame[-2:] or frame[0] != self.slave_id:
            return  # bad CRC or another slave: a real device stays quiet
        self.requests.append(frame)
        if self.silent:
            return
        reply = self._reply(frame[1], frame[2:-2])
        body = bytes([self.slave_id]) + reply
        crc = crc16(body)
        os.write(self._master, body + (bytes([crc[0] ^ 0xFF, crc[1]]) if self.corrupt_crc else crc))

    def _reply(self, function: int, data: bytes) -> bytes:
        if function in (3, 4):
            address, count = struct.unpack(">HH", data[:4])
            values = self.model.read(function, address, count)
            if values is None:
                return bytes([function | 0x80, 2])  # illegal data address
            return bytes([function, 2 * count]) + struct.pack(f">{count}H", *values)
        if function == 6:
            address, value = struct.unpack(">HH", data[:4])
            return bytes([function]) + data[:4] if self.model.write(address, [value]) else bytes([0x86, 2])
        if function == 16:
            address, count = struct.unpack(">HH", data[:4])
            values = list(struct.unpack(f">{count}H", data[5:5 + 2 * count]))
            return bytes([function]) + data[:4] if self.model.write(address, values) else bytes([0x90, 2])
        return bytes([function | 0x80, 1])  # illegal function


class FakeJodellModel:
    """Jodell RG/EPG register map (shared/specs/hardware.md 3.3): commands at 1000-1002, status at 2000-2002.

    ``force_high`` says which byte of register 1002 carries force (sources disagree, so it is a knob).
    Position counts 0-255, moving at ``counts_per_s`` scaled by the speed byte; an optional object at
    ``object_count`` stops closing fingers with gOBJ = 2.
    """

    def __init__(self, *, force_high: bool = True, counts_per_s: float = 2000.0, object_count: int | None = None,
                 activation_s: float = 0.05) -> None:
        self.force_high, self.counts_per_s, self.object_count = force_high, counts_per_s, object_count
        self.activation_s = activation_s
        self.holding = {1000: 0, 1001: 0, 1002: 0}
        self.position, self.fault = 0.0, 0
        self.sta, self.obj = 0, 3
        self._activated_at: float | None = None
        self._last = time.monotonic()
        self._lock = threading.Lock()

    @property
    def target(self) -> int:
        return self.holding[1001] >> 8

    @property
    def speed_force(self) -> tuple[int, int]:
        hi, lo = self.holding[1002] >> 8, self.holding[1002] & 0xFF
        return (lo, hi) if self.force_high else (hi, lo)

    def _advance(self) -> None:
        now = time.monotonic()
        dt, self._last = now - self._last, now
        if self._activated_at is not None and now - self._activated_at >= self.activation_s:
            self.sta, self._activated_at = 3, None
        if self.sta != 3 or not self.holding[1000] & 0x08:
            return
        speed, _ = self.speed_force
        step = self.counts_per_s * (0.2 + 0.8 * speed / 255.0) * dt
        target = float(self.target)
        if self.object_count is not None and target > self.object_count >= self.position:
            if self.position + step >= self.object_count:
                self.position, self.obj = float(self.object_count), 2
                return
        if abs(target - self.position) <= step:
            self.position, self.obj = target, 3
        else:
            self.position += step if target > self.position else -step
            self.obj = 0

    def read(self, function: int, address: int, count: int) -> list[int] | None:
        with self._lock:
            self._advance()
            status = {2000: (self.obj << 6) | (self.sta << 4) | (self.holding[1000] & 0x09),
                      2001: (int(round(self.position)) << 8) | self.fault,
                      2002: self.holding[1002]}
            regs = {**self.holding, **status}
            if any(a not in regs for a in range(address, address + count)):
                return None
            return [regs[a] for a in range(address, address + count)]

    def write(self, address: int, values: list[int]) -> bool:
        with self._lock:
            self._advance()
            if any(a not in self.holding for a in range(address, address + len(values))):
                return False
            for a, v in zip(range(address, address + len(values)), values):
                self.holding[a] = v
            action = self.holding[1000]
            if action & 0x01 and self.sta != 3 and self._activated_at is None:
                self.sta, self._activated_at = 1, time.monotonic()
            elif not action & 0x01:
                self.sta, self._activated_at = 0, None
            if action & 0x08:
                self.obj = 0
            return True
