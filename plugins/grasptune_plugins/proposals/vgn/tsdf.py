"""TSDF fusion of depth views into VGN's 40^3 input grid, with open3d as VGN itself does.

The task frame is the corner of a 0.3 m cube with axes parallel to the world frame, which must be
gravity-up (VGN was trained with z up and the table at z = 0.05 m of the task frame, so put
``workspace_origin = (x0, y0, table_height - 0.05)``). Voxel = 0.3 / 40 = 7.5 mm, truncation 4 voxels.
Grid values follow VGN's ``extract_voxel_point_cloud`` mapping (spec section 1.3):
``(tsdf_norm + 1) / 2`` where the volume has weight and ``|tsdf_norm| < 0.98``, else 0, so
0 = unobserved or far from a surface, ~0.5 = on the surface, > 0.5 = observed free space.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass

import numpy as np

from grasptune_sdk.errors import InvalidInputError, MissingDependencyError, PluginError
from grasptune_sdk.geometry import invert, translation

from ..common import check_array, check_pose

CUBE_SIZE_M = 0.3
RESOLUTION = 40
VOXEL_SIZE_M = CUBE_SIZE_M / RESOLUTION
SDF_TRUNC_M = 4 * VOXEL_SIZE_M
DEPTH_TRUNC_M = 2.0  # corl2020 integration cut-off


@dataclass(frozen=True)
class DepthViews:
    """Validated input: ``depth_m`` (V,H,W) float32 (0 = no return), ``K`` (3,3), ``T_world_camera`` (V,4,4)
    with OpenCV camera axes (x right, y down, z forward), ``workspace_origin_m`` (3,) world frame."""

    depth_m: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    workspace_origin_m: np.ndarray

    @property
    def T_world_task(self) -> np.ndarray:
        return translation(*self.workspace_origin_m)


@dataclass(frozen=True)
class TSDFGrid:
    """VGN network input: ``values`` (40,40,40) float32 indexed (i,j,k) along task x,y,z; task frame pose."""

    values: np.ndarray
    T_world_task: np.ndarray
    voxel_size_m: float = VOXEL_SIZE_M


def check_views(depth: object, K: object, T_world_camera: object, workspace_origin: object) -> DepthViews:
    """Validate shapes and values; non-finite depth pixels count as no return (0)."""
    try:
        d = np.asarray(depth, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError("depth", type(depth).__name__, "a (V, H, W) array of metres") from None
    if d.ndim != 3 or min(d.shape) < 1:
        raise InvalidInputError("depth", f"shape {d.shape}", "shape (V, H, W) in metres")
    d = np.where(np.isfinite(d), d, 0.0)
    if np.any(d < 0):
        raise InvalidInputError("depth", f"min {d.min():.4g} m", "depths >= 0 m (0 or NaN = no return)")
    K_arr = check_array(K, "K", (3, 3))
    if not (K_arr[0, 0] > 0 and K_arr[1, 1] > 0 and np.allclose(K_arr[2], [0, 0, 1])):
        raise InvalidInputError("K", K_arr.tolist(), "a pinhole matrix [[fx,0,cx],[0,fy,cy],[0,0,1]] with fx, fy > 0")
    T = check_array(T_world_camera, "T_world_camera", (d.shape[0], 4, 4))
    T = np.stack([check_pose(t, f"T_world_camera[{v}]") for v, t in enumerate(T)])
    origin = check_array(workspace_origin, "workspace_origin", (3,))
    return DepthViews(d.astype(np.float32), K_arr, T, origin)


def import_open3d():
    """open3d, or a clear error (it is an optional extra, and needs the system libusb-1.0)."""
    if importlib.util.find_spec("open3d") is None:
        raise MissingDependencyError("open3d", "vgn", "VGN's TSDF fusion")
    try:
        return importlib.import_module("open3d")
    except ImportError as exc:
        raise PluginError(
            f"open3d is installed but failed to import ({exc}); on Debian/Ubuntu: apt-get install libusb-1.0-0 libgomp1"
        ) from exc


def integrate(views: DepthViews, depth_trunc_m: float = DEPTH_TRUNC_M) -> TSDFGrid:
    """Fuse every view into a 0.3 m, 40^3 ``UniformTSDFVolume`` and extract VGN's grid."""
    o3d = import_open3d()
    volume = o3d.pipelines.integration.UniformTSDFVolume(
        length=CUBE_SIZE_M, resolution=RESOLUTION, sdf_trunc=SDF_TRUNC_M,
        color_type=o3d.pipelines.integration.TSDFVolumeColorType.NoColor,
    )
    _, height, width = views.depth_m.shape
    K = views.K
    intrinsic = o3d.camera.PinholeCameraIntrinsic(width, height, K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    T_task_world = invert(views.T_world_task)
    colour = o3d.geometry.Image(np.zeros((height, width, 3), dtype=np.uint8))  # NoColor still wants an RGBD pair
    for depth, T_world_camera in zip(views.depth_m, views.T_world_camera):
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            colour, o3d.geometry.Image(np.ascontiguousarray(depth)), depth_scale=1.0,
            depth_trunc=depth_trunc_m, convert_rgb_to_intensity=False,
        )
        # open3d wants the extrinsic camera <- volume, i.e. inv(T_task_camera).
        volume.integrate(rgbd, intrinsic, invert(T_task_world @ T_world_camera))
    return TSDFGrid(grid_from_volume(volume), views.T_world_task)


def grid_from_volume(volume) -> np.ndarray:
    """VGN's (40,40,40) grid from the volume's voxel cloud: index floor(p / voxel), value = colour red."""
    cloud = volume.extract_voxel_point_cloud()
    points = np.asarray(cloud.points)
    values = np.asarray(cloud.colors)[:, 0] if len(points) else np.zeros(0)
    grid = np.zeros((RESOLUTION,) * 3, dtype=np.float32)
    if len(points):
        idx = np.clip(np.floor(points / VOXEL_SIZE_M).astype(int), 0, RESOLUTION - 1)
        grid[idx[:, 0], idx[:, 1], idx[:, 2]] = values
    return grid
