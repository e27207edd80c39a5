"""RTDE wire format (UR's Real-Time Data Exchange, port 30004), as a test double needs it.

Every packet is ``uint16 size`` (including the 3 header bytes), ``uint8 type``, then the payload,
all big-endian. Variable types follow UR's RTDE guide; the table covers every name ur_rtde 1.6.5
requests from its receive and control interfaces (see ``shared/specs/hardware.md`` section 2.8).
"""

from __future__ import annotations

import re
import socket
import struct
from dataclasses import dataclass

REQUEST_PROTOCOL_VERSION = ord("V")
GET_URCONTROL_VERSION = ord("v")
TEXT_MESSAGE = ord("M")
DATA_PACKAGE = ord("U")
CONTROL_PACKAGE_SETUP_OUTPUTS = ord("O")
CONTROL_PACKAGE_SETUP_INPUTS = ord("I")
CONTROL_PACKAGE_START = ord("S")
CONTROL_PACKAGE_PAUSE = ord("P")

HEADER = struct.Struct(">HB")

# struct letters for each RTDE type name
TYPE_FORMATS = {
    "BOOL": "?", "UINT8": "B", "UINT32": "I", "UINT64": "Q", "INT32": "i", "DOUBLE": "d",
    "VECTOR3D": "3d", "VECTOR6D": "6d", "VECTOR6INT32": "6i", "VECTOR6UINT32": "6I",
}

_VECTOR6D = (
    "target_q target_qd target_qdd target_current target_moment actual_q actual_qd actual_current "
    "joint_control_output actual_TCP_pose actual_TCP_speed actual_TCP_force target_TCP_pose target_TCP_speed "
    "joint_temperatures actual_joint_voltage ft_raw_wrench payload_inertia external_force_torque"
)
_DOUBLE = (
    "timestamp actual_execution_time speed_scaling target_speed_fraction actual_momentum actual_main_voltage "
    "actual_robot_voltage actual_robot_current standard_analog_input0 standard_analog_input1 "
    "standard_analog_output0 standard_analog_output1 payload tool_analog_input0 tool_analog_input1 "
    "tool_output_current tool_temperature speed_slider_fraction"
)
VARIABLE_TYPES: dict[str, str] = {
    **{n: "VECTOR6D" for n in _VECTOR6D.split()},
    **{n: "DOUBLE" for n in _DOUBLE.split()},
    "actual_tool_accelerometer": "VECTOR3D", "payload_cog": "VECTOR3D",
    "actual_digital_input_bits": "UINT64", "actual_digital_output_bits": "UINT64",
    "robot_mode": "INT32", "safety_mode": "INT32", "joint_mode": "VECTOR6INT32",
    "runtime_state": "UINT32", "robot_status_bits": "UINT32", "safety_status_bits": "UINT32",
    "speed_slider_mask": "UINT32", "standard_digital_output_mask": "UINT8", "standard_digital_output": "UINT8",
    "configurable_digital_output_mask": "UINT8", "configurable_digital_output": "UINT8",
    "tool_digital_output_mask": "UINT8", "tool_digital_output": "UINT8",
    "standard_analog_output_mask": "UINT8", "standard_analog_output_type": "UINT8",
    "output_bit_registers0_to_31": "UINT32", "output_bit_registers32_to_63": "UINT32",
    "input_bit_registers0_to_31": "UINT32", "input_bit_registers32_to_63": "UINT32",
}
_REGISTER = re.compile(r"^(input|output)_(int|double|bit)_register_(\d+)$")


def variable_type(name: str) -> str | None:
    """RTDE type name of ``name``, or None when a real controller would answer NOT_FOUND."""
    if name in VARIABLE_TYPES:
        return VARIABLE_TYPES[name]
    m = _REGISTER.match(name)
    if m:
        return {"int": "INT32", "double": "DOUBLE", "bit": "BOOL"}[m.group(2)]
    return None


@dataclass(frozen=True)
class Recipe:
    """One output or input recipe: its id, ordered names and the struct that packs their values."""

    recipe_id: int
    names: tuple[str, ...]
    types: tuple[str, ...]

    @property
    def fmt(self) -> struct.Struct:
        return struct.Struct(">" + "".join(TYPE_FORMATS[t] for t in self.types))

    def unpack(self, payload: bytes) -> dict[str, object]:
        flat = self.fmt.unpack(payload)
        out: dict[str, object] = {}
        i = 0
        for name, typ in zip(self.names, self.types):
            width = int(TYPE_FORMATS[typ][0]) if TYPE_FORMATS[typ][0].isdigit() else 1
            out[name] = flat[i] if width == 1 else list(flat[i:i + width])
            i += width
        return out

    def pack(self, values: dict[str, object]) -> bytes:
        flat: list[object] = []
        for name in self.names:
            v = values[name]
            flat.extend(v if isinstance(v, (list, tuple)) else [v])
        return self.fmt.pack(*flat)


def packet(ptype: int, payload: bytes = b"") -> bytes:
    """Frame ``payload`` as an RTDE packet of type ``ptype``."""
    return HEADER.pack(len(payload) + HEADER.size, ptype) + payload


def recv_exact(sock: socket.socket, n: int) -> bytes:
    """Read exactly ``n`` bytes; raises ConnectionError when the peer closes first."""
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("peer closed")
        buf += chunk
    return bytes(buf)


def read_packet(sock: socket.socket) -> tuple[int, bytes]:
    """One packet from ``sock`` as ``(type, payload)``."""
    size, ptype = HEADER.unpack(recv_exact(sock, HEADER.size))
    return ptype, recv_exact(sock, size - HEADER.size)


def split_names(payload: bytes) -> tuple[str, ...]:
    """Comma-separated variable names; ur_rtde leaves a trailing comma, so empty items are dropped."""
    return tuple(n for n in payload.decode("ascii", "replace").split(",") if n)
