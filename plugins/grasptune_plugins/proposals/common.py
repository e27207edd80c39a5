"""Canonical conversion helpers shared by the proposal adapters (no screening happens here).

Every generator's grasp frame maps onto GraspTune's canonical TCP frame (see
:mod:`grasptune_sdk.geometry`) with one axis relabelling ``C`` and one advance ``a`` along the
approach (``shared/specs/proposal-generators.md`` section 5)::

    T_tcp = T_native @ [C, 0] @ trans(0, 0, a),    a = tip_advance_m - pad_offset_m

``tip_advance_m`` is how far the generator's fingertip ends lie ahead of its native origin along the
approach; ``pad_offset_m`` is the *executing* gripper's fingertip-end-to-pad-centre distance. So the
executing fingertips land where the generator's fingertips were, and ``pad_offset_m = 0`` puts the
TCP on the fingertip ends. :func:`tcp_to_native_pose` is the exact inverse (for round trips).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import native_to_tcp, rot_y, rot_z, tcp_to_native
from grasptune_sdk.types import GraspProposal, GripperSpec

# Float32 network outputs are orthonormal to ~1e-7; anything looser than this is a malformed input,
# anything tighter is re-projected onto SO(3) before it reaches GraspProposal's 1e-6 check.
INPUT_ROTATION_TOL = 1e-4
# GraspProposal needs width > 0; a generator that reports a closed (0 m) width still gets a valid proposal.
MIN_WIDTH_M = 1e-3
MAX_PAD_OFFSET_M = 0.1


@dataclass(frozen=True)
class NativeFrame:
    """How one generator's grasp frame relates to the canonical TCP frame.

    ``axes`` is ``C`` (3x3): ``R_tcp = R_native @ C``. ``tip_advance_m`` is the distance from the
    native origin to the fingertip ends along the approach, or ``None`` when it varies per grasp
    (GraspNet/AnyGrasp: the row's ``depth``).
    """

    name: str
    axes: np.ndarray
    tip_advance_m: float | None


GRASPNET_FRAME = NativeFrame("graspnet", rot_y(math.pi / 2), None)  # approach x, closing y, origin = grasp centre
VGN_FRAME = NativeFrame("vgn", np.eye(3), 0.05)  # approach z, closing y, origin = palm centre, tips 5 cm ahead
CONTACT_GRASPNET_FRAME = NativeFrame("contact_graspnet", rot_z(-math.pi / 2), 0.1122)  # approach z, closing x


def _tip_advance(frame: NativeFrame, tip_advance_m: float | None) -> float:
    advance = frame.tip_advance_m if tip_advance_m is None else tip_advance_m
    if advance is None:
        raise InvalidInputError("tip_advance_m", None, f"a distance in metres ({frame.name} gives it per grasp)")
    return float(advance)


def native_to_tcp_pose(
    T_native: np.ndarray, frame: NativeFrame, pad_offset_m: float, tip_advance_m: float | None = None
) -> np.ndarray:
    """Canonical ``T_ref_tcp`` (4x4) from a native ``T_ref_native``, both in the same reference frame."""
    advance_m = _tip_advance(frame, tip_advance_m) - pad_offset_m
    return native_to_tcp(np.asarray(T_native, dtype=np.float64), frame.axes, advance_m)


def tcp_to_native_pose(
    T_tcp: np.ndarray, frame: NativeFrame, pad_offset_m: float, tip_advance_m: float | None = None
) -> np.ndarray:
    """Inverse of :func:`native_to_tcp_pose`: the generator's own pose for a canonical TCP pose."""
    advance_m = _tip_advance(frame, tip_advance_m) - pad_offset_m
    return tcp_to_native(np.asarray(T_tcp, dtype=np.float64), frame.axes, advance_m)


def resolve_pad_offset(pad_offset_m: float | None, gripper: GripperSpec) -> float:
    """The executing gripper's pad offset (metres): the argument, else ``gripper.pad_offset_m``."""
    value = gripper.pad_offset_m if pad_offset_m is None else pad_offset_m
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError("pad_offset_m", pad_offset_m, f"[0, {MAX_PAD_OFFSET_M}] metres") from None
    if not (math.isfinite(value) and 0.0 <= value <= MAX_PAD_OFFSET_M):
        raise InvalidInputError("pad_offset_m", value, f"[0, {MAX_PAD_OFFSET_M}] metres")
    return value


def clip_width(width_m: float, gripper: GripperSpec) -> float:
    """Clip a native width into ``[MIN_WIDTH_M, gripper.max_opening_m]`` so the proposal stays valid."""
    return float(min(max(float(width_m), MIN_WIDTH_M), gripper.max_opening_m))


def nearest_rotation(R: np.ndarray) -> np.ndarray:
    """The proper rotation closest to ``R`` (Frobenius norm), via SVD; works on (..., 3, 3)."""
    U, _, Vt = np.linalg.svd(R)
    D = np.ones(U.shape[:-1])
    D[..., -1] = np.sign(np.linalg.det(U @ Vt))
    return (U * D[..., None, :]) @ Vt


def check_rotations(R: np.ndarray, field: str, tol: float = INPUT_ROTATION_TOL) -> np.ndarray:
    """Validate (N, 3, 3) rotations and return them re-projected onto SO(3)."""
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    bad = np.flatnonzero((err > tol) | (det < 0))
    if bad.size:
        i = int(bad[0])
        raise InvalidInputError(
            field, f"row {i}: rotation off orthonormal by {err[i]:.3g}, det {det[i]:.4f}",
            f"a proper rotation (orthonormal within {tol:g}, det +1)",
        )
    return nearest_rotation(R)


def check_pose(T: object, field: str) -> np.ndarray:
    """Validate a rigid 4x4 transform (finite, last row 0 0 0 1, proper rotation); returns float64."""
    try:
        arr = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, type(T).__name__, "a (4, 4) rigid transform") from None
    if arr.shape != (4, 4):
        raise InvalidInputError(field, f"shape {arr.shape}", "shape (4, 4)")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, "non-finite entries", "finite values")
    if not np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise InvalidInputError(field, f"last row {arr[3].tolist()}", "[0, 0, 0, 1]")
    out = arr.copy()
    out[:3, :3] = check_rotations(arr[None, :3, :3], field)[0]
    return out


