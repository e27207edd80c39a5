"""The robot behind :class:`~grasptune_sdk.testing.rtde_server.FakeURController`.

It holds the RTDE output variables, applies the input registers that ur_rtde writes, and emulates
the register handshake of ur_rtde's uploaded control script (``rtde_control.script`` in 1.6.5):
``output_int_register_0`` is 1 when ready for a command and 2 when a command is done; the client
writes the command id to ``input_int_register_0`` and clears it with 0. "Realtime" commands
(servoL, speedL, ...) never signal done. Motion is integrated lazily each time a snapshot is taken,
so no simulation thread runs. Every command that arrives is recorded with its values.
"""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp  # imported up front: a lazy import stalls the stream

from .rtde_wire import TYPE_FORMATS, variable_type

READY, DONE = 1, 2
RUNNING_PLAYING, RUNTIME_STOPPED = 2, 1
PROTECTIVE_STOP_BIT = 1 << 2
EMERGENCY_STOP_BIT = 1 << 7

COMMAND_NAMES = {
    1: "moveJ", 3: "moveL", 9: "speedJ", 10: "speedL", 11: "servoJ", 15: "speedStop", 16: "servoStop",
    24: "servoL", 29: "setTcp", 31: "triggerProtectiveStop", 33: "stopL", 34: "stopJ", 35: "setWatchdog",
    39: "poseTrans", 255: "stopScript",
}
# the script's main loop processes these and signals READY, never DONE; ur_rtde returns at once
REALTIME_COMMANDS = frozenset({6, 9, 10, 11, 24, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71})


@dataclass(frozen=True)
class CommandRecord:
    """One command as the fake controller received it: id, name, the doubles and extra ints of its recipe."""

    cmd: int
    name: str
    doubles: tuple[float, ...]
    ints: tuple[int, ...]
    time_s: float


@dataclass
class _Motion:
    start_pose: np.ndarray
    target_pose: np.ndarray
    start_s: float
    duration_s: float


def _default_value(name: str) -> object:
    typ = variable_type(name) or "DOUBLE"
    fmt = TYPE_FORMATS[typ]
    zero = 0.0 if fmt[-1] == "d" else (False if fmt == "?" else 0)
    return [zero] * int(fmt[0]) if fmt[0].isdigit() else zero


