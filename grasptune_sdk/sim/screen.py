"""Proposal screening: width, reachability and collision of the open hand at the pre-grasp and grasp poses.

Two collision checks, both on a private ``MjData`` of the world's model (a probe), so the live simulation is
never touched: the probe copies the scene and places the hand.

* :func:`screen_against_cloud` (realistic world): what a real cell can do. The hand's collision boxes against
  the points proposal view 0 observed (noise, occluder and all) above the table plane fitted to that cloud,
  and against the known table plane ``z = 0``. Sides the camera never saw cannot reject a proposal.
* :func:`screen_proposal` (ideal world, and recorded as the truth): MuJoCo's own collision detection of the
  hand against the true object and table.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..bank import ScreenResult
from ..execution import ExecutionTiming
from ..geometry import translation
from ..types import BUILTIN_GRIPPER, GraspProposal, GripperSpec
from .arm import mat_to_quat
from .scene import SceneIds

PENETRATION_TOL_M = 1e-4
WORKSPACE_HALF_XY_M = 0.35
WORKSPACE_Z_RANGE_M = (0.0, 0.60)
MAX_APPROACH_UP_Z = 0.2  # approach vectors with a larger +z component would come from under the table
# Observed-cloud check: a hand box collides when more than this many observed points lie inside it, shrunk by
# the margin (isolated noisy returns next to a finger must not reject a grasp; a surface gives hundreds).
CLOUD_MIN_POINTS = 10
CLOUD_MARGIN_M = 0.001
TABLE_BAND_M = 0.006  # points within this of the fitted table plane are the table, not an obstacle
TABLE_PLANE_TOL_M = 0.002  # hand geometry may dip this far below z = 0 before it counts as hitting the table


def _reachability(T: np.ndarray, timing: ExecutionTiming) -> str:
    if T[2, 2] > MAX_APPROACH_UP_Z:
        return f"unreachable: approach points upward (z component {T[2, 2]:.2f} > {MAX_APPROACH_UP_Z})"
    for name, pose in (("grasp", T), ("pre-grasp", T @ translation(0.0, 0.0, -timing.pregrasp_back_m))):
        p = pose[:3, 3]
        if np.any(np.abs(p[:2]) > WORKSPACE_HALF_XY_M) or not (WORKSPACE_Z_RANGE_M[0] <= p[2] <= WORKSPACE_Z_RANGE_M[1]):
            return f"unreachable: {name} TCP at {np.round(p, 3).tolist()} m is outside the workspace"
    return ""


def _place_hand(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
                T_tcp: np.ndarray, opening_m: float) -> None:
    probe.qpos[:] = live.qpos
    probe.mocap_pos[ids.mount_mocap] = T_tcp[:3, 3]
    probe.mocap_quat[ids.mount_mocap] = mat_to_quat(T_tcp[:3, :3])
    probe.qpos[ids.hand_qpos] = 0.0
    for adr in ids.finger_qpos:
        probe.qpos[adr] = opening_m / 2.0
    mujoco.mj_kinematics(model, probe)


def _collision(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
               T_tcp: np.ndarray, opening_m: float) -> str:
    _place_hand(model, probe, live, ids, T_tcp, opening_m)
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


def _cloud_collision(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
                     T_tcp: np.ndarray, opening_m: float, obstacles: np.ndarray) -> str:
    """The open hand's box and cylinder geoms against observed obstacle points and the plane ``z = 0``."""
    _place_hand(model, probe, live, ids, T_tcp, opening_m)
    for g in ids.hand_geoms:
        R, c, size = probe.geom_xmat[g].reshape(3, 3), probe.geom_xpos[g], model.geom_size[g]
        local = (obstacles - c) @ R
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            inside = (np.hypot(local[:, 0], local[:, 1]) <= size[0] - CLOUD_MARGIN_M) & \
                     (np.abs(local[:, 2]) <= size[1] - CLOUD_MARGIN_M)
            lowest = c[2] - abs(R[2, 2]) * size[1] - np.hypot(R[2, 0], R[2, 1]) * size[0]
        else:  # boxes (pads, fingers, palm)
            inside = np.all(np.abs(local) <= size - CLOUD_MARGIN_M, axis=1)
            lowest = c[2] - float(np.abs(R[2]) @ size)
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
        if lowest < -TABLE_PLANE_TOL_M:
            return f"{name} goes {-lowest * 1000:.1f} mm below the table plane"
        n = int(inside.sum())
        if n > CLOUD_MIN_POINTS:
            return f"{name} overlaps {n} observed points"
    return ""


