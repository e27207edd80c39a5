"""Gripper ``robotiq``: a Robotiq 2F-85 through the Robotiq URCap's ASCII socket (port 63352 on the UR).

Protocol (shared/specs/hardware.md section 3.1): one ``\\n``-terminated request per line;
``SET <VAR> <n> [...]`` answers exactly ``ack``, ``GET <VAR>`` answers ``<VAR> <n>``. Positions are
0-255 counts (0 open, 255 closed) mapped to metres by a :class:`GripperCalibration`. Every request
has a deadline: a gripper that does not answer raises :class:`~grasptune_sdk.errors.HardwareError`
naming what it did not answer.
"""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path
from typing import ClassVar

from grasptune_sdk.errors import HardwareError, InvalidInputError
from grasptune_sdk.types import ROBOTIQ_2F85_GRIPPER, GripperSpec

from .base import GripperBase, GripperStatus
from .calibration import ROBOTIQ_2F85, GripperCalibration

FAULTS = {0x05: "action delayed (activate first)", 0x07: "activation bit not set", 0x08: "over temperature",
          0x09: "no communication for 1 s", 0x0A: "under minimum voltage", 0x0B: "automatic release in progress",
          0x0C: "internal fault", 0x0D: "activation fault", 0x0E: "overcurrent", 0x0F: "automatic release completed"}
OBJ_MOVING, OBJ_CONTACT_OPENING, OBJ_CONTACT_CLOSING, OBJ_AT_TARGET = 0, 1, 2, 3
STA_ACTIVE = 3
ROBOTIQ_2F85_SPEC = ROBOTIQ_2F85_GRIPPER


def load_calibration(calibration: GripperCalibration | str | Path | None, default: GripperCalibration) -> GripperCalibration:
    if calibration is None:
        return default
    if isinstance(calibration, GripperCalibration):
        return calibration
    return GripperCalibration.from_json(calibration)


class RobotiqGripper(GripperBase):
    """A 2F-85 on ``host:port``. Connects and (unless already active) activates on construction."""

    name: ClassVar[str] = "robotiq"
    requires: ClassVar[tuple[str, ...]] = ()

    def __init__(self, host: str, port: int = 63352, *, timeout_s: float = 0.5,
                 calibration: GripperCalibration | str | Path | None = None, spec: GripperSpec | None = None,
                 activate: bool = True, activation_timeout_s: float = 5.0, speed_m_s: float = 0.05) -> None:
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self.calibration = load_calibration(calibration, ROBOTIQ_2F85)
        self.spec = spec or ROBOTIQ_2F85_SPEC
        self.speed_m_s = speed_m_s
        self._lock = threading.Lock()
        self._last_command: tuple[int, int, int] | None = None
        self._requested_count = 0
        try:
            self._sock = socket.create_connection((host, port), timeout=timeout_s)
        except OSError as exc:
            raise HardwareError(f"robotiq gripper at {host}:{port}: cannot connect ({exc}); is the Robotiq URCap "
                                "installed and the robot on?") from None
        self._sock.settimeout(timeout_s)
        if activate:
            self.activate(activation_timeout_s)

    # ------------------------------------------------------------------ wire
    def _request(self, line: str) -> str:
        with self._lock:
            try:
                self._sock.sendall((line + "\n").encode("ascii"))
                reply = self._sock.recv(1024)
            except socket.timeout:
                raise HardwareError(f"robotiq gripper at {self.host}:{self.port} not responding: no reply to "
                                    f"{line!r} within {self.timeout_s:g} s") from None
            except OSError as exc:
                raise HardwareError(f"robotiq gripper at {self.host}:{self.port}: connection lost ({exc})") from None
        if not reply:
            raise HardwareError(f"robotiq gripper at {self.host}:{self.port} closed the connection")
        return reply.decode("ascii", "replace").strip()

    def _set(self, **values: int) -> None:
        line = "SET " + " ".join(f"{k} {int(v)}" for k, v in values.items())
        reply = self._request(line)
        if reply != "ack":
            raise HardwareError(f"robotiq gripper refused {line!r}: {reply!r}")

    def _get(self, var: str) -> int:
        reply = self._request(f"GET {var}")
        parts = reply.split()
        if len(parts) != 2 or parts[0] != var:
            raise HardwareError(f"robotiq gripper answered {reply!r} to 'GET {var}'")
        return int(parts[1])

    # ------------------------------------------------------------------ gripper
    def activate(self, timeout_s: float = 5.0) -> None:
        """Reset and activate, unless already active (resetting would drop a held object)."""
        if self.is_active():
            return
        self._set(ACT=0)
        self._set(ATR=0)
        self._set(ACT=1)
        deadline = time.monotonic() + timeout_s
        while self._get("STA") != STA_ACTIVE:
            if time.monotonic() > deadline:
                raise HardwareError(f"robotiq gripper did not activate within {timeout_s:g} s (fault "
                                    f"{self._fault_text(self._get('FLT'))})")
            time.sleep(0.02)

    def is_active(self) -> bool:
        """Whether the gripper reports itself activated (``STA 3``); reading it moves nothing."""
        return self._get("STA") == STA_ACTIVE

    def move(self, width_m: float, force_n: float, speed_m_s: float | None = None) -> None:
        """Start moving to ``width_m`` with at most ``force_n``; a repeat of the last command is not resent."""
        if not 0.0 <= width_m <= self.spec.max_opening_m + 1e-9:
            raise InvalidInputError("width_m", width_m, f"[0, {self.spec.max_opening_m}] metres")
        cal = self.calibration
        command = (cal.count_for_width(width_m), cal.count_for_speed(speed_m_s or self.speed_m_s), cal.count_for_force(force_n))
        if command == self._last_command:
            return
        pos, spe, force = command
        self._set(POS=pos, SPE=spe, FOR=force, GTO=1)
        self._last_command, self._requested_count = command, pos

    def status(self) -> GripperStatus:
        """Poll position, object detection and fault (three round trips)."""
        pos, obj, flt = self._get("POS"), self._get("OBJ"), self._get("FLT")
        cal = self.calibration
        return GripperStatus(width_m=cal.width_for_count(pos), requested_width_m=cal.width_for_count(self._requested_count),
                             position_count=pos, active=flt not in (0x05, 0x07), moving=obj == OBJ_MOVING,
                             object_detected=obj in (OBJ_CONTACT_OPENING, OBJ_CONTACT_CLOSING),
                             fault=None if flt == 0 else self._fault_text(flt))


    @staticmethod
    def _fault_text(code: int) -> str:
        return f"0x{code:02X} {FAULTS.get(code, 'unknown fault')}"

    def close(self) -> None:
        """Close the socket (safe twice). The fingers keep their last command, so a held object stays held."""
        sock, self._sock = getattr(self, "_sock", None), None
        if sock is not None:
            sock.close()
