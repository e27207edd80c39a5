"""The inner servo loop of the UR5e backend: 10 Hz targets in, a smooth 125 Hz servoL stream out.

Why this shape (shared/specs/hardware.md section 2.4, "servoL parameters at 500 Hz vs 10 Hz"): UR's
servoj/servoL expects a fresh setpoint every few milliseconds, and a high gain or short lookahead on
targets updated at a low rate makes the arm vibrate. The spec's preferred option (a) is a fast inner
loop that interpolates toward the latest 10 Hz target and streams ``servoL(setpoint, 0, 0, dt, 0.1,
300)``. The interpolation is where the paper's command limits live: the setpoint moves with at most
0.012 m/s and 0.015 m/s^2 (Deployment section). UR publishes no rotational figure in the paper, so the
angular limits keep the same ratio to the per-command limits: 2 deg per command x 4 /s = 0.14 rad/s,
x 5 /s^2 = 0.175 rad/s^2.

Poses are 4x4 base-frame ``T_base_tcp``; velocities are base-frame vectors.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from grasptune_sdk.geometry import make_pose, matrix_from_rotvec, pose_to_ur, rotvec_from_matrix


@dataclass(frozen=True)
class ServoLimits:
    """Velocity and acceleration bounds of the streamed setpoint."""

    speed_m_s: float = 0.012
    accel_m_s2: float = 0.015
    angular_speed_rad_s: float = 0.14
    angular_accel_rad_s2: float = 0.175


def _bounded_step(error: np.ndarray, velocity: np.ndarray, vmax: float, amax: float,
                  dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of a velocity- and acceleration-limited approach to ``error`` (returns step, new velocity).

    The desired velocity points at the target with the largest speed from which a stop decelerating
    by ``amax dt`` per step lands exactly on it (the discrete form of ``sqrt(2 amax d)``), capped at
    ``vmax``; the velocity change is clipped to ``amax dt``. Within one step it lands on the target;
    that landing step (a few micrometres) may decelerate by up to ``2 amax``.
    """
    dist = float(np.linalg.norm(error))
    if dist < 1e-12:
        return np.zeros(3), np.zeros(3)
    unit = amax * dt_s
    v_stop = unit * (math.sqrt(2.0 * dist / (unit * dt_s) + 0.25) - 0.5)
    v_des = error / dist * min(vmax, v_stop)
    dv = v_des - velocity
    dv_norm = float(np.linalg.norm(dv))
    if dv_norm > amax * dt_s:
        dv *= amax * dt_s / dv_norm
    velocity = velocity + dv
    step = velocity * dt_s
    if float(np.linalg.norm(step)) >= dist and float(step @ error) > 0:
        return error.copy(), np.zeros(3)
    return step, velocity


class SetpointProfile:
    """A setpoint chasing a target pose under :class:`ServoLimits` (translation and rotation separately)."""

    def __init__(self, pose_base: np.ndarray, limits: ServoLimits) -> None:
        self.limits = limits
        self.reset(pose_base)

    def reset(self, pose_base: np.ndarray) -> None:
        """Setpoint and target at ``pose_base``, at rest."""
        pose = np.asarray(pose_base, dtype=np.float64)
        self._p, self._R = pose[:3, 3].copy(), pose[:3, :3].copy()
        self._target = pose.copy()
        self._v = np.zeros(3)
        self._w = np.zeros(3)

    def set_target(self, pose_base: np.ndarray) -> None:
        self._target = np.asarray(pose_base, dtype=np.float64).copy()

    @property
    def setpoint(self) -> np.ndarray:
        return make_pose(self._R, self._p)

    @property
    def target(self) -> np.ndarray:
        return self._target.copy()

    @property
    def converged(self) -> bool:
        return bool(np.allclose(self.setpoint, self._target, atol=1e-12) and not self._v.any() and not self._w.any())

    def advance(self, dt_s: float) -> np.ndarray:
        """Move the setpoint one step of ``dt_s`` seconds; returns the new setpoint (4x4)."""
        lim = self.limits
        step, self._v = _bounded_step(self._target[:3, 3] - self._p, self._v, lim.speed_m_s, lim.accel_m_s2, dt_s)
        self._p = self._p + step
        rot_err = rotvec_from_matrix(self._target[:3, :3] @ self._R.T)
        rot_step, self._w = _bounded_step(rot_err, self._w, lim.angular_speed_rad_s, lim.angular_accel_rad_s2, dt_s)
        if np.array_equal(rot_step, rot_err):
            self._R = self._target[:3, :3].copy()  # land exactly, without rotvec round-off
        else:
            self._R = matrix_from_rotvec(rot_step) @ self._R
        return self.setpoint


