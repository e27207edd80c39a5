"""The proposal stage's rendering: occluder placement for a nominal coverage, and depth views.

Both work on a world's model/data through the world-fixed ``proposal`` camera, re-posed per view.
View 0 of :func:`~.depth.circle_camera_poses` is the primary camera: the realistic world's generators see only
it, and the occluder is sized for it (a multi-view fusion, ``--views 6``, sees around the occluder).
"""

from __future__ import annotations

import mujoco
import numpy as np

from .depth import (PROPOSAL_GROUPS, ProposalViews, intrinsics, place_camera, render_depth, render_segmentation,
                    scene_option)
from .occlusion import OccluderPlacement, apply_occluder, coverage_of, plan_occluder
from .scene import SceneIds


def place_occluder_for_coverage(model: mujoco.MjModel, data: mujoco.MjData, ids: SceneIds,
                                renderer: mujoco.Renderer, coverage: float, rng: np.random.Generator,
                                T_world_camera: np.ndarray, focal_px: float) -> tuple[OccluderPlacement, float]:
    """Plan, apply and measure the occluder for one camera; returns the placement and achieved coverage."""
    h, w = renderer.height, renderer.width
    place_camera(model, data, ids.proposal_camera, T_world_camera, h, focal_px)
    opt = scene_option(*PROPOSAL_GROUPS)
    seg_without = render_segmentation(renderer, data, ids.proposal_camera, opt)
    target = np.isin(seg_without, ids.object_geoms)
    placement = plan_occluder(target, coverage, intrinsics(w, h, focal_px), T_world_camera, rng)
    apply_occluder(model, ids.occluder_geom, placement)
    mujoco.mj_forward(model, data)
    seg_with = render_segmentation(renderer, data, ids.proposal_camera, opt)
    return placement, coverage_of(ids.object_geoms, seg_without, seg_with)


def render_views(model: mujoco.MjModel, data: mujoco.MjData, ids: SceneIds, renderer: mujoco.Renderer,
                 poses: np.ndarray, focal_px: float) -> np.ndarray:
    """(V, H, W) float32 metric depth, one image per OpenCV camera pose in ``poses``."""
    opt = scene_option(*PROPOSAL_GROUPS)
    mujoco.mj_kinematics(model, data)
    depth = []
    for T in poses:
        place_camera(model, data, ids.proposal_camera, T, renderer.height, focal_px)
        depth.append(render_depth(renderer, data, ids.proposal_camera, opt))
    return np.stack(depth)


def visible_object_points(model: mujoco.MjModel, data: mujoco.MjData, ids: SceneIds, renderer: mujoco.Renderer,
                          views: ProposalViews, view: int = 0) -> np.ndarray:
    """(N, 3) base-frame points of ``views`` (as returned, noise included) on pixels where the object shows.

    The mask is the renderer's segmentation (a perfect instance mask): the oracle's stand-in for "the object
    points a generator's segmentation would hand it".
    """
    h, w = views.depth_m.shape[1:]
    if (renderer.height, renderer.width) != (h, w):
        raise ValueError(f"renderer is {renderer.width}x{renderer.height}, views are {w}x{h}")
    place_camera(model, data, ids.proposal_camera, views.T_world_camera[view], h, float(views.K[0, 0]))
    seg = render_segmentation(renderer, data, ids.proposal_camera, scene_option(*PROPOSAL_GROUPS))
    masked = ProposalViews(np.where(np.isin(seg, ids.object_geoms), views.depth_m[view], 0.0)[None],
                           views.K, views.T_world_camera[view:view + 1], views.workspace_origin)
    return masked.view_points(0)
