"""Built-in antipodal grasp generator (proposal ``antipodal``): needs no weights, only a point cloud.

1. Normals by PCA over each point's k nearest neighbours (scipy KD-tree).
2. Contact pairs: for random anchor points, the partner within the gripper's opening whose chord
   lies inside both friction cones (half-angle ``atan(friction_coef)``); score = friction-cone
   alignment ``1 - max(angle_1, angle_2) / cone_half_angle`` in (0, 1].
3. For each pair, the TCP sits at the chord midpoint with ``+y`` along the chord; approach directions
   around the chord are tried, nearest ``preferred_approach`` first, each at growing standoffs (the TCP
   backed off along the approach, contacts still on the pads), and the first pose whose finger and palm
   boxes (from the executing :class:`GripperSpec`; swept over the opening from the proposed width to
   fully open and over the last ``approach_sweep_m`` of the approach) hold no cloud point and stay above
   the table wins.
4. Best score first, near-duplicates (TCP closer than ``min_separation_m`` with a closing axis within
   ``same_axis_deg``) dropped, top-k kept.

Collision checking is exact point-in-oriented-box and box-corner-above-plane arithmetic in numpy: the
obstacle is the observed cloud itself, which python-fcl would need as an octree (octomap) to test.
Every random choice comes from ``numpy.random.default_rng(rng_seed)``, so a seed gives one result.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
from scipy.spatial import cKDTree

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import make_pose
from grasptune_sdk.types import BUILTIN_GRIPPER, GraspProposal, GripperSpec

from .common import check_array, check_pose, check_threshold, check_top_k, make_proposal, resolve_pad_offset, select

DEFAULT_TOP_K = 20


@dataclass(frozen=True)
class AntipodalParams:
    """Sampling and checking parameters (metres, radians, counts)."""

    friction_coef: float = 0.5
    num_anchors: int = 256
    num_approaches: int = 12
    normal_neighbours: int = 16
    clearance_m: float = 0.005  # finger-to-contact gap on each side at the proposed width
    min_chord_m: float = 0.005
    max_points: int = 8000  # subsample cap (above-table points first); collision tests scale with it
    table_margin_m: float = 0.005  # points this close above the table count as table, not object
    table_clearance_m: float = 0.002  # the lowest gripper corner stays this far above the table
    box_margin_m: float = 0.001  # every gripper box grows by this (pads, finger plates, rounding)
    approach_sweep_m: float = 0.05  # boxes also cover the straight approach from this far back (pre-grasp)
    standoffs_m: tuple[float, ...] = (0.0, 0.005, 0.01, 0.014)  # TCP backed off the chord; contacts stay on the pad
    min_separation_m: float = 0.005  # with same_axis_deg: what counts as a duplicate grasp
    same_axis_deg: float = 20.0
    palm_depth_m: float = 0.03  # palm box behind the finger roots, along -z (not in GripperSpec)
    palm_width_m: float = 0.05  # palm box extent along x (not in GripperSpec)
    preferred_approach: tuple[float, float, float] = (0.0, 0.0, -1.0)  # top-down first


def gripper_boxes(gripper: GripperSpec, width_m: float, params: AntipodalParams) -> tuple[np.ndarray, np.ndarray]:
    """(centres (3,3), half extents (3,3)) of left finger, right finger and palm in the TCP frame.

    Each finger box is the volume the finger sweeps while opening from ``width_m`` to the full opening
    and while approaching from ``approach_sweep_m`` back: x over the pad width, y from the jaw face at
    ``width_m / 2`` to the fully open outer face, z from the swept-back palm face to the fingertip end
    (``+pad_offset_m``). The palm box sits behind the finger roots (``-palm_to_pad_centre_m``).
    """
    m, sweep = params.box_margin_m, params.approach_sweep_m
    z_lo, z_hi = -gripper.palm_to_pad_centre_m - sweep, gripper.pad_offset_m
    y_in, y_out = width_m / 2, gripper.max_opening_m / 2 + gripper.finger_thickness_m
    finger_half = (gripper.pad_width_m / 2 + m, (y_out - y_in) / 2 + m, (z_hi - z_lo) / 2 + m)
    palm_z_hi = -gripper.palm_to_pad_centre_m
    palm_z_lo = palm_z_hi - params.palm_depth_m - sweep
    centres = np.array([
        (0.0, -(y_in + y_out) / 2, (z_hi + z_lo) / 2), (0.0, (y_in + y_out) / 2, (z_hi + z_lo) / 2),
        (0.0, 0.0, (palm_z_hi + palm_z_lo) / 2),
    ])
    palm_half = (params.palm_width_m / 2 + m, y_out + m, (palm_z_hi - palm_z_lo) / 2 + m)
    return centres, np.array([finger_half, finger_half, palm_half])


def estimate_normals(points: np.ndarray, tree: cKDTree, k: int) -> np.ndarray:
    """(N, 3) unit normals (sign arbitrary): smallest-variance direction of each k-neighbourhood."""
    _, idx = tree.query(points, k=min(k, len(points)))
    nbrs = points[idx] - points[idx].mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("nki,nkj->nij", nbrs, nbrs))
    return vecs[:, :, 0]


def best_partner(i: int, points: np.ndarray, normals: np.ndarray, tree: cKDTree, max_chord_m: float,
                 min_chord_m: float, cos_cone: float) -> tuple[int, float] | None:
    """The partner of anchor ``i`` with the best friction-cone alignment: (index, worst |cos|), or None."""
    cand = np.asarray(tree.query_ball_point(points[i], max_chord_m), dtype=int)
    chord = points[cand] - points[i]
    length = np.linalg.norm(chord, axis=1)
    keep = length >= min_chord_m
    if not keep.any():
        return None
    cand, u = cand[keep], chord[keep] / length[keep, None]
    worst = np.minimum(np.abs(u @ normals[i]), np.abs(np.einsum("ij,ij->i", u, normals[cand])))
    best = int(np.argmax(worst))
    return (int(cand[best]), float(worst[best])) if worst[best] >= cos_cone else None


def approach_directions(closing: np.ndarray, preferred: np.ndarray, n: int) -> np.ndarray:
    """(n, 3) unit approaches perpendicular to ``closing``, ordered by angle from ``preferred``."""
    ref = preferred - closing * (preferred @ closing)
    if np.linalg.norm(ref) < 1e-6:  # closing parallel to the preferred approach: any perpendicular
        ref = np.cross(closing, [1.0, 0.0, 0.0] if abs(closing[0]) < 0.9 else [0.0, 1.0, 0.0])
    ref /= np.linalg.norm(ref)
    side = np.cross(closing, ref)
    steps = np.arange(n)
    angles = np.where(steps % 2 == 1, 1, -1) * ((steps + 1) // 2) * (2 * math.pi / n)  # 0, +d, -d, +2d, ...
    return np.cos(angles)[:, None] * ref + np.sin(angles)[:, None] * side


def first_free_pose(centre: np.ndarray, closing: np.ndarray, width_m: float, obstacles: np.ndarray,
                    table_height_m: float | None, gripper: GripperSpec, params: AntipodalParams) -> np.ndarray | None:
    """The first collision-free ``T_base_tcp``: approaches in preference order, each with growing standoff."""
    box_c, box_h = gripper_boxes(gripper, width_m, params)
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    corners = (box_c[:, None, :] + box_h[:, None, :] * signs[None]).reshape(-1, 3)
    for approach in approach_directions(closing, np.asarray(params.preferred_approach, float), params.num_approaches):
        R = np.column_stack([np.cross(closing, approach), closing, approach])
        lowest_z = (corners @ R.T)[:, 2].min()
        # Only points in the thin slab |x| <= the widest box can collide: select them first (speed).
        slab = np.abs((obstacles - centre) @ R[:, 0]) <= box_h[:, 0].max()
        local = (obstacles[slab] - centre) @ R  # row-vector form of R^T (p - centre)
        for standoff in params.standoffs_m:
            tcp = centre - standoff * approach
            if table_height_m is not None and tcp[2] + lowest_z < table_height_m + params.table_clearance_m:
                continue
            shifted = local + (0.0, 0.0, standoff)  # the same points seen from the backed-off TCP
            if not np.all(np.abs(shifted[:, None, :] - box_c[None]) <= box_h[None], axis=2).any():
                return make_pose(R, tcp)
    return None


class AntipodalAdapter:
    """Antipodal point pairs on an observed cloud, friction-cone scored, gripper-collision checked."""

    name: ClassVar[str] = "antipodal"
    requires: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self, weights: str | None = None, pad_offset_m: float | None = None, gripper: GripperSpec = BUILTIN_GRIPPER,
        threshold: float | None = None, top_k: int | None = None, params: AntipodalParams = AntipodalParams(),
    ) -> None:
        self.weights = weights  # unused: the generator is analytic
        self.gripper = gripper
        # The TCP sits on the contact chord, i.e. on the pad centres; the pad offset only sets how far the
        # finger boxes reach past the TCP (the fingertip ends) in the collision model.
        self.pad_offset_m = resolve_pad_offset(pad_offset_m, gripper)
        self._collision_gripper = dataclasses.replace(gripper, pad_offset_m=self.pad_offset_m)
        self.threshold = check_threshold(threshold)
        self.top_k = DEFAULT_TOP_K if top_k is None else check_top_k(top_k)
        self.params = params

    def from_points(self, points_m: np.ndarray, rng_seed: int = 0, table_height_m: float | None = None) -> list[GraspProposal]:
        """Grasps on an (N, 3) base-frame cloud in metres (z up when ``table_height_m`` is given), best first."""
        pts = check_array(points_m, "points_m", (None, 3))
        if len(pts) < self.params.normal_neighbours:
            raise InvalidInputError("points_m", f"{len(pts)} points", f">= {self.params.normal_neighbours} points")
        table_height_m = self._check_table(table_height_m)
        rng = np.random.default_rng(rng_seed)
        pts = self._subsample(pts, table_height_m, rng)
        tree = cKDTree(pts)
        normals = estimate_normals(pts, tree, self.params.normal_neighbours)
        on_object = self._above_table(pts, table_height_m)
        candidates = np.flatnonzero(on_object)
        if candidates.size == 0:
            return []
        anchors = rng.choice(candidates, min(self.params.num_anchors, candidates.size), replace=False)
        found = self._grasps_from_anchors(pts, normals, on_object, tree, anchors, table_height_m)
        return select(self._dedupe(found), self.threshold, self.top_k)

    @staticmethod
    def _check_table(table_height_m: float | None) -> float | None:
        if table_height_m is None:
            return None
        try:
            value = float(table_height_m)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise InvalidInputError("table_height_m", table_height_m, "a finite height in metres (base frame) or None")
        return value

    def _above_table(self, pts: np.ndarray, table_height_m: float | None) -> np.ndarray:
        if table_height_m is None:
            return np.ones(len(pts), bool)
        return pts[:, 2] > table_height_m + self.params.table_margin_m

    def _subsample(self, pts: np.ndarray, table_height_m: float | None, rng: np.random.Generator) -> np.ndarray:
        """At most ``max_points``, in input order; above-table points first, since a fused scene is mostly table."""
        limit = self.params.max_points
        if len(pts) <= limit:
            return pts
        above = np.flatnonzero(self._above_table(pts, table_height_m))
        below = np.setdiff1d(np.arange(len(pts)), above)
        keep_above = rng.choice(above, min(len(above), limit), replace=False)
        keep_below = rng.choice(below, min(len(below), limit - len(keep_above)), replace=False)
        return pts[np.sort(np.concatenate([keep_above, keep_below]))]

    def propose_sim(self, world, scene, rng: np.random.Generator) -> list[GraspProposal]:
        """The benchmark hook: grasps on the cloud of ``world.proposal_views()`` (fused when the world has
        several cameras), table at ``scene.table_height_m``, for the world's gripper; the seed is drawn from ``rng``."""
        self.gripper = world.gripper.spec  # proposals for the gripper that executes them
        cloud = world.proposal_views().point_cloud(stride=2)
        return self.from_points(cloud, rng_seed=int(rng.integers(2**31)), table_height_m=float(scene.table_height_m))

    def _grasps_from_anchors(self, pts, normals, on_object, tree, anchors, table_height_m) -> list[GraspProposal]:
        p = self.params
        cos_cone = math.cos(math.atan(p.friction_coef))
        max_chord = self.gripper.max_opening_m - 2 * p.clearance_m
        reach = math.hypot(self.gripper.max_opening_m / 2 + self.gripper.finger_thickness_m,
                           self.gripper.palm_to_pad_centre_m + p.palm_depth_m + p.approach_sweep_m + max(p.standoffs_m),
                           p.palm_width_m / 2) + p.box_margin_m
        out = []
        for i in anchors:
            pair = best_partner(int(i), pts, normals, tree, max_chord, p.min_chord_m, cos_cone)
            if pair is None or not on_object[pair[0]]:
                continue
            j, worst_cos = pair
            chord = pts[j] - pts[i]
            length = float(np.linalg.norm(chord))
            centre, width = (pts[i] + pts[j]) / 2, length + 2 * p.clearance_m
            near_idx = np.asarray(tree.query_ball_point(centre, reach), dtype=int)
            # With a known table, its points are covered by the plane test and need no box test.
            near = pts[near_idx[on_object[near_idx]]] if table_height_m is not None else pts[near_idx]
            pose = first_free_pose(centre, chord / length, width, near, table_height_m, self._collision_gripper, p)
            if pose is not None:
                score = 1.0 - math.acos(min(worst_cos, 1.0)) / math.atan(p.friction_coef)
                out.append(make_proposal(pose, width, score, self.name, self.gripper))
        return out

    def _dedupe(self, proposals: list[GraspProposal]) -> list[GraspProposal]:
        """Best first; drop a grasp whose TCP and closing axis both nearly repeat a better one."""
        cos_same = math.cos(math.radians(self.params.same_axis_deg))
        kept: list[GraspProposal] = []
        for prop in sorted(proposals, key=lambda q: -q.score):
            if not any(
                np.linalg.norm(prop.pose[:3, 3] - k.pose[:3, 3]) < self.params.min_separation_m
                and abs(prop.pose[:3, 1] @ k.pose[:3, 1]) > cos_same
                for k in kept
            ):
                kept.append(prop)
        return kept

    def from_file(self, path: str, camera_pose: np.ndarray | None = None) -> list[GraspProposal]:
        """A cloud from .npy (N, 3) or .npz (``points``, optional ``table_height_m``, base frame).

        ``camera_pose`` is ``T_base_cloud``: the points are mapped into the base frame first.
        """
        p = Path(path)
        if not p.is_file():
            raise InvalidInputError("path", str(p), "an existing .npy (N, 3) or .npz with key 'points'")
        try:
            data = np.load(p, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise InvalidInputError("path", str(p), "a numpy .npy/.npz file", hint=str(exc)) from None
        table = None
        if isinstance(data, np.lib.npyio.NpzFile):
            with data:
                if "points" not in data.files:
                    raise InvalidInputError("path", f"keys {sorted(data.files)}", "an .npz with key 'points'")
                points = data["points"]
                table = float(data["table_height_m"]) if "table_height_m" in data.files else None
        else:
            points = data
        pts = check_array(points, "points_m", (None, 3))
        if camera_pose is not None:
            T = check_pose(camera_pose, "camera_pose")
            pts = pts @ T[:3, :3].T + T[:3, 3]
        return self.from_points(pts, table_height_m=table)


def register(registry) -> None:
    registry.add("proposal", AntipodalAdapter)