class ServoStreamer:
    """Background thread that streams the profile's setpoint every ``period_s`` while active.

    Each tick it first calls ``check()`` (a fault reason or None) and stops on a fault or when no
    :meth:`heartbeat` came for ``heartbeat_timeout_s`` (the 10 Hz loop stalled), calling
    ``on_fault(reason)``. It sends with ``send(pose_ur)``, ``pose_ur`` being ``[x, y, z, rx, ry, rz]``.
    While inactive it calls ``idle()`` every ``idle_period_s`` (the backend kicks the RTDE watchdog
    there, so an idle arm between episodes keeps its control script).
    """

    def __init__(self, period_s: float, limits: ServoLimits, send: Callable[[list[float]], None],
                 check: Callable[[], str | None], on_fault: Callable[[str], None], heartbeat_timeout_s: float,
                 idle: Callable[[], None] | None = None, idle_period_s: float = 0.05) -> None:
        self.period_s = period_s
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self._send, self._check, self._on_fault = send, check, on_fault
        self._idle, self._idle_period_s = idle, idle_period_s
        self._last_idle = 0.0
        self._profile = SetpointProfile(np.eye(4), limits)
        self._lock = threading.Lock()
        self._active = False
        self._beat = time.monotonic()
        self._shutdown = threading.Event()
        self.sent = 0
        self._thread = threading.Thread(target=self._run, daemon=True, name="ur5e-servo")
        self._thread.start()

    @property
    def active(self) -> bool:
        return self._active

    @property
    def setpoint(self) -> np.ndarray:
        with self._lock:
            return self._profile.setpoint

    def set_target(self, pose_base: np.ndarray, current_pose_base: np.ndarray) -> None:
        """Chase ``pose_base``; when idle, the setpoint first resets to the measured ``current_pose_base``."""
        with self._lock:
            if not self._active:
                self._profile.reset(current_pose_base)
                self._active = True
            self._profile.set_target(pose_base)
            self._beat = time.monotonic()

    def heartbeat(self) -> None:
        self._beat = time.monotonic()

    def deactivate(self) -> bool:
        """Stop streaming; returns whether it was streaming (so the caller knows to servoStop)."""
        with self._lock:
            was, self._active = self._active, False
            return was

    def shutdown(self) -> None:
        self.deactivate()
        self._shutdown.set()
        self._thread.join(timeout=1.0)

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._shutdown.is_set():
            next_t += self.period_s
            delay = next_t - time.monotonic()
            if delay > 0:
                self._shutdown.wait(delay)
            else:
                next_t = time.monotonic()  # fell behind: do not burst to catch up
            if self._active:
                self._tick()
            elif self._idle is not None and time.monotonic() - self._last_idle >= self._idle_period_s:
                self._last_idle = time.monotonic()
                try:
                    self._idle()
                except Exception:  # a failing keepalive shows up as a fault in the next state()
                    pass

    def _tick(self) -> None:
        reason = self._check()
        if reason is None and time.monotonic() - self._beat > self.heartbeat_timeout_s:
            reason = f"control loop stalled: no sync() or servo_tcp() for more than {self.heartbeat_timeout_s:g} s"
        if reason is None:
            with self._lock:
                if not self._active:
                    return
                pose_ur = pose_to_ur(self._profile.advance(self.period_s))
            try:
                self._send(pose_ur)
                self.sent += 1
                return
            except Exception as exc:  # any send failure ends streaming with its reason
                reason = f"servoL failed: {exc}"
        if self.deactivate():
            self._on_fault(reason)
