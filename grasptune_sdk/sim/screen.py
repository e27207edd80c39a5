"""Proposal screening: width, reachability and collision of the open hand at the pre-grasp and grasp poses.

Collision is checked with MuJoCo's own collision detection on a private ``MjData`` of the world's model (a
probe), so the live simulation is never touched: the probe copies the scene, places the hand, runs
``mj_kinematics`` + ``mj_collision`` and looks for hand-scene penetration.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..execution import ExecutionTiming
from ..geometry import translation
from ..types import BUILTIN_GRIPPER, GraspProposal
from .arm import mat_to_quat
from .scene import SceneIds

PREGRASP_BACKOFF_M = 0.05
PENETRATION_TOL_M = 1e-4
WORKSPACE_HALF_XY_M = 0.35
WORKSPACE_Z_RANGE_M = (0.0, 0.60)
MAX_APPROACH_UP_Z = 0.2  # approach vectors with a larger +z component would come from under the table


@dataclass(frozen=True)
class ScreenResult:
    """Whether a proposal is admitted to execution, and why not when it is not."""

    admitted: bool
    reason: str


def _reachability(T: np.ndarray) -> str:
    if T[2, 2] > MAX_APPROACH_UP_Z:
        return f"unreachable: approach points upward (z component {T[2, 2]:.2f} > {MAX_APPROACH_UP_Z})"
    for name, pose in (("grasp", T), ("pre-grasp", T @ translation(0.0, 0.0, -PREGRASP_BACKOFF_M))):
        p = pose[:3, 3]
        if np.any(np.abs(p[:2]) > WORKSPACE_HALF_XY_M) or not (WORKSPACE_Z_RANGE_M[0] <= p[2] <= WORKSPACE_Z_RANGE_M[1]):
            return f"unreachable: {name} TCP at {np.round(p, 3).tolist()} m is outside the workspace"
    return ""


def _collision(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
               T_tcp: np.ndarray, opening_m: float) -> str:
    probe.qpos[:] = live.qpos
    probe.mocap_pos[ids.mount_mocap] = T_tcp[:3, 3]
    probe.mocap_quat[ids.mount_mocap] = mat_to_quat(T_tcp[:3, :3])
    probe.qpos[ids.hand_qpos] = 0.0
    for adr in ids.finger_qpos:
        probe.qpos[adr] = opening_m / 2.0
    mujoco.mj_kinematics(model, probe)
    mujoco.mj_collision(model, probe)
    n = probe.ncon
    if n == 0:
        return ""
    geoms = probe.contact.geom[:n]
    dist = probe.contact.dist[:n]
    hand = np.isin(geoms, ids.hand_geoms)
    scene = np.isin(geoms, np.append(ids.object_geoms, ids.table_geom))
    hit = (hand[:, 0] & scene[:, 1]) | (hand[:, 1] & scene[:, 0])
    hit &= dist < -PENETRATION_TOL_M
    if not hit.any():
        return ""
    k = int(np.flatnonzero(hit)[np.argmin(dist[hit])])
    g1, g2 = geoms[k]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in (g1, g2)]
    return f"{names[0]} penetrates {names[1]} by {-dist[k] * 1000:.1f} mm"


def screen_proposal(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
                    proposal: GraspProposal, opening_m: float | None = None) -> ScreenResult:
    """Admit ``proposal`` if it fits the opening, is reachable and the open hand collides with nothing.

    The hand is checked at the opening it will approach with (``opening_m``; default: the Refiner's,
    ``ExecutionTiming.approach_opening_m``): checking a wider hand than the one executed admits proposals
    whose finger then lands on the object during the approach.
    """
    max_open = BUILTIN_GRIPPER.max_opening_m
    if proposal.width_m > max_open:
        return ScreenResult(False, f"width {proposal.width_m:.3f} m exceeds the {max_open} m opening")
    T = np.asarray(proposal.pose)
    reason = _reachability(T)
    if reason:
        return ScreenResult(False, reason)
    if opening_m is None:  # the opening the Refiner approaches with
        opening_m = ExecutionTiming().approach_opening_m(proposal.width_m, max_open)
    opening = float(np.clip(opening_m, proposal.width_m, max_open))
    for name, pose in (("pre-grasp", T @ translation(0.0, 0.0, -PREGRASP_BACKOFF_M)), ("grasp", T)):
        reason = _collision(model, probe, live, ids, pose, opening)
        if reason:
            return ScreenResult(False, f"collision at the {name} pose: {reason}")
    return ScreenResult(True, "admitted")
