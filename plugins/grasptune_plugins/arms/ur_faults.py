"""Reading a UR controller's health from ur_rtde's receive interface: one reason string or None.

The checks follow shared/specs/hardware.md section 4 ("Detection pattern"), in order of what an
operator must act on first: connection, stale data, emergency/protective stop, safety mode, robot
mode, program state, speed scaling.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

ROBOT_MODES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING", 3: "POWER_OFF",
               4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING", 8: "UPDATING_FIRMWARE"}
SAFETY_MODES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY", 5: "SAFEGUARD_STOP",
                6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP", 8: "VIOLATION", 9: "FAULT",
                10: "VALIDATE_JOINT_ID", 11: "UNDEFINED", 12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
                13: "SYSTEM_THREE_POSITION_ENABLING_STOP"}
RUNTIME_STATES = {0: "STOPPING", 1: "STOPPED", 2: "PLAYING", 3: "PAUSING", 4: "PAUSED", 5: "RESUMING"}
ROBOT_MODE_RUNNING = 7
MOTION_SAFETY_MODES = (1, 2)

# What the backend asks RTDE for: everything the checks and ArmState need, nothing else.
RECEIVE_VARIABLES = [
    "timestamp", "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force", "actual_q", "robot_mode",
    "safety_mode", "safety_status_bits", "runtime_state", "robot_status_bits", "speed_scaling",
    "target_speed_fraction",
]


def mode_name(table: dict[int, str], value: int) -> str:
    return table.get(int(value), "UNKNOWN")


class StalenessMonitor:
    """Flags a controller timestamp that stops advancing for longer than ``stale_after_s`` (thread-safe)."""

    def __init__(self, stale_after_s: float) -> None:
        self.stale_after_s = stale_after_s
        self._lock = threading.Lock()
        self._last_ts: float | None = None
        self._last_change = time.monotonic()

    def update(self, timestamp_s: float) -> str | None:
        now = time.monotonic()
        with self._lock:
            if self._last_ts is None or timestamp_s != self._last_ts:
                self._last_ts, self._last_change = timestamp_s, now
                return None
            frozen_for = now - self._last_change
        if frozen_for > self.stale_after_s:
            return (f"stale robot data: controller timestamp stuck at {timestamp_s:.3f} s for {frozen_for:.3f} s "
                    f"(limit {self.stale_after_s:g} s)")
        return None


def receive_fault(recv: Any, staleness: StalenessMonitor, host: str) -> str | None:
    """The first problem the receive interface shows, or None. Never commands anything."""
    if not recv.isConnected():
        return f"not connected: RTDE connection to {host} lost"
    stale = staleness.update(recv.getTimestamp())
    if stale:
        return stale
    if not all(math.isfinite(v) for v in recv.getActualTCPPose()):
        return "non-finite TCP pose from the controller"
    if recv.isEmergencyStopped():
        return "emergency stop"
    safety = recv.getSafetyMode()
    if recv.isProtectiveStopped() or safety == 3:
        return "protective stop (safety mode 3 PROTECTIVE_STOP): clear it on the pendant after inspecting the cause"
    if safety not in MOTION_SAFETY_MODES:
        return f"safety mode {safety} {mode_name(SAFETY_MODES, safety)} (motion needs 1 NORMAL or 2 REDUCED)"
    robot_mode = recv.getRobotMode()
    if robot_mode != ROBOT_MODE_RUNNING:
        return f"robot mode {robot_mode} {mode_name(ROBOT_MODES, robot_mode)} (motion needs 7 RUNNING)"
    if recv.getSpeedScalingCombined() <= 0.0:
        return "speed scaling is 0 (speed slider at 0 or program paused)"
    return None


def control_fault(ctrl: Any, recv: Any, host: str) -> str | None:
    """Problems only the control side shows: its own connection and the uploaded script running."""
    if not ctrl.isConnected():
        return f"not connected: RTDE control connection to {host} lost"
    if not ctrl.isProgramRunning():
        state = recv.getRuntimeState()
        return (f"control script not running (runtime state {state} {mode_name(RUNTIME_STATES, state)}): "
                "it was stopped by a protective stop, the watchdog or the pendant")
    return None
