"""Depth rendering: the ``sim-depth`` wrist camera and the proposal cameras (OpenGL via ``mujoco.Renderer``).

Headless rendering needs ``MUJOCO_GL=egl`` (or ``osmesa``) in the environment **before mujoco is first
imported**; :mod:`grasptune_sdk.sim` sets it when unset. Depth is metric z-depth along the optical axis; pixels
with no surface within the far plane (3 m) read 0.

Proposal views follow VGN's own simulated evaluation (shared/specs/proposal-generators.md section 1.3):
``n_views`` cameras on a circle of radius 0.6 m at 30 degrees from vertical, all looking at the centre of the
table top, 640x480 with f = 540 px, the 0.3 m workspace cube's corner at ``workspace_origin``.
Camera poses are ``T_world_camera`` in OpenCV axes (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np

from .hand import GROUP_HAND, GROUP_OCCLUDER, GROUP_SCENE
from .sensor_models import apply_depth_noise

if TYPE_CHECKING:  # pragma: no cover
    from .world import SimWorld

LOCAL_DEPTH_SIZE = 64
WRIST_NOISE_STREAM = 0x3D17
FAR_M = 3.0
WORKSPACE_SIZE_M = 0.3
TABLE_IN_WORKSPACE_M = 0.05  # VGN puts the table plane 5 cm above the cube's bottom face
# Converts a camera frame between OpenCV (y down, z forward) and MuJoCo/OpenGL (y up, looking along -z).
CV_TO_GL = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class ProposalViews:
    """Depth images for a proposal generator, all in the robot base (= world) frame.

    ``depth_m`` (V, H, W) float32 metres, 0 = no return; ``K`` (3, 3) pinhole intrinsics in the OpenCV pixel
    convention (pixel (u, v) centred at integer coordinates); ``T_world_camera`` (V, 4, 4) camera-to-world,
    OpenCV axes; ``workspace_origin`` (3,) the corner of the ``workspace_size_m`` cube (VGN's task frame, same
    orientation as the world).
    """

    depth_m: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    workspace_origin: np.ndarray
    workspace_size_m: float = WORKSPACE_SIZE_M

    def view_points(self, view: int, stride: int = 1) -> np.ndarray:
        """(N, 3) base-frame points back-projected from one view's valid pixels."""
        depth = self.depth_m[view][::stride, ::stride]
        h, w = self.depth_m.shape[1:]
        v, u = np.mgrid[0:h:stride, 0:w:stride]
        valid = depth > 0
        z = depth[valid].astype(np.float64)
        x = (u[valid] - self.K[0, 2]) / self.K[0, 0] * z
        y = (v[valid] - self.K[1, 2]) / self.K[1, 1] * z
        pts_cam = np.stack([x, y, z], axis=1)
        T = self.T_world_camera[view]
        return pts_cam @ T[:3, :3].T + T[:3, 3]

    def point_cloud(self, stride: int = 1, crop_to_workspace: bool = True) -> np.ndarray:
        """(N, 3) base-frame points fused from every view, optionally cropped to the workspace cube."""
        pts = np.concatenate([self.view_points(i, stride) for i in range(len(self.depth_m))], axis=0)
        if crop_to_workspace:
            lo, hi = self.workspace_origin, self.workspace_origin + self.workspace_size_m
            pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
        return pts