def _interpolate(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """UR pose ``[x, y, z, rx, ry, rz]`` a fraction ``s`` of the way from a to b (slerp on rotation)."""
    rots = Rotation.from_rotvec(np.stack([a[3:], b[3:]]))
    rot = Slerp([0.0, 1.0], rots)([s])[0]
    return np.concatenate([a[:3] + s * (b[:3] - a[:3]), rot.as_rotvec()])


@dataclass
class FakeURRobot:
    """Shared robot state for every client session; all methods are thread-safe."""

    tcp_pose: list[float] = field(default_factory=lambda: [0.30, -0.10, 0.40, math.pi, 0.0, 0.0])
    controller_version: tuple[int, int, int, int] = (5, 15, 0, 0)

    def __post_init__(self) -> None:
        self._lock = threading.RLock()
        self._t0 = time.monotonic()
        self._frozen_timestamp: float | None = None
        self._values: dict[str, object] = {
            "robot_mode": 7, "safety_mode": 1, "runtime_state": RUNTIME_STOPPED,
            "robot_status_bits": 0b1, "safety_status_bits": 0b1, "speed_scaling": 1.0,
            "target_speed_fraction": 1.0, "actual_TCP_pose": list(self.tcp_pose),
            "target_TCP_pose": list(self.tcp_pose), "output_int_register_0": 0, "output_int_register_2": -1,
        }
        self._inputs: dict[str, object] = {}
        self._motion: _Motion | None = None
        self._async_writes = 0
        self._async_op_id = 0
        self._blocking_move = False
        self._executing = False
        self._watchdog_hz: float | None = None
        self._last_input_s = time.monotonic()
        self.commands: list[CommandRecord] = []
        self.trace_inputs = bool(os.environ.get("GRASPTUNE_FAKE_UR_TRACE"))
        self.events: list[str] = []
        self.scripts: list[str] = []

    # ---------------------------------------------------------------- state the server streams
    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def snapshot(self, names: tuple[str, ...]) -> dict[str, object]:
        """Current values of ``names`` after advancing motion to now."""
        with self._lock:
            self._advance()
            ts = self.now_s() if self._frozen_timestamp is None else self._frozen_timestamp
            self._values["timestamp"] = ts
            return {n: self._values.get(n, self._inputs.get(n, _default_value(n))) for n in names}

    def get(self, name: str) -> object:
        with self._lock:
            self._advance()
            return self._values.get(name, _default_value(name))

    def set(self, **values: object) -> float:
        """Overwrite output variables, e.g. ``set(robot_mode=5)`` or ``set(speed_scaling=0.0)``; returns the time.

        ``runtime_state=1`` also stops the emulated control script, as a pendant stop would."""
        with self._lock:
            if values.get("runtime_state") == RUNTIME_STOPPED:
                self._stop_program()
            self._values.update(values)
            return self.now_s()

    def _advance(self) -> None:
        m = self._motion
        if m is not None:
            s = 1.0 if m.duration_s <= 0 else min(1.0, (time.monotonic() - m.start_s) / m.duration_s)
            self._set_pose(_interpolate(m.start_pose, m.target_pose, s))
            if s >= 1.0:
                self._finish_motion()

    @property
    def watchdog_period_s(self) -> float | None:
        """1 / the frequency set with setWatchdog, while the script runs; None when unarmed."""
        hz = self._watchdog_hz
        return 1.0 / hz if hz and self.program_running else None

    def input_silence(self) -> None:
        """The session owning ``input_int_register_0`` saw no bytes for a watchdog period.

        Called from the socket reader after a select() timeout, so a starved fake process never
        fires the watchdog falsely: queued packets make select() return first."""
        with self._lock:
            period = self.watchdog_period_s
            if period is not None and time.monotonic() - self._last_input_s > period:
                self.events.append(f"watchdog expired at {self.now_s():.3f} s")
                self._stop_program()

    def _set_pose(self, pose: np.ndarray) -> None:
        self._values["actual_TCP_pose"] = [float(v) for v in pose]
        self._values["target_TCP_pose"] = [float(v) for v in pose]

    def _finish_motion(self) -> None:
        self._motion = None
        self._write_async_progress(-1)
        if self._blocking_move and self.program_running:
            self._values["output_int_register_0"] = DONE  # a blocking moveL has arrived
        self._blocking_move = False

    def _write_async_progress(self, value: int) -> None:
        """output_int_register_2 as the script encodes it: op id bits 24-30, write count 16-23,
        bit 15 set while an async operation runs with its progress in bits 0-14."""
        self._async_writes = (self._async_writes + 1) % 128
        if value == 0:
            self._async_op_id = (self._async_op_id + 1) % 128
        reg = self._async_writes * 65536 + self._async_op_id * 16777216
        if value >= 0:
            reg += min(value, 32767) + 32768
        self._values["output_int_register_2"] = reg

    # ---------------------------------------------------------------- faults and program state
    @property
    def program_running(self) -> bool:
        return self._values["runtime_state"] == RUNNING_PLAYING

    def freeze_timestamp(self, frozen: bool = True) -> float:
        """Stale-data fault: data keeps streaming but ``timestamp`` stops advancing. Returns the fake's time."""
        with self._lock:
            self._frozen_timestamp = self.now_s() if frozen else None
            return self.now_s()

    def reset_faults(self) -> None:
        """Back to a healthy, running robot (modes, safety, speed scaling, live timestamp); the script
        state is left as it is."""
        with self._lock:
            self._frozen_timestamp = None
            self._values.update(robot_mode=7, safety_mode=1, safety_status_bits=1, speed_scaling=1.0,
                                target_speed_fraction=1.0)

    def clear_records(self) -> None:
        """Forget recorded commands and events (tests sharing one controller)."""
        with self._lock:
            self.commands.clear()
            self.events.clear()

    def protective_stop(self, stop_program: bool = True) -> float:
        """Protective stop: safety mode 3, status bit 2, motion halts; the control script stops too
        (``stop_program=False`` keeps it running, to see which commands still arrive). Returns the fake's time."""
        with self._lock:
            self._advance()
            self._motion = None
            self._values["safety_mode"] = 3
            self._values["safety_status_bits"] = PROTECTIVE_STOP_BIT
            self.events.append("protective stop")
            if stop_program:
                self._stop_program()
            return self.now_s()

    def script_received(self, script: str) -> None:
        """A complete control script arrived on port 30003: the program starts and reports ready."""
        with self._lock:
            self.scripts.append(script)
            self._values["runtime_state"] = RUNNING_PLAYING
            self._values["robot_status_bits"] = 0b11
            self._values["output_int_register_0"] = READY
            self._watchdog_hz = None
            self._executing = False  # a fresh program has no command in progress
            self._last_input_s = time.monotonic()

    def _stop_program(self) -> None:
        self._values["runtime_state"] = RUNTIME_STOPPED
        self._values["robot_status_bits"] = 0b1
        self._values["output_int_register_0"] = 0
        self._motion = None
        self._blocking_move = False
        self._watchdog_hz = None

    # ---------------------------------------------------------------- inputs from clients
    def on_input(self, values: dict[str, object]) -> None:
        """Apply one input data package (the fields of the client's recipe)."""
        with self._lock:
            self._advance()
            self._inputs.update(values)
            if "input_int_register_0" not in values or not self.program_running:
                return
            self._last_input_s = time.monotonic()  # what rtde_set_watchdog("input_int_register_0") watches
            cmd = int(values["input_int_register_0"])  # type: ignore[arg-type]
            if self.trace_inputs:
                self.events.append(f"in {self.now_s():.4f} cmd {cmd} out0 {self._values['output_int_register_0']}")
            if cmd == 0:
                self._executing = False
                if not self._blocking_move:
                    self._values["output_int_register_0"] = READY
                return
            if cmd not in REALTIME_COMMANDS:
                if self._executing:  # the script runs a regular command once until cleared
                    return
                self._executing = True
            self._record(cmd, values)
            self._execute(cmd, values)

    def _record(self, cmd: int, values: dict[str, object]) -> None:
        def regs(kind: str) -> list[tuple[int, object]]:
            prefix = f"input_{kind}_register_"
            return sorted((int(k[len(prefix):]), v) for k, v in values.items() if k.startswith(prefix))

        doubles = tuple(float(v) for _, v in regs("double"))  # type: ignore[arg-type]
        ints = tuple(int(v) for i, v in regs("int") if i > 0)  # type: ignore[call-overload]
        self.commands.append(CommandRecord(cmd, COMMAND_NAMES.get(cmd, f"cmd_{cmd}"), doubles, ints, self.now_s()))

    def _execute(self, cmd: int, values: dict[str, object]) -> None:
        d = [float(values.get(f"input_double_register_{i}", 0.0)) for i in range(8)]  # type: ignore[arg-type]
        if cmd == 3:  # moveL: pose, speed, acceleration; int1 = async
            self._kill_async_move()
            self._start_motion(np.array(d[:6]), speed_m_s=d[6])
            if int(values.get("input_int_register_1", 0)):  # type: ignore[call-overload]
                self._write_async_progress(0)
                self._values["output_int_register_0"] = DONE
            else:
                self._blocking_move = True  # DONE is signalled when the motion arrives
            return
        if cmd == 24:  # servoL: the fake tracks the setpoint exactly
            self._motion = None
            self._set_pose(np.array(d[:6]))
            return
        if cmd in REALTIME_COMMANDS:
            return
        if cmd in (15, 16, 33, 34):  # speedStop, servoStop, stopL, stopJ
            self._kill_async_move()
        elif cmd == 35:
            self._watchdog_hz = d[0] if d[0] > 0 else None
        elif cmd == 31:
            self.protective_stop(stop_program=False)
            return
        elif cmd == 255:
            self._stop_program()
            return
        self._values["output_int_register_0"] = DONE

    def _kill_async_move(self) -> None:
        if self._motion is not None:
            self._motion = None
            self._write_async_progress(-1)

    def _start_motion(self, target: np.ndarray, speed_m_s: float) -> None:
        start = np.array(self._values["actual_TCP_pose"], dtype=np.float64)
        dist = float(np.linalg.norm(target[:3] - start[:3]))
        self._motion = _Motion(start, target, time.monotonic(), dist / max(speed_m_s, 1e-6))
