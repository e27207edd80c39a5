"""Contact-GraspNet native grasps -> canonical TCP proposals, and reading saved NVlabs results (.npz).

Native frame (NVlabs TF and cgn-pytorch alike, ``shared/specs/proposal-generators.md`` 2.3 and 2.5): x = closing
direction (from the contact toward the other finger), z = approach, y = z x x; origin = gripper base of the
ACRONYM Panda model, with the finger-pad centres 0.1034 m and the fingertip ends 0.1122 m ahead along z.
Canonical conversion (section 5, :data:`..common.CONTACT_GRASPNET_FRAME`): ``T_tcp = T_native [C, 0]
Trans(0, 0, a)`` with ``C = Rz(-90 deg)`` (``+y_tcp`` = native closing direction, ``+z_tcp`` = approach) and
``a = 0.1122 - pad_offset_m``, so the executing fingertips land on the Panda fingertips.

No torch here: converting saved results needs only numpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.types import GraspProposal, GripperSpec

from ..common import CONTACT_GRASPNET_FRAME, check_array, check_rotations, make_proposal, native_to_tcp_pose
from ..common import tcp_to_native_pose

FINGERTIP_DEPTH_M = 0.1122  # gripper base -> fingertip ends along native z
PAD_CENTRE_DEPTH_M = 0.1034  # gripper base -> Panda pad centres, where the contact point lies
SOURCE = "contact-graspnet"
REQUIRED_KEYS = ("pred_grasps_cam", "scores", "contact_pts")
OPTIONAL_KEYS = ("gripper_openings",)


@dataclass(frozen=True)
class SavedSegment:
    """One segment of an NVlabs ``predict_scene_grasps`` result, OpenCV camera frame, metres, float64."""

    segment_id: object
    poses_cam: np.ndarray  # (M, 4, 4) native poses, rotations re-projected onto SO(3)
    scores: np.ndarray  # (M,)
    contact_points_m: np.ndarray  # (M, 3)
    openings_m: np.ndarray | None  # (M,), when the file has gripper_openings


def cgn_to_tcp(poses_native: np.ndarray, pad_offset_m: float) -> np.ndarray:
    """Native poses ``(M, 4, 4)`` -> canonical TCP poses ``(M, 4, 4)`` float64, in the same outer frame."""
    poses = np.asarray(poses_native, dtype=np.float64).reshape(-1, 4, 4)
    return np.array([native_to_tcp_pose(T, CONTACT_GRASPNET_FRAME, pad_offset_m) for T in poses]).reshape(-1, 4, 4)


def tcp_to_cgn(poses_tcp: np.ndarray, pad_offset_m: float) -> np.ndarray:
    """Inverse of :func:`cgn_to_tcp`."""
    poses = np.asarray(poses_tcp, dtype=np.float64).reshape(-1, 4, 4)
    return np.array([tcp_to_native_pose(T, CONTACT_GRASPNET_FRAME, pad_offset_m) for T in poses]).reshape(-1, 4, 4)


def executable_widths(widths_m: np.ndarray | None, count: int, max_opening_m: float) -> np.ndarray:
    """Opening per grasp: a width <= 0 (or none given) becomes the full opening; wider ones are clipped.

    The port's width head is unreliable (median 6.6 mm for good grasps, spec 2.3), so a zero width means
    "no opinion", not "closed".
    """
    if widths_m is None:
        return np.full(count, float(max_opening_m))
    w = np.asarray(widths_m, dtype=np.float64)
    return np.where(w > 0.0, np.minimum(w, max_opening_m), max_opening_m)


def to_proposals(
    poses_native: np.ndarray, scores: np.ndarray, widths_m: np.ndarray | None, gripper: GripperSpec,
    pad_offset_m: float,
) -> list[GraspProposal]:
    """Canonical proposals from native poses already in the base frame, in the given order."""
    poses = np.asarray(poses_native, dtype=np.float64).reshape(-1, 4, 4).copy()
    if len(poses) == 0:
        return []
    # Float32 outputs are orthonormal to ~1e-7; re-project so GraspProposal's 1e-6 check always holds.
    poses[:, :3, :3] = check_rotations(poses[:, :3, :3], "poses")
    poses_tcp = cgn_to_tcp(poses, pad_offset_m)
    widths = executable_widths(widths_m, len(poses_tcp), gripper.max_opening_m)
    return [make_proposal(T, w, s, SOURCE, gripper) for T, w, s in zip(poses_tcp, widths, np.asarray(scores))]


def _read_key(npz, key: str, path: str) -> object:
    """One array of the file; a pickled 0-d object array is unwrapped (NVlabs stores dicts that way)."""
    try:
        arr = npz[key]
    except ValueError as exc:  # numpy refuses object arrays unless allow_pickle=True
        raise InvalidInputError(
            "allow_pickle", False, "True, for a file you trust",
            hint=f"{path}: '{key}' holds pickled Python objects (NVlabs saves dicts keyed by segment id), and "
            "unpickling runs code; opt in with ContactGraspNetAdapter(allow_pickle=True) or "
            "load_saved_result(path, allow_pickle=True)",
        ) from exc
    if arr.dtype == object and arr.shape == ():
        return arr.item()
    return arr


def _by_segment(value: object, key: str) -> dict[object, object]:
    # NVlabs: a dict keyed by segment id. A plain numeric array is one segment, the whole scene (id -1).
    if isinstance(value, dict):
        return value
    if isinstance(value, np.ndarray) and value.dtype != object:
        return {-1: value}
    raise InvalidInputError(key, type(value).__name__, "a dict keyed by segment id, or a numeric array")


def _segment_array(value: object, field: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, type(value).__name__, "a numeric array") from None
    if arr.size == 0:  # NVlabs leaves empty segments as [] or (0,) arrays
        return np.zeros((0, *shape[1:]))
    return check_array(arr, field, shape)


def load_saved_result(path: str | os.PathLike[str], allow_pickle: bool = False) -> list[SavedSegment]:
    """Segments of a saved NVlabs result ``.npz`` (``pred_grasps_cam``, ``scores``, ``contact_pts``, optional
    ``gripper_openings``), in the file's segment order.

    NVlabs' ``inference.py`` saves pickled dicts; reading them needs ``allow_pickle=True``, which runs
    whatever code the file carries, so opt in only for files you trust. Plain numeric arrays (one scene
    segment) load without it.
    """
    path = str(path)
    try:
        npz = np.load(path, allow_pickle=allow_pickle)
    except (OSError, ValueError) as exc:
        raise InvalidInputError("path", path, "a readable .npz saved result", hint=str(exc)) from None
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise InvalidInputError("path", f"{path} holds a single array",
                                "an .npz with " + ", ".join(REQUIRED_KEYS))
    with npz:
        missing = [k for k in REQUIRED_KEYS if k not in npz.files]
        if missing:
            raise InvalidInputError(missing[0], f"missing from {path} (keys: {', '.join(npz.files)})",
                                    "an NVlabs result with " + ", ".join(REQUIRED_KEYS))
        tables = {k: _by_segment(_read_key(npz, k, path), k) for k in (*REQUIRED_KEYS, *OPTIONAL_KEYS)
                  if k in npz.files}
    segments = []
    for seg, poses in tables["pred_grasps_cam"].items():
        for key, table in tables.items():
            if seg not in table:
                raise InvalidInputError(key, f"no segment {seg!r}",
                                        f"the segments of pred_grasps_cam: {list(tables['pred_grasps_cam'])}")
        poses = _segment_array(poses, f"pred_grasps_cam[{seg!r}]", (None, 4, 4)).copy()
        m = len(poses)
        field = f"pred_grasps_cam[{seg!r}]"
        if m and not np.allclose(poses[:, 3], (0.0, 0.0, 0.0, 1.0), atol=1e-6):
            raise InvalidInputError(field, "a last row other than [0, 0, 0, 1]", "4x4 rigid poses")
        if m:
            poses[:, :3, :3] = check_rotations(poses[:, :3, :3], field)
        openings = tables.get("gripper_openings")
        segments.append(SavedSegment(
            segment_id=seg,
            poses_cam=poses,
            scores=_segment_array(tables["scores"][seg], f"scores[{seg!r}]", (m,)),
            contact_points_m=_segment_array(tables["contact_pts"][seg], f"contact_pts[{seg!r}]", (m, 3)),
            openings_m=None if openings is None else _segment_array(openings[seg], f"gripper_openings[{seg!r}]",
                                                                     (m,)),
        ))
    return segments
