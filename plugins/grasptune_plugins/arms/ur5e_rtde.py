"""Arm ``ur5e-rtde``: a UR5e driven over RTDE with SDU's ur_rtde (``pip install 'grasptune[hardware]'``).

Frames: every pose is ``T_base_tcp`` (4x4, metres, robot base frame) of the canonical TCP of
:mod:`grasptune_sdk.geometry`; the controller's active TCP must be that frame, either configured on
the pendant or passed as ``tcp_offset_ur`` (``[x, y, z, rx, ry, rz]`` of the TCP in the flange frame,
sent with ``setTcp``).

Commands. ``command_mode="servo"`` (default) posts each 10 Hz target to a 125 Hz interpolating
servoL stream limited to the paper's 0.012 m/s and 0.015 m/s^2 (see :mod:`.ur_servo` for why);
``command_mode="movel"`` instead sends one asynchronous ``moveL(target, 0.012, 0.015)`` per command,
which each new command restarts from the current state (start-stop motion). ``move_free`` is an
asynchronous moveL polled to arrival under a deadline, because a blocking moveL hangs for more than
40 s when the robot disappears.

Safety. Every inner tick and every :meth:`state` call checks connection, stale timestamps, stops,
safety/robot mode, the control script and speed scaling; the first fault is latched, streaming ends
and servoStop/stopL are sent within one inner tick. A latched fault makes every motion command raise
:class:`~grasptune_sdk.errors.HardwareError` until :meth:`acknowledge_fault`. The controller's RTDE
watchdog (``watchdog_hz``) stops the script if this process dies or the network drops; a stalled
control loop (no ``sync``/``servo_tcp`` for 3 periods) ends streaming on our side.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any, ClassVar

import numpy as np

from grasptune_sdk.errors import HardwareError, InvalidInputError
from grasptune_sdk.geometry import is_rotation, pose_from_ur, pose_to_ur
from grasptune_sdk.types import BUILTIN_GRIPPER, ActionScale, ArmState, GripperSpec

from .ur_connect import RTDE_PORT, SCRIPT_PORT, call_bounded, import_ur_rtde, probe_controller, release_interfaces
from .ur_faults import RECEIVE_VARIABLES, StalenessMonitor, control_fault, receive_fault
from .ur_motion import wait_for_arrival
from .ur_servo import ServoLimits, ServoStreamer

# how long a refused servoL waits for the receive side to name its cause (25 RTDE frames at 500 Hz)
REFUSAL_CAUSE_WAIT_S = 0.05

# Paper, Deployment: 2.5 mm and 1 deg per unit action; per-command limits 3 mm and 2 deg.
UR5E_ACTION_SCALE = ActionScale(x_m=0.0025, y_m=0.0025, z_m=0.0025, yaw_rad=math.radians(1.0),
                                max_translation_norm_m=0.003, max_yaw_norm_rad=math.radians(2.0))
COMMAND_MODES = ("servo", "movel")


class UR5eRTDEArm:
    """A UR5e over RTDE. Construct to connect (bounded by ``connect_timeout_s``), ``close()`` to stop and release.

    The arm owns ``gripper`` (any :class:`~grasptune_plugins.grippers.base.ParallelGripper`) and closes it.
    """

    name: ClassVar[str] = "ur5e-rtde"
    resources: ClassVar[tuple[str, ...]] = ("gripper",)  # a connected gripper object, when the cell has one
    requires: ClassVar[tuple[str, ...]] = ("rtde_control", "rtde_receive")
    action_scale: ActionScale = UR5E_ACTION_SCALE
    control_period_s: float = 0.1

    def __init__(self, robot_ip: str, *, gripper: Any = None, gripper_spec: GripperSpec | None = None,
                 command_mode: str = "servo", limits: ServoLimits = ServoLimits(), servo_rate_hz: float = 125.0,
                 servo_lookahead_s: float = 0.1, servo_gain: float = 300.0, move_speed_m_s: float = 0.05,
                 move_accel_m_s2: float = 0.25, move_timeout_s: float = 60.0, stop_decel_m_s2: float = 2.0,
                 tcp_offset_ur: list[float] | None = None, watchdog_hz: float | None = 5.0,
                 connect_timeout_s: float = 2.0, command_timeout_s: float = 0.5, stale_after_s: float = 0.05,
                 max_target_distance_m: float = 0.2, rtde_port: int = RTDE_PORT, script_port: int = SCRIPT_PORT,
                 dashboard_port: int = 29999) -> None:
        if command_mode not in COMMAND_MODES:
            raise InvalidInputError("command_mode", command_mode, " or ".join(COMMAND_MODES))
        if (rtde_port, script_port) != (RTDE_PORT, SCRIPT_PORT):
            raise InvalidInputError("rtde_port/script_port", (rtde_port, script_port),
                                    f"({RTDE_PORT}, {SCRIPT_PORT}): ur_rtde 1.6.5 hard-codes them")
        if not 0.03 <= servo_lookahead_s <= 0.2:
            raise InvalidInputError("servo_lookahead_s", servo_lookahead_s, "[0.03, 0.2] s (UR servoj range)")
        if not 100.0 <= servo_gain <= 2000.0:
            raise InvalidInputError("servo_gain", servo_gain, "[100, 2000] (UR servoj range)")
        self.robot_ip = robot_ip
        self.command_mode = command_mode
        self.gripper = gripper
        self.gripper_spec = gripper_spec or getattr(gripper, "spec", None) or BUILTIN_GRIPPER
        self.servo_period_s = 1.0 / servo_rate_hz
        self.servo_lookahead_s, self.servo_gain = servo_lookahead_s, servo_gain
        self.limits = limits
        self.scripted_speed_m_s = limits.speed_m_s  # the Refiner paces approach and lift to this
        self.move_speed_m_s, self.move_accel_m_s2 = move_speed_m_s, move_accel_m_s2
        self.move_timeout_s, self.stop_decel_m_s2 = move_timeout_s, stop_decel_m_s2
        self.command_timeout_s = command_timeout_s
        self.max_target_distance_m = max_target_distance_m
        self.overruns = 0  # sync() calls that found the period already over
        self._fault: str | None = None
        self._closed = False
        self._ctrl_lock = threading.Lock()
        self._next_tick = time.monotonic()
        self._staleness = StalenessMonitor(stale_after_s)
        self._recv, self._ctrl = self._connect(connect_timeout_s, dashboard_port)
        try:
            if tcp_offset_ur is not None:
                self._command("setTcp", lambda c: c.setTcp([float(v) for v in tcp_offset_ur]))
            if watchdog_hz:
                self._command("setWatchdog", lambda c: c.setWatchdog(float(watchdog_hz)))
        except HardwareError:
            self._disconnect()
            raise
        self._streamer = ServoStreamer(self.servo_period_s, limits, self._send_servo, self._live_fault, self._trip,
                                       heartbeat_timeout_s=3 * self.control_period_s, idle=self._keepalive)

    # ------------------------------------------------------------------ connection
    def _connect(self, timeout_s: float, dashboard_port: int) -> tuple[Any, Any]:
        rtde_receive, rtde_control = import_ur_rtde()
        probe_controller(self.robot_ip, timeout_s, control=True, dashboard_port=dashboard_port)
        try:
            recv = rtde_receive.RTDEReceiveInterface(self.robot_ip, -1.0, RECEIVE_VARIABLES)
        except (RuntimeError, ValueError) as exc:
            raise HardwareError(f"RTDE receive interface at {self.robot_ip}: {exc}") from None
        try:
            ctrl = rtde_control.RTDEControlInterface(self.robot_ip)
        except (RuntimeError, ValueError) as exc:  # e.g. remote control off, script not starting within 5 s
            recv = release_interfaces(recv)[0]
            raise HardwareError(f"RTDE control interface at {self.robot_ip}: {exc}") from None
        return recv, ctrl

    def _can_command(self) -> bool:
        # ur_rtde hangs in non-realtime commands once the link is gone: only call it while connected
        return not self._closed and self._recv.isConnected() and self._ctrl.isConnected()

    def _command(self, what: str, fn) -> Any:
        """One control-interface call, serialised and bounded; HardwareError on a hang or a False return."""
        if not self._ctrl_lock.acquire(timeout=self.command_timeout_s):
            raise HardwareError(f"{what}: control interface busy for {self.command_timeout_s:g} s")
        try:
            result = call_bounded(lambda: fn(self._ctrl), self.command_timeout_s, what)
        finally:
            self._ctrl_lock.release()
        if result is False:
            raise HardwareError(f"{what} returned False: {self._live_fault() or 'the controller refused it'}")
        return result

    # ------------------------------------------------------------------ faults
    def _live_fault(self) -> str | None:
        reason = receive_fault(self._recv, self._staleness, self.robot_ip)
        return reason or control_fault(self._ctrl, self._recv, self.robot_ip)

    def _trip(self, reason: str) -> None:
        """Latch the first fault and stop now (called from the servo thread too)."""
        if self._fault is None:
            self._fault = reason
        self._halt()

    def acknowledge_fault(self) -> None:
        """Clear the latched fault once the live condition is gone (after an operator fixed the cause)."""
        live = self._live_fault()
        if live:
            raise HardwareError(f"cannot acknowledge: {live}")
        self._fault = None

    def _require_ok(self) -> None:
        if self._closed:
            raise HardwareError(f"{self.name} at {self.robot_ip} is closed")
        live = self._fault or self._live_fault()
        if live:
            self._trip(live)
            raise HardwareError(f"{self.name} at {self.robot_ip}: {self._fault}")

    # ------------------------------------------------------------------ ArmBackend
    def state(self) -> ArmState:
        """TCP pose (base frame), finger opening, controller time and the latched or live fault."""
        if self._closed:
            raise HardwareError(f"{self.name} at {self.robot_ip} is closed")
        pose_ur = self._recv.getActualTCPPose()
        fault = self._fault or self._live_fault()
        width = float("nan")
        if self.gripper is not None:
            try:
                width = float(self.gripper.status().width_m)
            except HardwareError as exc:
                fault = fault or f"gripper: {exc}"
        if fault and not self._closed:
            self._trip(fault)
        pose = pose_from_ur(pose_ur) if all(map(math.isfinite, pose_ur)) else np.full((4, 4), np.nan)
        return ArmState(tcp_pose_base=pose, finger_width_m=width, time_s=float(self._recv.getTimestamp()),
                        fault=self._fault or fault)

    def servo_tcp(self, pose_base: np.ndarray) -> None:
        """Send the TCP toward ``pose_base`` (4x4, base frame); returns at once."""
        pose = self._checked_pose(pose_base, "pose_base")
        self._require_ok()
        current = pose_from_ur(self._recv.getActualTCPPose())
        distance = float(np.linalg.norm(pose[:3, 3] - current[:3, 3]))
        if distance > self.max_target_distance_m:
            raise InvalidInputError("pose_base", f"{distance:.3f} m from the TCP", f"<= {self.max_target_distance_m} m "
                                    "per servo_tcp (use move_free for long moves)")
        if self.command_mode == "servo":
            self._streamer.set_target(pose, current)
            return
        self._command("moveL", lambda c: c.moveL(pose_to_ur(pose), self.limits.speed_m_s, self.limits.accel_m_s2, True))

    def move_free(self, pose_base: np.ndarray) -> None:
        """Linear move to ``pose_base`` at ``move_speed_m_s``; blocks until arrival, a fault or the deadline."""
        pose = self._checked_pose(pose_base, "pose_base")
        self._require_ok()
        if self._streamer.deactivate():
            self._command("servoStop", lambda c: c.servoStop(self.stop_decel_m_s2))
        start = pose_from_ur(self._recv.getActualTCPPose())
        distance = float(np.linalg.norm(pose[:3, 3] - start[:3, 3]))
        expected_s = distance / self.move_speed_m_s + 2.0 * self.move_speed_m_s / self.move_accel_m_s2
        deadline = time.monotonic() + min(self.move_timeout_s, 2.0 * expected_s + 2.0)
        self._command("moveL", lambda c: c.moveL(pose_to_ur(pose), self.move_speed_m_s, self.move_accel_m_s2, True))
        wait_for_arrival(self, pose, deadline)

    def command_fingers(self, width_m: float, force_n: float) -> None:
        """Command the opening (metres) with a force limit (newtons) through the gripper; returns at once."""
        if self.gripper is None:
            raise HardwareError(f"{self.name}: no gripper configured (pass gripper=...)")
        try:
            self.gripper.move(float(width_m), float(force_n))
        except HardwareError as exc:
            self._trip(f"gripper: {exc}")
            raise

    def sync(self) -> None:
        """Wait out the rest of the 0.1 s control period and tell the servo loop the caller is alive."""
        now = time.monotonic()
        self._next_tick += self.control_period_s
        if self._next_tick > now:
            time.sleep(self._next_tick - now)
        else:
            self.overruns += 1
            self._next_tick = now
        self._streamer.heartbeat()

    def stop(self) -> None:
        """Stop all motion now: end streaming, then servoStop and stopL (idempotent, never raises)."""
        self._halt()

    def _halt(self) -> None:
        if hasattr(self, "_streamer"):
            self._streamer.deactivate()
        if not self._can_command() or not self._ctrl.isProgramRunning():
            return  # nothing can move: the script is not running or the link is gone
        for what, fn in (("servoStop", lambda c: c.servoStop(self.stop_decel_m_s2)),
                         ("stopL", lambda c: c.stopL(self.stop_decel_m_s2))):
            try:
                self._command(what, fn)
            except HardwareError as exc:
                self._fault = self._fault or str(exc)

    def close(self) -> None:
        """Stop, stop the control script, disconnect, close the gripper (safe twice)."""
        if self._closed:
            return
        self.stop()
        self._streamer.shutdown()
        if self._can_command() and self._ctrl.isProgramRunning():
            try:
                self._command("stopScript", lambda c: c.stopScript())
            except HardwareError:
                pass
        self._closed = True
        self._disconnect()
        if self.gripper is not None:
            self.gripper.close()

    def _disconnect(self) -> None:
        self._recv, self._ctrl = release_interfaces(self._recv, self._ctrl)

    def __enter__(self) -> "UR5eRTDEArm":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ inner loop callbacks
    def _send_servo(self, pose_ur: list[float]) -> None:
        with self._ctrl_lock:  # servoL is realtime: it returns at once, no deadline thread needed
            ok = self._ctrl.servoL(pose_ur, 0.0, 0.0, self.servo_period_s, self.servo_lookahead_s, self.servo_gain)
        if not ok:
            raise HardwareError(self._named_cause(REFUSAL_CAUSE_WAIT_S) or "servoL returned False (control script "
                                "not running?)")

    def _named_cause(self, wait_s: float) -> str | None:
        """The live fault the interfaces report within ``wait_s`` seconds, or None.

        A refused ``servoL`` usually has a named cause (a protective stop, an ended script) that the receive side
        shows one or more RTDE frames later than the control side refuses, later still on a loaded PC: waiting
        a few frames for it names the fault instead of the symptom. Nothing is streamed meanwhile, and a refusal
        means the script is not executing commands anyway.
        """
        end = time.monotonic() + wait_s
        while True:
            reason = self._live_fault()
            if reason or time.monotonic() >= end:
                return reason
            time.sleep(0.002)

    def _keepalive(self) -> None:
        if self._can_command() and self._ctrl.isProgramRunning():
            with self._ctrl_lock:
                self._ctrl.kickWatchdog()

    @staticmethod
    def _checked_pose(pose_base: np.ndarray, field: str) -> np.ndarray:
        T = np.asarray(pose_base, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not is_rotation(T[:3, :3], 1e-5):
            raise InvalidInputError(field, f"array of shape {T.shape}", "a finite 4x4 rigid transform")
        return T
