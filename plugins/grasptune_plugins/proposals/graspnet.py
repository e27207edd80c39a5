"""GraspNet-1Billion / graspnetAPI ``GraspGroup`` adapter (proposal ``graspnet``).

Native format (graspnetAPI ``GraspGroup.grasp_group_array``, (N, 17) float):
``[score, width, height, depth, R00 R01 R02 R10 R11 R12 R20 R21 R22, tx ty tz, object_id]`` with the
rotation row-major, in the OpenCV camera frame, metres. Gripper frame: ``R[:, 0]`` approach,
``R[:, 1]`` closing, origin = the grasp centre on the object surface, fingertip ends ``depth`` ahead
along the approach. Canonical TCP: ``C = Ry(+90 deg)``, ``a = depth - pad_offset_m`` (spec section 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.types import BUILTIN_GRIPPER, GraspProposal, GripperSpec

from .common import (
    GRASPNET_FRAME, check_array, check_pose, check_rotations, check_threshold, check_top_k, make_proposal,
    native_to_tcp_pose, resolve_pad_offset, select, tcp_to_native_pose,
)

ROW_LENGTH = 17
MAX_DEPTH_M = 0.2  # baseline depths are 0.01-0.04 m; beyond this a column is almost surely misplaced
MAX_WIDTH_M = 0.5  # GraspNet widths are <= 0.1 m; a width beyond any parallel gripper is a unit or column error
DEFAULT_HEIGHT_M = 0.02  # graspnetAPI label / baseline finger height


@dataclass(frozen=True)
class GraspNetRows:
    """Parsed, validated rows; every array has length N. Poses are camera frame, metres."""

    score: np.ndarray
    width_m: np.ndarray
    height_m: np.ndarray
    depth_m: np.ndarray
    rotation: np.ndarray  # (N, 3, 3), re-projected onto SO(3)
    translation_m: np.ndarray  # (N, 3)
    object_id: np.ndarray

    def native_poses(self) -> np.ndarray:
        """(N, 4, 4) ``T_camera_native``."""
        T = np.tile(np.eye(4), (len(self.score), 1, 1))
        T[:, :3, :3] = self.rotation
        T[:, :3, 3] = self.translation_m
        return T


def grasp_group_array(source: object) -> np.ndarray:
    """The (N, 17) array of a graspnetAPI ``GraspGroup`` / ``Grasp`` (duck-typed), or of an array-like."""
    if hasattr(source, "grasp_group_array"):
        return np.asarray(source.grasp_group_array)
    if hasattr(source, "grasp_array"):  # a single graspnetAPI Grasp
        return np.asarray(source.grasp_array).reshape(1, -1)
    return source  # type: ignore[return-value]


def parse_rows(rows: object, field: str = "rows") -> GraspNetRows:
    """Validate (N, 17) GraspNet rows: numeric, finite, width in (0, 0.5] m, depth in [0, 0.2] m, proper rotations."""
    arr = check_array(grasp_group_array(rows), field, (None, ROW_LENGTH))
    width, depth = arr[:, 1], arr[:, 3]
    for name, bad, accepted in (("width", (width <= 0) | (width > MAX_WIDTH_M), f"(0, {MAX_WIDTH_M}] m"),
                                ("depth", (depth < 0) | (depth > MAX_DEPTH_M), f"[0, {MAX_DEPTH_M}] m")):
        rows_bad = np.flatnonzero(bad)
        if rows_bad.size:
            col = width if name == "width" else depth
            raise InvalidInputError(f"{field}[{int(rows_bad[0])}].{name}", float(col[rows_bad[0]]), accepted)
    rotation = check_rotations(arr[:, 4:13].reshape(-1, 3, 3), field)
    return GraspNetRows(arr[:, 0], width, arr[:, 2], depth, rotation, arr[:, 13:16], arr[:, 16])


def rows_to_proposals(
    rows: GraspNetRows, T_base_camera: np.ndarray, pad_offset_m: float, gripper: GripperSpec, source: str
) -> list[GraspProposal]:
    """Every row, in order, as a canonical base-frame proposal with its native score."""
    out = []
    for T_cam_native, depth, width, score in zip(rows.native_poses(), rows.depth_m, rows.width_m, rows.score):
        T_cam_tcp = native_to_tcp_pose(T_cam_native, GRASPNET_FRAME, pad_offset_m, tip_advance_m=float(depth))
        out.append(make_proposal(T_base_camera @ T_cam_tcp, width, score, source, gripper))
    return out


def proposals_to_rows(
    proposals: list[GraspProposal], depth_m: np.ndarray | float, camera_pose: np.ndarray | None = None,
    pad_offset_m: float | None = None, height_m: float = DEFAULT_HEIGHT_M, object_id: float = -1.0,
) -> np.ndarray:
    """Reverse conversion (canonical -> (N, 17) GraspNet rows in the camera frame), for round trips.

    ``depth_m`` (scalar or per proposal) cannot be recovered from a TCP pose, so it is given;
    ``camera_pose`` is ``T_base_camera`` and ``pad_offset_m`` defaults to the built-in gripper's, as in the adapter.
    """
    pad = resolve_pad_offset(pad_offset_m, BUILTIN_GRIPPER)
    T_camera_base = np.linalg.inv(np.eye(4) if camera_pose is None else check_pose(camera_pose, "camera_pose"))
    depths = np.broadcast_to(np.asarray(depth_m, dtype=np.float64), (len(proposals),))
    rows = np.zeros((len(proposals), ROW_LENGTH))
    for i, (p, depth) in enumerate(zip(proposals, depths)):
        T_native = tcp_to_native_pose(T_camera_base @ p.pose, GRASPNET_FRAME, pad, tip_advance_m=float(depth))
        rows[i, :4] = (p.score, p.width_m, height_m, depth)
        rows[i, 4:13] = T_native[:3, :3].reshape(9)
        rows[i, 13:16] = T_native[:3, 3]
        rows[i, 16] = object_id
    return rows


def load_rows_file(path: str | Path) -> np.ndarray:
    """Rows saved by ``GraspGroup.save_npy`` (.npy), or an .npz with key ``grasp_group_array``."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError("path", str(p), "an existing .npy (GraspGroup.save_npy) or .npz file")
    try:
        data = np.load(p, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InvalidInputError("path", str(p), "a numpy .npy/.npz file", hint=str(exc)) from None
    if isinstance(data, np.lib.npyio.NpzFile):
        with data:
            if "grasp_group_array" not in data.files:
                raise InvalidInputError("path", f"keys {sorted(data.files)}", "an .npz with key 'grasp_group_array'")
            return data["grasp_group_array"]
    return data


class GraspNetAdapter:
    """GraspNet-1Billion / graspnetAPI GraspGroup rows (camera frame) to canonical proposals."""

    name: ClassVar[str] = "graspnet"
    # graspnetAPI is optional: a live GraspGroup is read duck-typed, files need only numpy.
    requires: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self, weights: str | None = None, pad_offset_m: float | None = None, gripper: GripperSpec = BUILTIN_GRIPPER,
        threshold: float | None = None, top_k: int | None = None,
    ) -> None:
        self.weights = weights  # unused: graspnet-baseline checkpoints are not available here (spec section 3)
        self.gripper = gripper
        self.pad_offset_m = resolve_pad_offset(pad_offset_m, gripper)
        self.threshold = check_threshold(threshold)
        self.top_k = check_top_k(top_k)

    def from_array(self, rows: object, camera_pose: np.ndarray | None = None) -> list[GraspProposal]:
        """Rows (N, 17) or a graspnetAPI GraspGroup; ``camera_pose`` is ``T_base_camera`` (identity if None)."""
        T_base_camera = np.eye(4) if camera_pose is None else check_pose(camera_pose, "camera_pose")
        parsed = parse_rows(rows)
        proposals = rows_to_proposals(parsed, T_base_camera, self.pad_offset_m, self.gripper, self.name)
        return select(proposals, self.threshold, self.top_k)

    def from_file(self, path: str, camera_pose: np.ndarray | None = None) -> list[GraspProposal]:
        """Convert a saved GraspGroup (.npy from ``save_npy``), every grasp in file order."""
        return self.from_array(load_rows_file(path), camera_pose)


def register(registry) -> None:
    registry.add("proposal", GraspNetAdapter)
