"""Pre-contact cues from the local depth image: where the object sits between the open fingers.

Before either finger touches, tactile maps are blank and say nothing about a proposal that is off by more
than the pad overlap; the wrist depth image still shows the object. This module turns the policy-visible
64 x 64 local depth image into the object's centroid in the TCP frame, using only the camera's pinhole
geometry and the commanded finger opening (no simulator truth).

Camera convention (the ``sim-depth`` wrist camera and any real local camera that follows it): the camera
sits on the approach axis ``camera_to_tcp_m`` behind the TCP, looking along TCP +z; image columns grow
along TCP +y (left finger -> right finger), image rows grow along TCP -x. Depth is metric z-depth along
the optical axis, 0 = no return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .types import BUILTIN_GRIPPER


@dataclass(frozen=True)
class LocalDepthCamera:
    """Pinhole geometry of the local depth camera (defaults: the simulated wrist camera of the built-in hand)."""

    fovy_deg: float = 60.0
    size_px: int = 64
    camera_to_tcp_m: float = BUILTIN_GRIPPER.palm_to_pad_centre_m + 0.0005
    tip_beyond_tcp_m: float = BUILTIN_GRIPPER.pad_offset_m  # fingertip end, along TCP +z

    @property
    def focal_px(self) -> float:
        return self.size_px / 2.0 / math.tan(math.radians(self.fovy_deg) / 2.0)


@lru_cache(maxsize=8)
def _rays(cam: LocalDepthCamera, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel TCP x and y per metre of depth (pinhole model), computed once per camera and image size."""
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    return -(rows - (shape[0] - 1) / 2.0) / cam.focal_px, (cols - (shape[1] - 1) / 2.0) / cam.focal_px


@dataclass(frozen=True)
class DepthTarget:
    """The object's visible part within finger reach: centroid in the TCP frame (metres) and its pixel count."""

    x_m: float
    y_m: float
    pixels: int


def object_between_fingers(depth_m: np.ndarray, opening_m: float, camera: LocalDepthCamera | None = None,
                           *, margin_m: float = 0.002, min_pixels: int = 12) -> DepthTarget | None:
    """Centroid of the surface that lies within finger reach and between the finger inner faces.

    A pixel counts when its surface point is nearer than the fingertips (``tip_beyond_tcp_m`` less
    ``margin_m`` along TCP +z: the table and anything below the tips are excluded) and lies strictly
    between the fingers (``|y| < opening_m / 2 - margin_m``: the fingers themselves are excluded).
    Returns None when fewer than ``min_pixels`` pixels qualify (nothing graspable in view).
    """
    cam = camera or LocalDepthCamera()
    depth = np.asarray(depth_m, dtype=np.float64)
    x_per_m, y_per_m = _rays(cam, depth.shape)
    z_tcp = depth - cam.camera_to_tcp_m
    y_m = y_per_m * depth
    x_m = x_per_m * depth
    mask = (depth > 0) & (z_tcp < cam.tip_beyond_tcp_m - margin_m) & (np.abs(y_m) < opening_m / 2.0 - margin_m)
    count = int(mask.sum())
    if count < min_pixels:
        return None
    return DepthTarget(float(x_m[mask].mean()), float(y_m[mask].mean()), count)
