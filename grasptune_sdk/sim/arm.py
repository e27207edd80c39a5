"""The ``mujoco`` arm backend: the simulated hand's TCP servo, fingers and clock.

``move_free`` re-places the hand's mocap mount at the target pose (a free-space move); ``servo_tcp`` then sets
position-servo targets on the mount-frame x/y/z slides and yaw hinge (see :mod:`.hand`), so every TCP target
must be a translation plus a yaw about the mount's z of the last ``move_free`` pose: tilt is dropped, as
residuals never command it. ``sync`` advances one 10 ms control period (5 physics steps, sensors off).

The fingers follow the world's gripper model (:class:`~.world_config.GripperModel`): with a speed limit the
finger servo targets ramp toward the commanded opening at most that fast (a Robotiq 2F-85: 150 mm/s of
opening), instead of jumping to it; coupled fingers are tied by an equality constraint in the model.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np

from ..errors import InvalidInputError
from ..geometry import invert, is_rotation, make_pose, rot_z, translation
from ..types import SIM_ACTION_SCALE, ArmState, GripperSpec
from .hand import SLIDE_RANGE_M
from .scene import SUBSTEPS_PER_CONTROL, TIMESTEP_S

if TYPE_CHECKING:  # pragma: no cover
    from .world import SimWorld

SETTLE_STEPS_AFTER_MOVE = 10  # physics steps (20 ms) after a teleporting move_free
MAX_GRIP_FORCE_N = 100.0


def check_pose(pose_base: np.ndarray, field: str = "pose_base") -> np.ndarray:
    """A 4x4 rigid transform of finite floats, or :class:`InvalidInputError` naming ``field``."""
    try:
        T = np.array(pose_base, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, type(pose_base).__name__, "a (4, 4) rigid transform") from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidInputError(field, f"shape {T.shape}", "a finite (4, 4) rigid transform")
    if not is_rotation(T[:3, :3], tol=1e-5) or not _is_last_row(T[3]):
        raise InvalidInputError(field, "not a rigid transform", "rotation block orthonormal with det +1, last row 0 0 0 1")
    return T


def _is_last_row(row: np.ndarray) -> bool:
    """``np.allclose(row, [0, 0, 0, 1])`` (rtol 1e-5, atol 1e-8) in plain floats, for a finite row."""
    return all(abs(v - ref) <= 1e-8 + 1e-5 * abs(ref) for v, ref in zip(row.tolist(), (0.0, 0.0, 0.0, 1.0)))


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


class SimArm:
    """Simulated hand; TCP = midpoint of the pad centres at equal finger openings (:mod:`.hand`)."""

    name: ClassVar[str] = "mujoco"
    resources: ClassVar[tuple[str, ...]] = ("world",)
    requires: ClassVar[tuple[str, ...]] = ("mujoco",)
    action_scale = SIM_ACTION_SCALE
    control_period_s = TIMESTEP_S * SUBSTEPS_PER_CONTROL
    scripted_speed_m_s: ClassVar[float | None] = None  # the simulated mount follows any scripted motion

    def __init__(self, world: "SimWorld") -> None:
        self._world = world
        self._target_q = 0.0  # commanded half-opening per finger (metres)

    @property
    def gripper_spec(self) -> GripperSpec:
        return self._world.gripper.spec

    def reset_fingers(self, width_m: float) -> None:
        """The world's reset placed both fingers at ``width_m``: the command starts there."""
        self._target_q = width_m / 2.0

    # -- commands ---------------------------------------------------------------------------------------
    def move_free(self, pose_base: np.ndarray) -> None:
        """Teleport the hand so the TCP is at ``pose_base`` (4x4, base frame); fingers keep their command."""
        T = check_pose(pose_base)
        w = self._world
        m, d, ids = w.model, w.data, w.ids
        w.mount_pose_base = T
        d.mocap_pos[ids.mount_mocap] = T[:3, 3]
        d.mocap_quat[ids.mount_mocap] = mat_to_quat(T[:3, :3])
        d.qpos[ids.hand_qpos] = 0.0
        d.qvel[ids.hand_dof] = 0.0
        d.ctrl[ids.act_hand] = 0.0
        mujoco.mj_forward(m, d)
        for _ in range(SETTLE_STEPS_AFTER_MOVE):
            mujoco.mj_step(m, d)

    def servo_tcp(self, pose_base: np.ndarray) -> None:
        """Set the TCP servo target (4x4, base frame); reached over the following control periods."""
        T = check_pose(pose_base)
        rel = invert(self._world.mount_pose_base) @ T
        t = rel[:3, 3]
        if np.any(np.abs(t) > SLIDE_RANGE_M):
            raise InvalidInputError(
                "pose_base", f"{np.abs(t).max():.3f} m from the move_free pose",
                f"within {SLIDE_RANGE_M} m per mount axis", hint="call move_free for large moves")
        yaw = math.atan2(rel[1, 0], rel[0, 0])
        d = self._world.data
        d.ctrl[self._world.ids.act_hand] = (t[0], t[1], t[2], yaw)

    def command_fingers(self, width_m: float, force_n: float) -> None:
        """Open/close both fingers toward a pad-to-pad opening ``width_m`` with at most ``force_n`` each.

        A force below the gripper's settable minimum is raised to it, as the real driver's count mapping does
        (a Robotiq 2F-85 cannot squeeze with less than 20 N)."""
        w = self._world
        opening = w.gripper.spec.max_opening_m
        max_force = max(MAX_GRIP_FORCE_N, w.gripper.force_range_n[1])
        width, force = float(width_m), float(force_n)
        if not (math.isfinite(width) and 0.0 <= width <= opening + 1e-9):
            raise InvalidInputError("width_m", width_m, f"[0, {opening}] metres")
        if not (math.isfinite(force) and 0.0 < force <= max_force):
            raise InvalidInputError("force_n", force_n, f"(0, {max_force:g}] newtons")
        force = max(force, w.gripper.force_range_n[0])
        self._target_q = min(width, opening) / 2.0
        for act in w.ids.act_fingers:
            if w.gripper.max_speed_m_s is None:
                w.data.ctrl[act] = self._target_q
            w.model.actuator_forcerange[act] = (-force, force)

    def sync(self) -> None:
        """Advance one control period: 5 physics steps of 2 ms with the tactile sensor disabled."""
        w = self._world
        m, d = w.model, w.data
        speed = w.gripper.max_speed_m_s
        step_q = None if speed is None else speed / 2.0 * m.opt.timestep  # each finger moves half the opening
        for _ in range(SUBSTEPS_PER_CONTROL):
            if step_q is not None:
                for act in w.ids.act_fingers:  # plain floats: np.clip per substep cost ~20 us of overhead
                    d.ctrl[act] += min(max(self._target_q - float(d.ctrl[act]), -step_q), step_q)
            mujoco.mj_step(m, d)

    def stop(self) -> None:
        """Hold the current joint positions (TCP and fingers)."""
        w = self._world
        if w.data is None:
            return
        d, ids = w.data, w.ids
        d.ctrl[ids.act_hand] = d.qpos[ids.hand_qpos]
        for act, adr in zip(ids.act_fingers, ids.finger_qpos):
            d.ctrl[act] = d.qpos[adr]
        self._target_q = float(d.qpos[ids.finger_qpos[0]])

    def close(self) -> None:
        """Stop; the world owns (and closes) the simulation itself."""
        self.stop()

    # -- state ------------------------------------------------------------------------------------------
    def tcp_pose(self) -> np.ndarray:
        """Current TCP pose (4x4, base frame) from the joint positions, exact at this instant."""
        w = self._world
        q = w.data.qpos[w.ids.hand_qpos]
        return w.mount_pose_base @ translation(q[0], q[1], q[2]) @ make_pose(rot_z(q[3]), (0.0, 0.0, 0.0))

    def finger_width_m(self) -> float:
        w = self._world
        return float(w.data.qpos[w.ids.finger_qpos[0]] + w.data.qpos[w.ids.finger_qpos[1]])

    def state(self) -> ArmState:
        return ArmState(self.tcp_pose(), self.finger_width_m(), float(self._world.data.time))

    def __enter__(self) -> "SimArm":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
