"""Blocking free-space motion for the UR5e backend, built from an asynchronous moveL and polling.

A blocking ``moveL`` cannot be interrupted and hangs for more than 40 s when the robot disappears
(shared/specs/hardware.md section 2.3), so ``move_free`` sends it asynchronously and polls arrival,
faults and a deadline here.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from grasptune_sdk.errors import HardwareError
from grasptune_sdk.geometry import pose_from_ur

ARRIVED_M = 0.5e-3
ARRIVED_RAD = math.radians(0.5)
START_GRACE_S = 0.2  # the controller reports the async move as started within a few RTDE cycles
POLL_S = 0.01


def pose_error(actual: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(translation metres, rotation radians) between two 4x4 poses."""
    dp = float(np.linalg.norm(actual[:3, 3] - target[:3, 3]))
    cos = (np.trace(actual[:3, :3].T @ target[:3, :3]) - 1.0) / 2.0
    return dp, float(math.acos(max(-1.0, min(1.0, cos))))


def wait_for_arrival(arm: Any, target: np.ndarray, deadline: float) -> None:
    """Poll ``arm`` until the TCP is at ``target`` and the async move has ended; HardwareError otherwise."""
    sent = time.monotonic()
    while True:
        fault = arm._fault or arm._live_fault()
        if fault:
            arm._trip(fault)
            raise HardwareError(f"move_free aborted: {fault}")
        dp, dr = pose_error(pose_from_ur(arm._recv.getActualTCPPose()), target)
        finished = arm._ctrl.getAsyncOperationProgress() < 0
        if finished and dp <= ARRIVED_M and dr <= ARRIVED_RAD:
            return
        if finished and time.monotonic() - sent > START_GRACE_S:
            arm._halt()
            raise HardwareError(f"move_free stopped {dp * 1e3:.1f} mm / {math.degrees(dr):.1f} deg short of the target")
        if time.monotonic() > deadline:
            arm._halt()
            raise HardwareError(f"move_free did not arrive in time ({dp * 1e3:.1f} mm left); stopped")
        time.sleep(POLL_S)
