"""AnyGrasp SDK adapter (proposal ``anygrasp``).

AnyGrasp returns a graspnetAPI ``GraspGroup`` with GraspNet's conventions (OpenCV camera frame,
``R[:, 0]`` approach, ``R[:, 1]`` closing, fingertips ``depth`` ahead of the grasp centre; see
:mod:`.graspnet`). Its ``lims = [xmin, xmax, ymin, ymax, zmin, zmax]`` is a workspace box in
camera-frame metres that bounds the returned grasps; here it is applied to the grasp centres
(native translations) of saved outputs too, so a file and a live call agree.

The SDK (``gsnet``, licence-checked, CUDA + MinkowskiEngine) is imported only by :meth:`from_points`;
files and arrays convert without it.
"""

from __future__ import annotations

import importlib
import types
from typing import ClassVar, Sequence

import numpy as np

from grasptune_sdk.errors import InvalidInputError, PluginError
from grasptune_sdk.types import BUILTIN_GRIPPER, GraspProposal, GripperSpec

from .common import check_array, check_pose, check_threshold, check_top_k, resolve_pad_offset, select
from .graspnet import grasp_group_array, load_rows_file, parse_rows, rows_to_proposals

SDK_MODULE = "gsnet"
SDK_MAX_WIDTH_M = 0.1  # the SDK clamps max_gripper_width to <= 0.1 m
SDK_GRIPPER_HEIGHT_M = 0.03  # the SDK demo's default


def check_lims(lims: Sequence[float] | None) -> np.ndarray | None:
    """``None`` or 6 finite floats ``[xmin, xmax, ymin, ymax, zmin, zmax]`` with each min <= max."""
    if lims is None:
        return None
    arr = check_array(lims, "lims", (6,))
    if np.any(arr[0::2] > arr[1::2]):
        raise InvalidInputError("lims", arr.tolist(), "[xmin, xmax, ymin, ymax, zmin, zmax] with each min <= max")
    return arr


def inside_lims(translation_m: np.ndarray, lims: np.ndarray) -> np.ndarray:
    """(N,) bool: which camera-frame points lie inside the closed box ``lims``."""
    lo, hi = lims[0::2], lims[1::2]
    return np.all((translation_m >= lo) & (translation_m <= hi), axis=1)


class AnyGraspAdapter:
    """AnyGrasp SDK GraspGroup (camera frame, GraspNet conventions) to canonical proposals."""

    name: ClassVar[str] = "anygrasp"
    # gsnet is needed only for live detection (from_points); conversion of saved outputs needs numpy.
    requires: ClassVar[tuple[str, ...]] = ()
    live_requires: ClassVar[tuple[str, ...]] = (SDK_MODULE,)

    def __init__(
        self, weights: str | None = None, pad_offset_m: float | None = None, gripper: GripperSpec = BUILTIN_GRIPPER,
        threshold: float | None = None, top_k: int | None = None, lims: Sequence[float] | None = None,
    ) -> None:
        self.weights = weights  # the licensed checkpoint_detection.tar, used only by from_points
        self.gripper = gripper
        self.pad_offset_m = resolve_pad_offset(pad_offset_m, gripper)
        self.threshold = check_threshold(threshold)
        self.top_k = check_top_k(top_k)
        self.lims = check_lims(lims)
        self._detector = None

    def from_array(
        self, rows: object, camera_pose: np.ndarray | None = None, lims: Sequence[float] | None = None
    ) -> list[GraspProposal]:
        """Rows (N, 17) or a GraspGroup; ``camera_pose`` is ``T_base_camera``; ``lims`` overrides the adapter's."""
        T_base_camera = np.eye(4) if camera_pose is None else check_pose(camera_pose, "camera_pose")
        box = self.lims if lims is None else check_lims(lims)
        parsed = parse_rows(rows)
        proposals = rows_to_proposals(parsed, T_base_camera, self.pad_offset_m, self.gripper, self.name)
        if box is not None:
            keep = inside_lims(parsed.translation_m, box)
            proposals = [p for p, k in zip(proposals, keep) if k]
        return select(proposals, self.threshold, self.top_k)

    def from_file(self, path: str, camera_pose: np.ndarray | None = None) -> list[GraspProposal]:
        """Convert a saved GraspGroup (``gg.save_npy``), every grasp in file order (within ``lims`` if set)."""
        return self.from_array(load_rows_file(path), camera_pose)

    def from_points(
        self, points_m: np.ndarray, colors: np.ndarray | None = None, camera_pose: np.ndarray | None = None,
        lims: Sequence[float] | None = None,
    ) -> list[GraspProposal]:
        """Run the AnyGrasp SDK on a camera-frame cloud (N, 3) metres, colours (N, 3) in [0, 1] (grey if None)."""
        points = check_array(points_m, "points_m", (None, 3)).astype(np.float32)
        rgb = np.full_like(points, 0.5) if colors is None else check_array(colors, "colors", (len(points), 3))
        box = self.lims if lims is None else check_lims(lims)
        detector = self._load_detector()
        sdk_lims = None if box is None else [float(v) for v in box]
        result = detector.get_grasp(
            points, rgb.astype(np.float32), lims=sdk_lims, apply_object_mask=True, dense_grasp=False,
            collision_detection=True,
        )
        gg = result[0] if isinstance(result, tuple) else result  # main returns (gg, cloud)
        if gg is None or len(grasp_group_array(gg)) == 0:
            return []
        return self.from_array(gg, camera_pose, lims=box)

    def _load_detector(self):
        if self._detector is not None:
            return self._detector
        try:
            sdk = importlib.import_module(SDK_MODULE)
        except ImportError as exc:
            raise PluginError(
                f"live AnyGrasp needs the licensed AnyGrasp SDK ('{SDK_MODULE}' module, CUDA, MinkowskiEngine) from "
                f"graspnet/anygrasp_sdk; saved GraspGroups convert without it ({exc})"
            ) from exc
        if not self.weights:
            raise InvalidInputError("weights", None, "the path of the licensed AnyGrasp checkpoint_detection.tar")
        cfgs = types.SimpleNamespace(
            checkpoint_path=str(self.weights), max_gripper_width=min(SDK_MAX_WIDTH_M, self.gripper.max_opening_m),
            gripper_height=SDK_GRIPPER_HEIGHT_M, top_down_grasp=False, debug=False,
        )
        detector = sdk.AnyGrasp(cfgs)
        detector.load_net()
        self._detector = detector
        return detector


def register(registry) -> None:
    registry.add("proposal", AnyGraspAdapter)


__all__ = ["AnyGraspAdapter", "check_lims", "inside_lims", "register"]
