"""VGN proposal adapter (proposal ``vgn``): depth views -> TSDF -> network -> grasps -> canonical TCP.

VGN's grasp frame: ``R[:, 2]`` approach, ``R[:, 1]`` closing, origin at the palm centre with the
fingertip ends 0.05 m ahead (VGN's finger depth). Canonical TCP: ``C = I``, ``a = 0.05 - pad_offset_m``
(spec section 5), then ``T_base_tcp = T_base_world @ T_world_task @ T_task_grasp @ trans(0, 0, a)``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.types import BUILTIN_GRIPPER, GraspProposal, GripperSpec

from ..common import (
    VGN_FRAME, check_pose, check_threshold, check_top_k, check_weights, make_proposal, native_to_tcp_pose,
    resolve_pad_offset, select,
)
from .postprocess import DEFAULT_THRESHOLD, VGNGrasp, select_grasps
from .tsdf import TSDFGrid, check_views, integrate

if TYPE_CHECKING:  # pragma: no cover
    from .network import VGNNet

INPUT_KEYS = ("depth", "K", "T_world_camera", "workspace_origin")


def grasp_to_proposal(grasp: VGNGrasp, T_base_task: np.ndarray, pad_offset_m: float, gripper: GripperSpec,
                      source: str = "vgn") -> GraspProposal:
    """One VGN grasp (task frame) as a canonical base-frame proposal, width clipped to ``gripper``."""
    T_task_tcp = native_to_tcp_pose(grasp.pose_task(), VGN_FRAME, pad_offset_m)
    return make_proposal(T_base_task @ T_task_tcp, grasp.width_m, grasp.quality, source, gripper)


def load_views_file(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The ``propose vgn --input`` .npz: keys depth (V,H,W) m, K (3,3), T_world_camera (V,4,4), workspace_origin (3,)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError("path", str(p), "an existing .npz with keys " + ", ".join(INPUT_KEYS))
    try:
        data = np.load(p, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InvalidInputError("path", str(p), "a numpy .npz file", hint=str(exc)) from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise InvalidInputError("path", f"{p.name} holds one array", "an .npz with keys " + ", ".join(INPUT_KEYS))
    with data:
        missing = [k for k in INPUT_KEYS if k not in data.files]
        if missing:
            raise InvalidInputError("path", f"{p.name} lacks keys {missing}", "an .npz with keys " + ", ".join(INPUT_KEYS))
        return {k: data[k] for k in INPUT_KEYS}

class VGNAdapter:
    """VGN (Breyer et al. 2020) on fused depth views, pretrained vgn_conv.pth, CPU."""

    name: ClassVar[str] = "vgn"
    requires: ClassVar[tuple[str, ...]] = ("open3d",)

    def __init__(
        self, weights: str | None = None, pad_offset_m: float | None = None, gripper: GripperSpec = BUILTIN_GRIPPER,
        threshold: float | None = None, top_k: int | None = None,
    ) -> None:
        self.weights = check_weights(weights, "vgn/vgn_conv.pth")
        self.gripper = gripper
        self.pad_offset_m = resolve_pad_offset(pad_offset_m, gripper)
        # The 0.9 quality cut is part of VGN's own post-processing (corl2020), hence the default.
        self.threshold = DEFAULT_THRESHOLD if threshold is None else check_threshold(threshold)
        self.top_k = check_top_k(top_k)
        self._net: "VGNNet | None" = None

    @property
    def net(self) -> "VGNNet":
        """The network, loaded (strictly) on first use; torch is imported only then."""
        if self._net is None:
            from .network import load_vgn

            self._net = load_vgn(self.weights)
        return self._net

    def from_views(self, depth: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray,
                   workspace_origin: np.ndarray) -> list[GraspProposal]:
        """Grasps from depth views (V,H,W) m, K (3,3), OpenCV ``T_world_camera`` (V,4,4), cube corner (3,).

        Returns world-frame proposals, best VGN quality first.
        """
        views = check_views(depth, K, T_world_camera, workspace_origin)
        return self.from_tsdf(integrate(views))

    def from_tsdf(self, tsdf: TSDFGrid, T_base_world: np.ndarray | None = None) -> list[GraspProposal]:
        """Grasps from an already fused grid; ``T_base_world`` maps the grid's world frame to the base."""
        from .network import predict

        T_base_task = (np.eye(4) if T_base_world is None else T_base_world) @ tsdf.T_world_task
        grasps = select_grasps(predict(self.net, tsdf.values), tsdf.values, self.threshold, tsdf.voxel_size_m)
        proposals = [grasp_to_proposal(g, T_base_task, self.pad_offset_m, self.gripper, self.name) for g in grasps]
        return select(proposals, None, self.top_k)  # the threshold was applied inside VGN's selection

    def from_file(self, path: str, camera_pose: np.ndarray | None = None) -> list[GraspProposal]:
        """Run VGN on a saved views .npz (:data:`INPUT_KEYS`).

        ``camera_pose``, if given, is ``T_base_world``: the file's poses are world frame, the result base frame.
        """
        T_base_world = None if camera_pose is None else check_pose(camera_pose, "camera_pose")
        data = load_views_file(path)
        views = check_views(data["depth"], data["K"], data["T_world_camera"], data["workspace_origin"])
        return self.from_tsdf(integrate(views), T_base_world)

    def propose_sim(self, world, scene, rng: np.random.Generator) -> list[GraspProposal]:
        """The benchmark hook: VGN on ``world.proposal_views()`` (the world's cameras: one noisy view in the
        realistic world, VGN's own six-camera layout with ``--views 6``), best first, for the world's gripper.

        ``world``/``scene`` are duck-typed (a SimWorld and its SceneInfo); VGN is deterministic, so ``rng``
        is unused.
        """
        self.gripper = world.gripper.spec  # proposals for the gripper that executes them
        views = world.proposal_views()
        return self.from_views(views.depth_m, views.K, views.T_world_camera, views.workspace_origin)


def register(registry) -> None:
    registry.add("proposal", VGNAdapter)