def look_at_cv(eye: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """``T_world_camera`` (OpenCV axes) of a camera at ``eye`` looking at ``target`` with world ``up``."""
    z = np.asarray(target, dtype=np.float64) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


def circle_camera_poses(n_views: int, target: np.ndarray, radius_m: float = 0.6,
                        polar_rad: float = math.pi / 6, phase_rad: float = 0.0) -> np.ndarray:
    """(n, 4, 4) OpenCV camera poses evenly spaced in azimuth on a circle around ``target``, as VGN."""
    poses = []
    for k in range(n_views):
        phi = phase_rad + 2.0 * math.pi * k / n_views
        offset = radius_m * np.array([math.sin(polar_rad) * math.cos(phi), math.sin(polar_rad) * math.sin(phi),
                                      math.cos(polar_rad)])
        poses.append(look_at_cv(np.asarray(target) + offset, target))
    return np.stack(poses)


def intrinsics(width: int, height: int, focal_px: float) -> np.ndarray:
    """K of MuJoCo's symmetric pinhole: principal point at the image centre in OpenCV pixel coordinates."""
    return np.array([[focal_px, 0.0, (width - 1) / 2.0], [0.0, focal_px, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def ensure_headless_gl() -> None:
    """Make ``mujoco.Renderer`` use EGL when mujoco was imported without ``MUJOCO_GL`` and there is no display.

    mujoco picks its GL backend once, at import; if something imported it before :mod:`grasptune_sdk.sim` could
    set ``MUJOCO_GL=egl``, it falls back to GLFW, which cannot start without an X display.
    """
    import os
    import sys

    from mujoco.rendering.classic import gl_context

    chosen = getattr(gl_context, "_MUJOCO_GL", "egl")
    if chosen in ("", "glfw", "enable", "enabled", "on", "true", "1") and sys.platform.startswith("linux") \
            and not os.environ.get("DISPLAY"):
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext


class SizedRenderer:
    """One image size of a model's shared ``mujoco.Renderer``: the ``mujoco.Renderer`` API at ``width`` x
    ``height``.

    Every ``mujoco.Renderer`` of a model uploads the whole model to its own OpenGL context (~0.1 s, most of it
    the two 70,000-vertex taxel plates, which are never drawn), and every image, whatever its size, is drawn
    into the same offscreen framebuffer of ``offwidth`` x ``offheight`` from its corner. So one renderer at the
    framebuffer's size serves every image size of the model, pixel for pixel what a renderer of that size
    draws: this sets the base renderer's image rectangle before each ``render``. The attributes it sets are
    the ones ``mujoco.Renderer.__init__`` sets from ``width`` and ``height``; ``tests/sim/test_sim_depth.py``
    checks the images against a dedicated renderer of each size, so a MuJoCo release that changes them fails
    there, not silently.
    """

    def __init__(self, base: mujoco.Renderer, width: int, height: int) -> None:
        vis = base.model.vis.global_
        if not (0 < width <= vis.offwidth and 0 < height <= vis.offheight):
            raise ValueError(f"{width}x{height} does not fit the offscreen framebuffer "
                             f"({vis.offwidth}x{vis.offheight})")
        self._base, self._width, self._height = base, int(width), int(height)
        self._rect = mujoco.MjrRect(0, 0, self._width, self._height)

    @property
    def width(self) -> int:
        return self._width

    @property
    def height(self) -> int:
        return self._height

    def __getattr__(self, name: str):  # enable_depth_rendering, update_scene, scene, model, ...
        return getattr(self._base, name)

    def render(self, *, out: np.ndarray | None = None) -> np.ndarray:
        b = self._base
        b._width, b._height, b._rect = self._width, self._height, self._rect
        return b.render(out=out)

    def close(self) -> None:
        """Nothing to release: the world closes the shared renderer."""


def scene_option(*groups: int) -> mujoco.MjvOption:
    """A visual option drawing only the given geom groups."""
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 0
    for g in groups:
        opt.geomgroup[g] = 1
    return opt


# The taxel plates (GROUP_PLATE) coincide with the pads and are never drawn.
WRIST_GROUPS = (GROUP_SCENE, GROUP_HAND)  # occluders are not physical: the wrist camera never sees them
PROPOSAL_GROUPS = (GROUP_SCENE, GROUP_OCCLUDER)  # the scene as the generator sees it, before the arm moves in


def render_depth(renderer: mujoco.Renderer, data: mujoco.MjData, camera: int | str,
                 option: mujoco.MjvOption) -> np.ndarray:
    """Metric depth (H, W) float32 from a model camera; background (beyond the far plane) set to 0."""
    renderer.enable_depth_rendering()
    renderer.update_scene(data, camera=camera, scene_option=option)
    depth = renderer.render()
    depth[depth >= FAR_M * 0.999] = 0.0
    return depth


def render_segmentation(renderer: mujoco.Renderer, data: mujoco.MjData, camera: int | str,
                        option: mujoco.MjvOption) -> np.ndarray:
    """(H, W) geom id per pixel (-1 = none)."""
    renderer.disable_depth_rendering()
    renderer.enable_segmentation_rendering()
    try:
        renderer.update_scene(data, camera=camera, scene_option=option)
        seg = renderer.render()
    finally:
        renderer.disable_segmentation_rendering()
    ids = seg[..., 0].copy()
    ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
    return ids


def place_camera(model: mujoco.MjModel, data: mujoco.MjData, cam_id: int, T_world_camera_cv: np.ndarray,
                 height: int, focal_px: float) -> None:
    """Move the world-fixed ``proposal`` camera to an OpenCV pose and set its vertical field of view."""
    R_gl = T_world_camera_cv[:3, :3] @ CV_TO_GL
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R_gl).ravel())
    model.cam_pos[cam_id] = T_world_camera_cv[:3, 3]
    model.cam_quat[cam_id] = q
    model.cam_fovy[cam_id] = math.degrees(2.0 * math.atan(height / 2.0 / focal_px))
    mujoco.mj_camlight(model, data)


class WristDepthCamera:
    """The policy's local depth view D_t: (64, 64) float32 metres from the hand-mounted camera (with the
    world's wrist-depth noise, seeded per episode).

    The camera sits at the palm centre looking along the TCP +z (approach), image right = TCP +y (toward the
    right finger), image up = TCP +x; 60 degree field of view; fingers and scene visible, occluders not.
    """

    name: ClassVar[str] = "sim-depth"
    resources: ClassVar[tuple[str, ...]] = ("world",)
    requires: ClassVar[tuple[str, ...]] = ("mujoco",)

    def __init__(self, world: "SimWorld") -> None:
        self._world = world
        self._option = scene_option(*WRIST_GROUPS)
        self._rng = np.random.default_rng(0)

    def begin_episode(self, seed: int) -> None:
        """Seed this episode's depth noise (called by the world's ``reset``)."""
        self._rng = np.random.default_rng([int(seed), WRIST_NOISE_STREAM])

    def peek(self) -> np.ndarray:
        """The exact depth image now, for observers (replays): the episode's noise stream stays untouched."""
        w = self._world
        mujoco.mj_kinematics(w.model, w.data)  # poses of this instant, not of the last substep's start
        mujoco.mj_camlight(w.model, w.data)
        renderer = w.renderer(LOCAL_DEPTH_SIZE, LOCAL_DEPTH_SIZE)
        return render_depth(renderer, w.data, w.ids.wrist_camera, self._option)

    def local_depth(self) -> np.ndarray:
        depth = self.peek()
        noise = self._world.config.wrist_depth_noise
        return depth if noise is None else apply_depth_noise(depth, noise, self._rng)

    def close(self) -> None:
        """Nothing to release: the world owns the renderers."""

    def __enter__(self) -> "WristDepthCamera":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
