"""Run the pure-PyTorch Contact-GraspNet on one point cloud: checkpoint loading, input selection, raw outputs.

This reproduces ``cgn_pytorch.inference()`` up to the selection step (``shared/specs/contact-graspnet-port.md``
section 6) and keeps every per-candidate output, which ``inference()`` itself drops. It does not threshold:
candidate ``k`` of every array is the ``k``-th level-0 FPS pick.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from grasptune_sdk.config import model_file
from grasptune_sdk.errors import CheckpointError, InvalidInputError

from .network import GRIPPER_DEPTH_M, GRIPPER_WIDTH_M, NUM_CANDIDATES, ContactGraspNet, assemble_grasps
from .pointnet2 import farthest_point_sample

WEIGHTS_RELATIVE = "contact_graspnet/current.pth"
MAX_POINTS = 20000  # the port's (and training's) cloud size
SUBSAMPLE_SEED = 0


@dataclass(frozen=True)
class CGNPrediction:
    """Raw per-candidate outputs for one cloud (2048 candidates, FPS order).

    Arrays are float32 and live in the **network frame**: the caller's frame minus ``centre_m`` (zeros when
    the cloud was not centred). ``input_rows`` are the caller's rows fed to the network, in feed order;
    ``fps_idx_level0`` indexes those fed points. ``poses`` are the port's gripper-base poses (x = closing,
    z = approach, pads 0.1034 m ahead); ``widths_m`` is ReLU(clamp(w, -0.08, 0.04)).
    """

    input_rows: np.ndarray  # (N',) int64
    centre_m: np.ndarray  # (3,) float64
    fps_idx_level0: np.ndarray  # (2048,) int64
    fps_idx_level1: np.ndarray  # (512,) int64
    fps_idx_level2: np.ndarray  # (128,) int64
    contact_points: np.ndarray  # (2048, 3)
    poses: np.ndarray  # (2048, 4, 4)
    logits: np.ndarray  # (2048,)
    scores: np.ndarray  # (2048,) sigmoid(logits)
    widths_m: np.ndarray  # (2048,)
    point_features: np.ndarray  # (2048, 131)

    def poses_in_input_frame(self) -> np.ndarray:
        """``poses`` as float64 in the caller's frame (the centre added back to the translations)."""
        poses = self.poses.astype(np.float64)
        poses[:, :3, 3] += self.centre_m
        return poses


def load_network(weights: str | os.PathLike[str] | None = None) -> ContactGraspNet:
    """The network in eval mode, loaded strictly from ``contact_graspnet/current.pth`` (or ``weights``)."""
    if weights is not None and not Path(weights).exists():
        # model_file() would fall back to the default folder; a mistyped path must not load other weights.
        raise InvalidInputError("weights", str(weights), "an existing checkpoint file or models folder")
    path = model_file(WEIGHTS_RELATIVE, weights)
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unpickling refused or a corrupt file: say which file
        raise CheckpointError(f"cannot read Contact-GraspNet checkpoint {path}: {exc}") from exc
    state = checkpoint.get("state_dict", checkpoint) if isinstance(checkpoint, dict) else None
    if not isinstance(state, dict):
        raise CheckpointError(f"{path} holds no state dict (expected cgn-pytorch 0.4.3 current.pth)")
    model = ContactGraspNet()
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise CheckpointError(f"{path} is not a cgn-pytorch 0.4.3 checkpoint: {exc}") from exc
    return model.eval()


def input_rows(num_points: int, max_points: int = MAX_POINTS, seed: int = SUBSAMPLE_SEED) -> np.ndarray:
    """Rows fed to the network: all, in order, when ``num_points <= max_points``; else a seeded draw.

    The draw keeps draw order (a random order, like the port's ``random.sample`` and the training clouds),
    so the lowest-index neighbour cap is not biased by a structured input order. Same seed, same rows.
    """
    if num_points <= max_points:
        return np.arange(num_points, dtype=np.int64)
    rng = np.random.default_rng(seed)
    return rng.choice(num_points, size=max_points, replace=False).astype(np.int64)


def validate_points(points_m: object, field: str = "points_m") -> np.ndarray:
    """``points_m`` as an (N, 3) float64 array with N >= 2048 finite rows, else :class:`InvalidInputError`."""
    try:
        pts = np.asarray(points_m, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, type(points_m).__name__, "an (N, 3) array of floats in metres") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidInputError(field, f"shape {pts.shape}", "shape (N, 3): xyz only, no extra columns")
    if pts.shape[0] < NUM_CANDIDATES:
        raise InvalidInputError(field, f"{pts.shape[0]} points", f">= {NUM_CANDIDATES} points")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise InvalidInputError(field, f"{int(bad.sum())} rows with NaN or inf (first: row {int(np.argmax(bad))})",
                                "finite coordinates")
    return pts


def predict(model: ContactGraspNet, points_m: np.ndarray, centre: bool = False) -> CGNPrediction:
    """Run the network on ``points_m`` (N, 3) metres, gravity-aligned (z up) for meaningful grasps.

    ``centre=False`` feeds the (selected) points exactly as given, cast to float32, which is what the
    reference fixture used; ``centre=True`` first subtracts their float64 mean, the training distribution.
    """
    pts = validate_points(points_m)
    rows = input_rows(pts.shape[0])
    pts = pts[rows]
    centre_m = pts.mean(axis=0) if centre else np.zeros(3)
    fed = torch.from_numpy((pts - centre_m).astype(np.float32))
    with torch.inference_mode():
        idx0 = farthest_point_sample(fed, NUM_CANDIDATES)
        heads = model(fed, idx0)
        poses, widths = assemble_grasps(heads, GRIPPER_DEPTH_M, GRIPPER_WIDTH_M)
        scores = torch.sigmoid(heads.logits)
    return CGNPrediction(
        input_rows=rows,
        centre_m=centre_m,
        fps_idx_level0=idx0.numpy(),
        fps_idx_level1=heads.fps_idx_level1.numpy(),
        fps_idx_level2=heads.fps_idx_level2.numpy(),
        contact_points=heads.contacts.numpy(),
        poses=poses.numpy(),
        logits=heads.logits.numpy(),
        scores=scores.numpy(),
        widths_m=widths.numpy(),
        point_features=heads.point_features.numpy(),
    )
