"""``SimWorld``: one MuJoCo scene (table, hand, one object, one occluder) and its episode logic.

Physics (model, data, servo, tactile, depth) lives in the sibling modules and the compiled scenes in
:mod:`.model_cache`; this module owns the per-episode randomisation and the public entry points the Refiner and
eval runner call.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from ..errors import InvalidInputError, NoGraspError
from ..execution import ExecutionTiming
from ..geometry import apply_residual
from ..types import GraspProposal
from .arm import MAX_GRIP_FORCE_N, SimArm, mat_to_quat
from .catalogue import ObjectModel, builtin_catalogue
from .depth import (TABLE_IN_WORKSPACE_M, WORKSPACE_SIZE_M, ProposalViews, SizedRenderer, WristDepthCamera,
                    circle_camera_poses, intrinsics)
from .episode import EpisodeSpec, SceneInfo, draw_episode
from .judge import PrivilegedState, judge_hold, object_pose, privileged_state
from .model_cache import CompiledScene, ModelCache
from .occlusion import apply_occluder, parked
from .oracle import oracle_grasp
from .oracle_error import apply_oracle_error
from .physics_draw import PhysicsDraw, draw_physics
from .proposal import place_occluder_for_coverage, render_views, visible_object_points
from .scene import SceneIds, pad_solref_tc_s
from .screen import ScreenResult, screen_against_cloud, screen_proposal, table_obstacles
from .sensor_models import apply_depth_noise
from .settle import SettleCache, settle
from .tactile import SimTactile, TaxelLayout, check_grid_shape
from ..world_config import OracleError, WorldConfig, world_config

PARK_POSE_BASE = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.45], [0, 0, 0, 1]])  # top-down, high
DEFAULT_VIEWS = dict(width=640, height=480, focal_px=540.0, radius_m=0.6, polar_rad=math.pi / 6)
DEPTH_NOISE_STREAM = 0xDE97


class SimWorld:
    """The MuJoCo world: ``reset`` an episode, then drive ``arm`` / read ``tactile`` and ``camera``.

    ``tactile_shape`` is (200, 350) or (100, 175) taxels per pad; ``objects_dir`` a folder of
    ``<category>.obj|.stl`` meshes (metres, z up) with an optional ``objects.json`` replacing the built-in
    catalogue; ``grip_force_n`` the grip force of worlds that do not draw one per trial (the ideal world);
    ``world`` a named :class:`~.world_config.WorldConfig` (``realistic``, the default, or ``ideal``) and
    ``views`` overrides its number of fused proposal cameras.
    """

    def __init__(self, tactile_shape: tuple[int, int] = (200, 350), objects_dir: str | os.PathLike[str] | None = None,
                 grip_force_n: float = 10.0, cache_dir: str | os.PathLike[str] | None = None,
                 world: str | WorldConfig | None = None, views: int | None = None) -> None:
        self.tactile_shape = check_grid_shape(tactile_shape)
        self.config = world_config(world).with_views(views)
        self.gripper = self.config.gripper
        force = float(grip_force_n)
        if not (math.isfinite(force) and 0.0 < force <= MAX_GRIP_FORCE_N):
            raise InvalidInputError("grip_force_n", grip_force_n, f"(0, {MAX_GRIP_FORCE_N}] newtons")
        self.grip_force_n = force
        self._settled = SettleCache()
        self._occluders: dict[tuple, tuple] = {}
        self._views_cache: dict[tuple, ProposalViews] = {}
        self._obstacles = None
        self._physics: PhysicsDraw | None = None
        if objects_dir is None:
            self._catalogue: dict[str, ObjectModel] = builtin_catalogue(self.config.shapes)
        else:
            from .meshes import load_objects_dir

            self._catalogue = load_objects_dir(Path(objects_dir), cache_dir=cache_dir)
        self._models = ModelCache(self._catalogue, self.tactile_shape, self.grip_force_n, self.config)
        self._entry: CompiledScene | None = None
        self._scene: SceneInfo | None = None
        self._rest_com_z = 0.0
        self.mount_pose_base = PARK_POSE_BASE.copy()
        self._sensors: list = []  # simulated tactile backends built on this world (begin_episode at each reset)
        self._tactile: SimTactile | None = None
        self.arm = SimArm(self)
        self.camera = WristDepthCamera(self)
        self._closed = False

    @property
    def tactile(self) -> SimTactile:
        """The world's own ``sim-indentation`` backend (built on first use; ``--tactile`` builds others)."""
        if self._tactile is None:
            self._tactile = SimTactile(self)
        return self._tactile

    def attach_sensor(self, sensor) -> None:
        """Called by a simulated tactile backend built on this world: ``reset`` then starts its episodes too."""
        if sensor not in self._sensors:
            self._sensors.append(sensor)

    # -- model plumbing used by the backends ------------------------------------------------------------
    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(self._catalogue)

    @property
    def model(self) -> mujoco.MjModel:
        return self._require().model

    @property
    def data(self) -> mujoco.MjData:
        return self._require().data

    @property
    def ids(self) -> SceneIds:
        return self._require().ids

    @property
    def taxel_layouts(self) -> tuple[TaxelLayout, TaxelLayout]:
        return self._require().layouts

    @property
    def scene(self) -> SceneInfo:
        self._require()
        assert self._scene is not None
        return self._scene

    def renderer(self, width: int, height: int) -> SizedRenderer:
        """A renderer of the current model at this size (the ``mujoco.Renderer`` API), created once and reused;
        all sizes share one OpenGL upload of the model (:class:`~.depth.SizedRenderer`)."""
        return self._require().renderer(width, height)

    def _require(self) -> CompiledScene:
        if self._closed:
            raise RuntimeError("SimWorld is closed")
        if self._entry is None:
            raise RuntimeError("call SimWorld.reset(EpisodeSpec(...)) first")
        return self._entry

    # -- episodes ---------------------------------------------------------------------------------------
    def reset(self, spec: EpisodeSpec) -> SceneInfo:
        """Start an episode: object settled on the table, hand parked high with open fingers, occluder placed."""
        if self._closed:
            raise RuntimeError("SimWorld is closed")
        draw = draw_episode(spec, self.categories, self.config.pad_friction_range)
        friction, mass_scale, xy, yaw, rng = draw.friction, draw.mass_scale, draw.xy_m, draw.yaw_rad, draw.rng

        entry = self._entry = self._models.get(spec.category)
        self._views_cache.clear()
        self._obstacles: np.ndarray | None = None
        m, d, ids = entry.model, entry.data, entry.ids
        mass = entry.nominal_mass * mass_scale
        phys = draw_physics(self.config, spec.seed, friction, mass, entry.half_extent_m, self.grip_force_n)
        self._physics = phys
        tc = pad_solref_tc_s(mass)
        m.body_mass[ids.object_body] = mass
        m.body_inertia[ids.object_body] = entry.nominal_inertia * mass_scale
        m.geom_friction[ids.object_geoms, 0] = friction
        for g in ids.pad_geoms:
            m.geom_friction[g, 0] = friction
            m.geom_solref[g] = (tc, 1.0)
        self._apply_realistic_physics(entry, phys)
        apply_occluder(m, ids.occluder_geom, parked())
        mujoco.mj_setConst(m, d)  # mass-dependent constants (invweight) as a fresh compile would have them

        mujoco.mj_resetData(m, d)
        self.mount_pose_base = PARK_POSE_BASE.copy()
        d.mocap_pos[ids.mount_mocap] = PARK_POSE_BASE[:3, 3]
        d.mocap_quat[ids.mount_mocap] = mat_to_quat(PARK_POSE_BASE[:3, :3])
        q_open = self.gripper.spec.max_opening_m / 2
        for adr, act in zip(ids.finger_qpos, ids.act_fingers):
            d.qpos[adr] = q_open
            d.ctrl[act] = q_open
            m.actuator_forcerange[act] = (-phys.grip_force_n, phys.grip_force_n)
        self.arm.reset_fingers(q_open * 2)
        o = ids.object_qpos
        d.qpos[o:o + 3] = (xy[0], xy[1], -entry.lowest_z_m + 0.0005)
        d.qpos[o + 3:o + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        mujoco.mj_forward(m, d)
        key = (spec, self.config.name)
        if not self._settled.restore(key, m, d):
            settle(m, d, ids, self.config.settle_max_s)
            self._settled.store(key, m, d)
        mujoco.mj_forward(m, d)
        self._rest_com_z = float(d.xipos[ids.object_body][2])
        for sensor in self._sensors:
            sensor.begin_episode(spec.seed)
        self.camera.begin_episode(spec.seed)

        placement, achieved = parked(), 0.0
        if spec.occlusion > 0:
            placement, achieved = self._place_occluder(key, spec, rng)
        self._scene = SceneInfo(
            category=spec.category, seed=int(spec.seed), object_pose_base=object_pose(d, o),
            rest_height_m=self._rest_com_z, mass_kg=mass, friction=friction, grip_force_n=phys.grip_force_n,
            pad_solref_tc_s=tc, occlusion_nominal=float(spec.occlusion), occlusion_achieved=achieved,
            occluder=placement, object_source=self._catalogue[spec.category].source,
            workspace_origin=self.workspace_origin(), physics=phys, world=self.config.name)
        return self._scene

    def _place_occluder(self, key: tuple, spec: EpisodeSpec, rng: np.random.Generator) -> tuple:
        """Plan and measure the occluder (two segmentation renders), or re-apply the one planned for this very
        episode: every controller of a trial resets to the same scene, and the occluder never touches physics."""
        m, d, ids = self.model, self.data, self.ids
        if key in self._occluders:
            placement, achieved = self._occluders[key]
            apply_occluder(m, ids.occluder_geom, placement)
            mujoco.mj_forward(m, d)
            return placement, achieved
        v = DEFAULT_VIEWS
        result = place_occluder_for_coverage(m, d, ids, self.renderer(v["width"], v["height"]), float(spec.occlusion),
                                             rng, self._view_poses(1)[0], v["focal_px"])
        self._occluders[key] = result
        while len(self._occluders) > 2:
            self._occluders.pop(next(iter(self._occluders)))
        return result

    def _apply_realistic_physics(self, entry: CompiledScene, phys: PhysicsDraw) -> None:
        """Torsion, table friction, finger and palm friction and the centre of mass of a realistic world.

        The ideal world leaves all of them as compiled, so its episodes stay bit-identical to earlier runs.
        """
        cfg, m, ids = self.config, entry.model, entry.ids
        if cfg.torsion_patch_range_m is not None:
            m.geom_friction[ids.object_geoms, 1] = phys.torsion_m
            for g in ids.pad_geoms:
                m.geom_friction[g, 1] = phys.torsion_m
        if cfg.table_friction_range is not None:
            m.geom_friction[ids.table_geom, 0] = phys.table_friction
            m.geom_friction[ids.table_geom, 1] = phys.table_torsion_m
        if cfg.finger_friction_follows:
            others = [g for g in ids.hand_geoms if g not in ids.pad_geoms]
            m.geom_friction[others, 0] = phys.pad_friction
        if cfg.com_offset_sd_m > 0:
            m.body_ipos[ids.object_body] = entry.nominal_ipos + np.asarray(phys.com_offset_m)

    @property
    def physics(self) -> PhysicsDraw:
        """This episode's physical draw (recorded in results rows)."""
        self._require()
        assert self._physics is not None
        return self._physics

    # -- proposal stage ---------------------------------------------------------------------------------
    def workspace_origin(self) -> np.ndarray:
        """Corner of VGN's 0.3 m task cube: centred on the workspace, table plane 5 cm above its bottom."""
        return np.array([-WORKSPACE_SIZE_M / 2, -WORKSPACE_SIZE_M / 2, -TABLE_IN_WORKSPACE_M])

    def _view_poses(self, n_views: int, radius_m: float = DEFAULT_VIEWS["radius_m"],
                    polar_rad: float = DEFAULT_VIEWS["polar_rad"]) -> np.ndarray:
        return circle_camera_poses(n_views, np.zeros(3), radius_m, polar_rad)

    def proposal_views(self, n_views: int | None = None, width: int = 640, height: int = 480,
                       focal_px: float = 540.0, radius_m: float = 0.6, polar_rad: float = math.pi / 6) -> ProposalViews:
        """Depth images from cameras on VGN's evaluation circle (occluders visible, the hand not).

        ``n_views`` defaults to the world's (``realistic``: 1, the camera the occluder is sized for; ``ideal``:
        6 fused views). A world with depth noise corrupts each view with a draw of the episode seed, so the
        same episode always gives the same images; the result is cached until the next ``reset``.
        """
        entry = self._require()
        n = self.config.proposal_views if n_views is None else int(n_views)
        if not (1 <= n <= 64):
            raise InvalidInputError("n_views", n_views, "1..64")
        if not (8 <= width <= 640 and 8 <= height <= 480):
            raise InvalidInputError("width/height", (width, height), "8..640 x 8..480 pixels")
        key = (n, width, height, focal_px, radius_m, polar_rad)
        if key not in self._views_cache:
            poses = self._view_poses(n, radius_m, polar_rad)
            depth = render_views(entry.model, entry.data, entry.ids, self.renderer(width, height), poses, focal_px)
            noise = self.config.depth_noise
            if noise is not None:
                for i in range(n):
                    rng = np.random.default_rng([self.scene.seed, DEPTH_NOISE_STREAM, i, width])
                    depth[i] = apply_depth_noise(depth[i], noise, rng)
            self._views_cache[key] = ProposalViews(depth, intrinsics(width, height, focal_px), poses,
                                                   self.workspace_origin())
        return self._views_cache[key]

    def observed_obstacles(self) -> np.ndarray:
        """(N, 3) base-frame points of proposal view 0 (as the camera returns them, cropped to the workspace)
        that are not the table: what a real cell's screen can check the hand against. Cached per episode."""
        if self._obstacles is None:
            self._obstacles = table_obstacles(self.proposal_views(1).point_cloud(stride=2))
        return self._obstacles

    def object_points_base(self) -> np.ndarray:
        """Surface samples (N, 3) of the object's collision geometry at its current pose, base frame (sim truth)."""
        entry = self._require()
        mujoco.mj_kinematics(entry.model, entry.data)
        T_obj = object_pose(entry.data, entry.ids.object_qpos)
        return entry.points_body @ T_obj[:3, :3].T + T_obj[:3, 3]

    def oracle_proposal(self, noise_mm: float = 0.0, noise_deg: float = 0.0,
                        rng: np.random.Generator | None = None, error: OracleError | None = None) -> GraspProposal:
        """Antipodal grasp from the object geometry (:mod:`.oracle`), with the world's error model and an exact
        perturbation on top.

        ``error`` (default: the world's, :class:`~.world_config.OracleError`) places the grasp on the true
        centre of mass (``centre="com"``, the ideal world, no error) or on the centre of what proposal view 0
        sees, then adds a heavy-tailed TCP-frame error drawn from the episode seed (:mod:`.oracle_error`).
        ``noise_mm`` / ``noise_deg`` add a lateral TCP offset of exactly ``noise_mm`` in a uniformly random
        direction of the TCP x-y plane and a yaw error of exactly ``noise_deg`` with random sign. ``width_m`` is
        the contact width across the pads (open wider before approaching).
        """
        entry = self._require()
        if not (math.isfinite(noise_mm) and 0.0 <= noise_mm <= 50.0):
            raise InvalidInputError("noise_mm", noise_mm, "[0, 50] millimetres")
        if not (math.isfinite(noise_deg) and 0.0 <= noise_deg <= 45.0):
            raise InvalidInputError("noise_deg", noise_deg, "[0, 45] degrees")
        error = self.config.oracle_error if error is None else error
        d, ids = entry.data, entry.ids
        mujoco.mj_kinematics(entry.model, d)
        mujoco.mj_comPos(entry.model, d)
        T_obj = object_pose(d, ids.object_qpos)
        pts = entry.points_body @ T_obj[:3, :3].T + T_obj[:3, 3]
        centre = d.xipos[ids.object_body].copy()
        if error.centre == "visible":
            centre = self._visible_centre(centre)
        spec = self.gripper.spec
        grasp = oracle_grasp(pts, centre, table_z=0.0, gripper=spec)
        if grasp is None:
            raise NoGraspError("object", self.scene.category,
                                    f"an object with a grasp that fits the {spec.max_opening_m * 1e3:.0f} mm opening")
        if rng is None:
            rng = np.random.default_rng([self.scene.seed, 0x0AC1E])
        direction = rng.uniform(0.0, 2.0 * math.pi)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        r = noise_mm / 1000.0
        pose = apply_residual(grasp.pose, (r * math.cos(direction), r * math.sin(direction), 0.0,
                                           sign * math.radians(noise_deg)))
        width = min(grasp.width_m, spec.max_opening_m)
        pose, width = apply_oracle_error(pose, width, error, self.scene.seed, spec.max_opening_m)
        return GraspProposal(pose, width, score=1.0, source="oracle", max_opening_m=spec.max_opening_m)

    def _visible_centre(self, fallback: np.ndarray) -> np.ndarray:
        """Centre of the bounding box of the object points proposal view 0 returns (noisy depth, true mask)."""
        entry = self._require()
        v = DEFAULT_VIEWS
        views = self.proposal_views(1, v["width"], v["height"], v["focal_px"])
        pts = visible_object_points(entry.model, entry.data, entry.ids, self.renderer(v["width"], v["height"]),
                                    views, view=0)
        if len(pts) < 20:
            return fallback
        return (pts.min(axis=0) + pts.max(axis=0)) / 2.0

    def screen(self, proposal: GraspProposal, opening_m: float | None = None,
               timing: ExecutionTiming = ExecutionTiming()) -> ScreenResult:
        """Admission check: width, reachability, and collision of the open hand at pre-grasp and grasp.

        A realistic world checks the hand against what proposal view 0 observed plus the known table plane;
        the ideal world against the true geometry (:meth:`screen_truth`). ``timing`` is the executing
        Refiner's: its pre-grasp back-off and approach opening are the poses checked.
        """
        if not self.config.screen_observed:
            return self.screen_truth(proposal, opening_m, timing)
        entry = self._require()
        return screen_against_cloud(entry.model, entry.probe, entry.data, entry.ids, proposal,
                                    self.observed_obstacles(), self.gripper.spec, opening_m, timing)

    def screener(self, timing: ExecutionTiming) -> Callable[[GraspProposal], ScreenResult]:
        """:meth:`screen` with the executing Refiner's ``timing``, as the proposal bank's ``screen``."""
        return lambda p: self.screen(p, timing=timing)

    def screen_truth(self, proposal: GraspProposal, opening_m: float | None = None,
                     timing: ExecutionTiming = ExecutionTiming()) -> ScreenResult:
        """The screen with sim truth: the hand against the true object and table (MuJoCo collision)."""
        entry = self._require()
        return screen_proposal(entry.model, entry.probe, entry.data, entry.ids, proposal, opening_m,
                               self.gripper.spec, timing)

    # -- truth ------------------------------------------------------------------------------------------
    def privileged(self) -> PrivilegedState:
        """Sim-only truth for the judge, reward shaping and training targets (never for a policy)."""
        e = self._require()
        return privileged_state(e.model, e.data, e.ids.object_body, e.ids.object_qpos, e.ids.finger_bodies,
                                self._rest_com_z)

    def judge_hold(self) -> tuple[bool, str]:
        """After lift and hold: held iff the object is between the fingers and >= 5 cm above its rest height."""
        return judge_hold(self.privileged())

    # -- lifecycle --------------------------------------------------------------------------------------
    def close(self) -> None:
        """Release renderers and models; safe to call twice."""
        if self._closed:
            return
        if self._entry is not None:
            self.arm.stop()
        self._models.close()
        self._entry = None
        self._closed = True

    def __enter__(self) -> "SimWorld":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # renderers hold GL contexts; free them even if close() was forgotten
        try:
            self.close()
        except Exception:
            pass


__all__ = ["SimWorld", "EpisodeSpec", "SceneInfo", "PrivilegedState", "ProposalViews", "ScreenResult"]