def check_array(value: object, field: str, shape: Sequence[int | None]) -> np.ndarray:
    """float64 array of the given shape (``None`` = any length), all finite."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, type(value).__name__, f"a numeric array of shape {_shape_text(shape)}") from None
    ok = arr.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, arr.shape))
    if not ok:
        raise InvalidInputError(field, f"shape {arr.shape}", f"shape {_shape_text(shape)}")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = np.argwhere(bad)[0]
        where = f"row {int(first[0])}" if arr.ndim > 1 else f"index {int(first[0])}"
        raise InvalidInputError(field, f"non-finite value at {where}", "finite values (no NaN or inf)")
    return arr


def _shape_text(shape: Sequence[int | None]) -> str:
    return "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def check_threshold(threshold: float | None) -> float | None:
    """``None`` or a finite float."""
    if threshold is None:
        return None
    try:
        value = float(threshold)
    except (TypeError, ValueError):
        raise InvalidInputError("threshold", threshold, "a finite float or None") from None
    if not math.isfinite(value):
        raise InvalidInputError("threshold", value, "a finite float or None")
    return value


def check_top_k(top_k: int | None) -> int | None:
    """``None`` or a positive integer."""
    if top_k is None:
        return None
    if isinstance(top_k, bool) or not isinstance(top_k, (int, np.integer)) or top_k < 1:
        raise InvalidInputError("top_k", top_k, "a positive integer or None")
    return int(top_k)


def check_weights(weights, relative: str):
    """``weights`` (None: the models folder's default) must be an existing file, or a models folder holding
    ``relative``: checked when the adapter is built, so ``--weights BAD_PATH`` fails before any scene runs."""
    if weights is None:
        return None
    from pathlib import Path

    p = Path(weights).expanduser()
    if p.is_file() or (p.is_dir() and (p / relative).is_file()):
        return weights
    raise InvalidInputError("weights", str(weights), f"an existing weights file, or a models folder holding {relative}")


def select(proposals: list[GraspProposal], threshold: float | None, top_k: int | None) -> list[GraspProposal]:
    """Keep ``score >= threshold`` (order kept); then, if ``top_k``, the k best by score (best first, stable)."""
    kept = proposals if threshold is None else [p for p in proposals if p.score >= threshold]
    if top_k is not None:
        order = sorted(range(len(kept)), key=lambda i: -kept[i].score)
        kept = [kept[i] for i in order[:top_k]]
    return kept


def make_proposal(T_base_tcp: np.ndarray, width_m: float, score: float, source: str, gripper: GripperSpec) -> GraspProposal:
    """A validated proposal with its width clipped to ``gripper``'s opening."""
    return GraspProposal(
        pose=T_base_tcp, width_m=clip_width(width_m, gripper), score=float(score), source=source,
        max_opening_m=gripper.max_opening_m,
    )


__all__ = [
    "CONTACT_GRASPNET_FRAME", "GRASPNET_FRAME", "INPUT_ROTATION_TOL", "MIN_WIDTH_M", "NativeFrame",
    "VGN_FRAME", "check_array", "check_weights", "check_pose", "check_rotations", "check_threshold", "check_top_k", "clip_width",
    "make_proposal", "native_to_tcp_pose", "nearest_rotation", "resolve_pad_offset", "select", "tcp_to_native_pose",
]
