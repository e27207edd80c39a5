"""VGN's grasp selection from the per-voxel predictions (corl2020 ``detection.process`` + ``select``).

Steps (spec section 1.4): Gaussian smoothing of quality (sigma 1 voxel, mode nearest); validity mask
(outside = tsdf > 0.5 dilated twice without entering inside = 1e-3 < tsdf < 0.5); width filter
1.33-9.33 voxels; threshold (default 0.9); non-maximum suppression with a size-4 maximum filter.
Each surviving voxel (i, j, k) is a grasp at (i, j, k) * voxel in the task frame (no +0.5, matching
how the training labels were snapped). Unlike the original, which permutes the grasps randomly, the
list is ordered by quality, best first, so the output is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from scipy.spatial.transform import Rotation

from .tsdf import VOXEL_SIZE_M

if TYPE_CHECKING:  # pragma: no cover
    from .network import VGNOutput

DEFAULT_THRESHOLD = 0.9
SMOOTHING_SIGMA_VOX = 1.0
MIN_WIDTH_VOX = 1.33
MAX_WIDTH_VOX = 9.33
NMS_SIZE_VOX = 4


@dataclass(frozen=True)
class VGNGrasp:
    """One VGN grasp in the task frame: palm-centre origin, ``rotation`` columns (x, closing y, approach z)."""

    position_task_m: np.ndarray
    rotation: np.ndarray
    width_m: float
    quality: float
    index: tuple[int, int, int]

    def pose_task(self) -> np.ndarray:
        """4x4 ``T_task_grasp`` in VGN's native frame."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position_task_m
        return T


def valid_quality(out: "VGNOutput", tsdf: np.ndarray, sigma_vox: float = SMOOTHING_SIGMA_VOX,
                  width_range_vox: tuple[float, float] = (MIN_WIDTH_VOX, MAX_WIDTH_VOX)) -> np.ndarray:
    """Smoothed quality with voxels away from observed free space near a surface, or of bad width, set to 0."""
    quality = ndimage.gaussian_filter(out.quality, sigma=sigma_vox, mode="nearest")
    outside = tsdf > 0.5
    inside = (tsdf > 1e-3) & (tsdf < 0.5)
    valid = ndimage.binary_dilation(outside, iterations=2, mask=~inside)
    quality[~valid] = 0.0
    lo, hi = width_range_vox
    quality[(out.width_vox < lo) | (out.width_vox > hi)] = 0.0
    return quality


def local_maxima(quality: np.ndarray, threshold: float, nms_size_vox: int = NMS_SIZE_VOX) -> np.ndarray:
    """(M, 3) voxel indices with quality >= threshold that equal their neighbourhood maximum."""
    q = np.where(quality < threshold, 0.0, quality)
    peak = ndimage.maximum_filter(q, size=nms_size_vox)
    return np.argwhere((q == peak) & (q > 0.0))


def select_grasps(out: "VGNOutput", tsdf: np.ndarray, threshold: float = DEFAULT_THRESHOLD,
                  voxel_size_m: float = VOXEL_SIZE_M) -> list[VGNGrasp]:
    """VGN's grasps above ``threshold``, best quality first (ties by voxel index)."""
    quality = valid_quality(out, tsdf)
    grasps = []
    for i, j, k in local_maxima(quality, threshold):
        rotation = Rotation.from_quat(out.quat_xyzw[i, j, k]).as_matrix()  # scipy order (x, y, z, w)
        grasps.append(VGNGrasp(
            position_task_m=np.array([i, j, k], dtype=np.float64) * voxel_size_m, rotation=rotation,
            width_m=float(out.width_vox[i, j, k] * voxel_size_m), quality=float(quality[i, j, k]),
            index=(int(i), int(j), int(k)),
        ))
    grasps.sort(key=lambda g: (-g.quality, g.index))
    return grasps
