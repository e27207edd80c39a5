"""Gripper ``jodell``: a Jodell RG/EPG parallel gripper over Modbus-RTU (RS-485), through pymodbus.

Register map (three third-party sources agree, shared/specs/hardware.md 3.3): function 16 writes the
command block at 1000 (``[action, position << 8, speed/force pair]``, action 0 clear, 1 activate,
9 activate + go); function 4 (or 3) reads the status block at 2000 (gSTA bits 4-5 and gOBJ bits 6-7
of the low byte, then ``position << 8 | fault``). The sources disagree on which byte of the
speed/force register is force, so :class:`JodellRegisters` makes it a setting, and the position
direction lives in the :class:`GripperCalibration`. Confirm both on the real gripper.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from grasptune_sdk.errors import HardwareError, InvalidInputError, MissingDependencyError
from grasptune_sdk.types import BUILTIN_GRIPPER, GripperSpec

from .base import GripperBase, GripperStatus
from .calibration import JODELL_DEFAULT, GripperCalibration
from .robotiq import load_calibration

ACTION_CLEAR, ACTION_ACTIVATE, ACTION_GO = 0x0000, 0x0001, 0x0009
OBJ_MOVING, OBJ_BLOCKED_OPENING, OBJ_BLOCKED_CLOSING, OBJ_IN_PLACE = 0, 1, 2, 3
JODELL_SPEC = GripperSpec(name="jodell", max_opening_m=JODELL_DEFAULT.width_open_m,
                          pad_width_m=BUILTIN_GRIPPER.pad_width_m, pad_length_m=BUILTIN_GRIPPER.pad_length_m)


@dataclass(frozen=True)
class JodellRegisters:
    """Where the command and status blocks live and how the speed/force register is packed."""

    command_address: int = 0x03E8
    status_address: int = 0x07D0
    status_function: int = 4  # some firmware answers only function 3
    force_in_high_byte: bool = True  # two of three sources; set False for the third's layout

    def __post_init__(self) -> None:
        if self.status_function not in (3, 4):
            raise InvalidInputError("status_function", self.status_function, "3 or 4")

    def pack_speed_force(self, speed: int, force: int) -> int:
        return (force << 8) | speed if self.force_in_high_byte else (speed << 8) | force


def _client_class() -> Any:
    try:
        from pymodbus.client import ModbusSerialClient
    except ImportError:
        raise MissingDependencyError("pymodbus", "hardware", "the jodell gripper") from None
    return ModbusSerialClient


class JodellGripper(GripperBase):
    """A Jodell gripper as Modbus slave ``slave_id`` on serial ``port``; activates on construction."""

    name: ClassVar[str] = "jodell"
    requires: ClassVar[tuple[str, ...]] = ("pymodbus", "serial")

    def __init__(self, port: str, *, slave_id: int = 9, baudrate: int = 115200, timeout_s: float = 0.2,
                 registers: JodellRegisters = JodellRegisters(), calibration: GripperCalibration | str | Path | None = None,
                 spec: GripperSpec | None = None, activate: bool = True, activation_timeout_s: float = 3.0,
                 speed_m_s: float = 0.05) -> None:
        if not 1 <= slave_id <= 247:
            raise InvalidInputError("slave_id", slave_id, "[1, 247]")
        self.port, self.slave_id, self.timeout_s = port, slave_id, timeout_s
        self.registers = registers
        self.calibration = load_calibration(calibration, JODELL_DEFAULT)
        self.spec = spec or GripperSpec(name="jodell", max_opening_m=self.calibration.width_open_m,
                                        pad_width_m=JODELL_SPEC.pad_width_m, pad_length_m=JODELL_SPEC.pad_length_m)
        self.speed_m_s = speed_m_s
        self._lock = threading.Lock()
        self._last_command: tuple[int, int, int] | None = None
        self._requested_count = 0
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)  # failures surface as HardwareError instead
        self._client = _client_class()(port, baudrate=baudrate, timeout=timeout_s, retries=0)
        if not self._client.connect():
            raise HardwareError(f"jodell gripper: cannot open serial port {port} (check the USB-RS485 adapter and "
                                "that your user may open it, e.g. group 'dialout')")
        if activate:
            self.activate(activation_timeout_s)

    # ------------------------------------------------------------------ wire
    def _where(self) -> str:
        return f"jodell gripper (slave {self.slave_id} on {self.port})"

    def _call(self, what: str, fn) -> Any:
        with self._lock:
            try:
                result = fn()
            except Exception as exc:  # pymodbus raises ModbusIOException & co. on timeouts and bad frames
                raise HardwareError(f"{self._where()} not responding: no valid reply to {what} within "
                                    f"{self.timeout_s:g} s ({type(exc).__name__})") from None
        if result.isError():
            raise HardwareError(f"{self._where()} refused {what}: {result}")
        return result

    def _write_command(self, action: int, position: int = 0, speed: int = 0, force: int = 0) -> None:
        values = [action, position << 8, self.registers.pack_speed_force(speed, force)]
        self._call("the command write", lambda: self._client.write_registers(
            self.registers.command_address, values, device_id=self.slave_id))

    def _read_status(self) -> tuple[int, int, int, int]:
        """(gSTA, gOBJ, position count, fault code)."""
        reg = self.registers
        read = self._client.read_input_registers if reg.status_function == 4 else self._client.read_holding_registers
        regs = self._call("the status read", lambda: read(reg.status_address, count=3, device_id=self.slave_id)).registers
        low = regs[0] & 0xFF
        return (low >> 4) & 0x3, (low >> 6) & 0x3, regs[1] >> 8, regs[1] & 0xFF

    # ------------------------------------------------------------------ gripper
    def activate(self, timeout_s: float = 3.0) -> None:
        """Activate unless already active (re-activating would reopen the fingers)."""
        if self.is_active():
            return
        self._write_command(ACTION_CLEAR)
        self._write_command(ACTION_ACTIVATE)
        deadline = time.monotonic() + timeout_s
        while self._read_status()[0] != 3:
            if time.monotonic() > deadline:
                raise HardwareError(f"{self._where()} did not activate within {timeout_s:g} s")
            time.sleep(0.02)

    def is_active(self) -> bool:
        """Whether the gripper reports gSTA = 3 (activated); reading it moves nothing."""
        return self._read_status()[0] == 3

    def move(self, width_m: float, force_n: float, speed_m_s: float | None = None) -> None:
        """Start moving to ``width_m`` with at most ``force_n``; a repeat of the last command is not resent."""
        if not 0.0 <= width_m <= self.spec.max_opening_m + 1e-9:
            raise InvalidInputError("width_m", width_m, f"[0, {self.spec.max_opening_m}] metres")
        cal = self.calibration
        command = (cal.count_for_width(width_m), cal.count_for_speed(speed_m_s or self.speed_m_s), cal.count_for_force(force_n))
        if command == self._last_command:
            return
        self._write_command(ACTION_GO, *command)
        self._last_command, self._requested_count = command, command[0]

    def status(self) -> GripperStatus:
        sta, obj, pos, fault = self._read_status()
        cal = self.calibration
        return GripperStatus(width_m=cal.width_for_count(pos), requested_width_m=cal.width_for_count(self._requested_count),
                             position_count=pos, active=sta == 3, moving=obj == OBJ_MOVING,
                             object_detected=obj in (OBJ_BLOCKED_OPENING, OBJ_BLOCKED_CLOSING),
                             fault=None if fault == 0 else f"fault code 0x{fault:02X} (see the Jodell manual)")


    def close(self) -> None:
        """Close the serial port (safe twice); the fingers keep their last command."""
        client, self._client = getattr(self, "_client", None), None
        if client is not None:
            client.close()
