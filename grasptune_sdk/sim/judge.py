"""Simulator-only truth (:class:`PrivilegedState`) and the stable-hold judge.

Nothing here may reach a policy: it is for the hold verdict, reward shaping and training targets only.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

HOLD_MIN_HEIGHT_M = 0.05


@dataclass(frozen=True)
class PrivilegedState:
    """Object truth at one instant (base frame, SI units).

    ``height_above_rest_m`` is the rise of the object's centre of mass above where it settled at reset;
    ``between_fingers`` is True when the object touches both fingers (pads or finger bodies).
    """

    object_pose_base: np.ndarray
    object_com_base: np.ndarray
    height_above_rest_m: float
    contact_left: bool
    contact_right: bool
    between_fingers: bool
    object_linvel_mps: np.ndarray
    object_angvel_radps: np.ndarray
    time_s: float


def object_pose(data: mujoco.MjData, qpos_adr: int) -> np.ndarray:
    """The object body's pose (4x4) straight from its free-joint coordinates (exact at this instant)."""
    q = data.qpos[qpos_adr:qpos_adr + 7]
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q[3:7])
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = q[:3]
    return T


def finger_contacts(model: mujoco.MjModel, data: mujoco.MjData, object_body: int,
                    finger_bodies: tuple[int, int]) -> tuple[bool, bool]:
    """Whether the object is in contact with the (left, right) finger in the last computed contact set."""
    if data.ncon == 0:
        return False, False
    bodies = model.geom_bodyid[data.contact.geom[: data.ncon]]
    touches_obj = (bodies == object_body).any(axis=1)
    other = np.where(bodies[:, 0] == object_body, bodies[:, 1], bodies[:, 0])[touches_obj]
    return bool((other == finger_bodies[0]).any()), bool((other == finger_bodies[1]).any())


def privileged_state(model: mujoco.MjModel, data: mujoco.MjData, object_body: int, object_qpos: int,
                     finger_bodies: tuple[int, int], rest_com_z_m: float) -> PrivilegedState:
    # refresh kinematics and contacts for this instant (cheap: no constraint solve, no sensors)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_collision(model, data)
    left, right = finger_contacts(model, data, object_body, finger_bodies)
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, object_body, vel, 0)
    com = data.xipos[object_body].copy()
    return PrivilegedState(
        object_pose_base=object_pose(data, object_qpos),
        object_com_base=com,
        height_above_rest_m=float(com[2] - rest_com_z_m),
        contact_left=left,
        contact_right=right,
        between_fingers=left and right,
        object_linvel_mps=vel[3:].copy(),
        object_angvel_radps=vel[:3].copy(),
        time_s=float(data.time),
    )


def judge_hold(state: PrivilegedState, min_height_m: float = HOLD_MIN_HEIGHT_M) -> tuple[bool, str]:
    """Stable hold: the object is still between the fingers and at least ``min_height_m`` above its rest."""
    if not state.between_fingers:
        touching = "left finger only" if state.contact_left else "right finger only" if state.contact_right else "neither finger"
        return False, f"dropped: object touches {touching}, {state.height_above_rest_m * 100:.1f} cm above rest"
    if state.height_above_rest_m < min_height_m:
        return False, (f"too low: object {state.height_above_rest_m * 100:.1f} cm above rest, "
                       f"needs {min_height_m * 100:.0f} cm")
    return True, f"held: between the fingers, {state.height_above_rest_m * 100:.1f} cm above rest"