def table_obstacles(cloud_m: np.ndarray) -> np.ndarray:
    """The points of an observed cloud that are not the table: above a plane fitted to its low points.

    The plane is fitted to the cloud itself (least squares on the points near the lowest band, twice with
    inliers), because a depth camera's scale error moves the whole table by a centimetre or more.
    """
    if len(cloud_m) < 3:
        return cloud_m
    low = cloud_m[cloud_m[:, 2] < np.quantile(cloud_m[:, 2], 0.3) + 0.02]
    coef = np.array([0.0, 0.0, float(np.median(low[:, 2]))])
    for _ in range(2):
        A = np.column_stack([low[:, 0], low[:, 1], np.ones(len(low))])
        residual = low[:, 2] - A @ coef
        keep = np.abs(residual) < TABLE_BAND_M
        if keep.sum() < 3:
            break
        coef = np.linalg.lstsq(A[keep], low[keep, 2], rcond=None)[0]
    height = cloud_m[:, 2] - (coef[0] * cloud_m[:, 0] + coef[1] * cloud_m[:, 1] + coef[2])
    return cloud_m[height > TABLE_BAND_M]


def _admissible(proposal: GraspProposal, gripper: GripperSpec, opening_m: float | None,
                timing: ExecutionTiming) -> tuple[str, float]:
    """Width and reachability; the opening the hand is checked at (the Refiner's approach opening)."""
    max_open = gripper.max_opening_m
    if proposal.width_m > max_open:
        return f"width {proposal.width_m:.3f} m exceeds the {max_open} m opening", 0.0
    reason = _reachability(np.asarray(proposal.pose), timing)
    if reason:
        return reason, 0.0
    if opening_m is None:  # the opening the Refiner approaches with
        opening_m = timing.approach_opening_m(proposal.width_m, max_open)
    return "", float(np.clip(opening_m, proposal.width_m, max_open))


def _poses(proposal: GraspProposal, timing: ExecutionTiming) -> tuple[tuple[str, np.ndarray], ...]:
    """The poses the hand passes: the Refiner's pre-grasp (``timing.pregrasp_back_m`` back along the approach) and the grasp."""
    T = np.asarray(proposal.pose)
    return (("pre-grasp", T @ translation(0.0, 0.0, -timing.pregrasp_back_m)), ("grasp", T))


def screen_proposal(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
                    proposal: GraspProposal, opening_m: float | None = None,
                    gripper: GripperSpec = BUILTIN_GRIPPER, timing: ExecutionTiming = ExecutionTiming()) -> ScreenResult:
    """Admit ``proposal`` if it fits the opening, is reachable and the open hand collides with nothing (truth).

    The hand is checked at the opening it will approach with (``opening_m``; default: the Refiner's,
    ``ExecutionTiming.approach_opening_m``): checking a wider hand than the one executed admits proposals
    whose finger then lands on the object during the approach. ``timing`` is the Refiner's (pre-grasp back-off).
    """
    reason, opening = _admissible(proposal, gripper, opening_m, timing)
    if reason:
        return ScreenResult(False, reason)
    for name, pose in _poses(proposal, timing):
        reason = _collision(model, probe, live, ids, pose, opening)
        if reason:
            return ScreenResult(False, f"collision at the {name} pose: {reason}")
    return ScreenResult(True, "admitted")


def screen_against_cloud(model: mujoco.MjModel, probe: mujoco.MjData, live: mujoco.MjData, ids: SceneIds,
                         proposal: GraspProposal, obstacles: np.ndarray, gripper: GripperSpec,
                         opening_m: float | None = None, timing: ExecutionTiming = ExecutionTiming()) -> ScreenResult:
    """Admit ``proposal`` by what a camera saw: ``obstacles`` (N, 3) base-frame points of the proposal view
    that are not the table (:func:`table_obstacles`)."""
    reason, opening = _admissible(proposal, gripper, opening_m, timing)
    if reason:
        return ScreenResult(False, reason)
    for name, pose in _poses(proposal, timing):
        reason = _cloud_collision(model, probe, live, ids, pose, opening, obstacles)
        if reason:
            return ScreenResult(False, f"collision at the {name} pose: {reason}")
    return ScreenResult(True, "admitted")
