"""Floating occluders for the proposal stage, sized to a nominal target-projection coverage.

The paper's occluders are floating and non-colliding, so they change what the proposal generator sees but not
the contact dynamics. Here one thin box is placed between the primary proposal camera (view 0) and the object,
parallel to the image plane. Because a plane parallel to the image projects without distortion, its straight
edge can be put exactly where a chosen fraction of the object's silhouette lies behind it: the edge comes in
from a random image direction and sits at the ``1 - coverage`` quantile of the silhouette pixels along that
direction. The achieved coverage is then measured by rendering, and recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

OCCLUDER_THICKNESS_M = 0.002
MARGIN_PX = 12.0
PARK_POS_M = (0.0, 0.0, -10.0)  # far beyond every camera's far plane


@dataclass(frozen=True)
class OccluderPlacement:
    """Pose and half-size of the occluder box (base frame), or ``active=False`` when none is used."""

    active: bool
    pos_m: np.ndarray
    quat_wxyz: np.ndarray
    half_size_m: np.ndarray


def plan_occluder(target_mask: np.ndarray, coverage: float, K: np.ndarray, T_world_camera: np.ndarray,
                  rng: np.random.Generator, depth_range_m: tuple[float, float] = (0.25, 0.40)) -> OccluderPlacement:
    """Place a box in front of the camera covering ``coverage`` of the ``True`` pixels of ``target_mask``.

    ``T_world_camera`` is OpenCV-axes camera-to-world; the box lies at a random depth in ``depth_range_m``.
    """
    if coverage <= 0.0 or not target_mask.any():
        return parked()
    v, u = np.nonzero(target_mask)
    pix = np.stack([u, v], axis=1).astype(np.float64)
    angle = rng.uniform(0.0, 2.0 * math.pi)
    n = np.array([math.cos(angle), math.sin(angle)])  # the occluder covers pixels far along n
    t = np.array([-n[1], n[0]])
    s, p = pix @ n, pix @ t
    # the covered set is {s >= edge}; pixels are unit squares, so centres with s >= edge are the covered ones
    edge = float(np.quantile(s, 1.0 - coverage))
    s_hi, p_lo, p_hi = s.max() + MARGIN_PX, p.min() - MARGIN_PX, p.max() + MARGIN_PX
    depth = rng.uniform(*depth_range_m)
    # image-plane rectangle -> metres on the plane z = depth (camera frame)
    f = K[0, 0]
    centre_px = n * (edge + s_hi) / 2.0 + t * (p_lo + p_hi) / 2.0
    half_n_m = (s_hi - edge) / 2.0 * depth / f
    half_t_m = (p_hi - p_lo) / 2.0 * depth / f
    centre_cam = np.array([(centre_px[0] - K[0, 2]) / f * depth, (centre_px[1] - K[1, 2]) / K[1, 1] * depth, depth])
    # box axes in the camera frame: x along n, y along t (both in the image plane), z along the optical axis
    R_cam_box = np.array([[n[0], t[0], 0.0], [n[1], t[1], 0.0], [0.0, 0.0, 1.0]])
    R = T_world_camera[:3, :3] @ R_cam_box
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    pos = T_world_camera[:3, :3] @ centre_cam + T_world_camera[:3, 3]
    # push the near face onto the chosen plane so the box's silhouette is exactly the planned rectangle
    pos = pos + T_world_camera[:3, 2] * OCCLUDER_THICKNESS_M / 2.0
    return OccluderPlacement(True, pos, q, np.array([half_n_m, half_t_m, OCCLUDER_THICKNESS_M / 2.0]))


def parked() -> OccluderPlacement:
    return OccluderPlacement(False, np.array(PARK_POS_M), np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.01, 0.01, 0.002]))


def apply_occluder(model: mujoco.MjModel, geom_id: int, placement: OccluderPlacement) -> None:
    """Write the placement into the (static, world-body) occluder geom."""
    # compiled with an identity quaternion, the geom is flagged "same rotation as its body" and kinematics
    # would ignore the new orientation
    model.geom_sameframe[geom_id] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)
    model.geom_pos[geom_id] = placement.pos_m
    model.geom_quat[geom_id] = placement.quat_wxyz
    model.geom_size[geom_id] = placement.half_size_m
    model.geom_rbound[geom_id] = float(np.linalg.norm(placement.half_size_m))
    model.geom_aabb[geom_id] = np.concatenate([np.zeros(3), placement.half_size_m])


def coverage_of(target_ids: np.ndarray, seg_without: np.ndarray, seg_with: np.ndarray) -> float:
    """Fraction of the target's visible pixels (without occluder) that the occluder hides."""
    target_before = np.isin(seg_without, target_ids)
    if not target_before.any():
        return 0.0
    still_visible = np.isin(seg_with, target_ids) & target_before
    return float(1.0 - still_visible.sum() / target_before.sum())
