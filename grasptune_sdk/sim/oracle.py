"""The oracle grasp: an antipodal parallel-jaw grasp computed from the object's true pose and geometry.

Works for any object (primitives or meshes): it only needs surface points of the collision geometry in the base
frame and the centre of mass. Candidates are top-down grasps at 2-degree yaw steps; if none fits, horizontal
side grasps at 15-degree headings. For each candidate the pads (20x35 mm) are centred on the COM's vertical
line at the COM height, raised so the fingertips clear the table and the palm clears the object's top; the
contact width is the object's extent along the closing axis inside the pad footprint, and the grasp centre is
shifted along the closing axis to the middle of that extent. The narrowest feasible candidate wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import pose_from_axes
from ..types import BUILTIN_GRIPPER, GripperSpec

TIP_CLEARANCE_M = 0.005  # fingertip end above the table
PALM_CLEARANCE_M = 0.005  # palm bottom above the object's top
OPENING_MARGIN_M = 0.008  # the open fingers must pass the object with this much room in total
FINGER_HALF_WIDTH_M = 0.011


@dataclass(frozen=True)
class OracleGrasp:
    """A TCP pose (4x4, base frame), the contact width across the pads and the candidate family."""

    pose: np.ndarray
    width_m: float
    kind: str  # "top-down" or "side"


def _evaluate(points: np.ndarray, centre: np.ndarray, R: np.ndarray, g: GripperSpec) -> tuple[float, float] | None:
    """(contact width, shift along closing axis) of the TCP frame ``R`` at ``centre``, or None if infeasible."""
    L = (points - centre) @ R  # local TCP coordinates: x across the pad, y closing, z approach
    in_pad = (np.abs(L[:, 0]) <= g.pad_width_m / 2) & (np.abs(L[:, 2]) <= g.pad_length_m / 2)
    if in_pad.sum() < 3:
        return None
    lo, hi = L[in_pad, 1].min(), L[in_pad, 1].max()
    shift = (lo + hi) / 2.0
    width = hi - lo
    # everything the open fingers sweep past between the palm and the fingertips must fit in the opening
    swept = (np.abs(L[:, 0]) <= FINGER_HALF_WIDTH_M) & (L[:, 2] <= g.pad_offset_m) & (L[:, 2] >= -g.palm_to_pad_centre_m)
    reach = np.abs(L[swept, 1] - shift).max() if swept.any() else 0.0
    if 2.0 * reach > g.max_opening_m - OPENING_MARGIN_M:
        return None
    # nothing of the object may sit where the palm is
    palm = (L[:, 2] < -g.palm_to_pad_centre_m + PALM_CLEARANCE_M) & (np.abs(L[:, 0]) <= 0.025)
    if palm.any() and np.abs(L[palm, 1] - shift).min() <= g.max_opening_m / 2 + 0.02:
        return None
    return float(width), float(shift)


def _best(points: np.ndarray, centre: np.ndarray, axes, g: GripperSpec, kind: str) -> OracleGrasp | None:
    """The narrowest feasible grasp among ``axes`` (an iterable of (approach, closing) pairs) at ``centre``."""
    best: OracleGrasp | None = None
    for approach, closing in axes:
        T = pose_from_axes(approach, closing, centre)
        res = _evaluate(points, centre, T[:3, :3], g)
        if res is None or (best is not None and res[0] >= best.width_m - 1e-4):
            continue
        width, shift = res
        T[:3, 3] = centre + closing * shift
        best = OracleGrasp(T, width, kind)
    return best


def _top_down(points: np.ndarray, com: np.ndarray, table_z: float, g: GripperSpec) -> OracleGrasp | None:
    top = points[:, 2].max()
    z_pad = max(com[2], table_z + g.pad_offset_m + TIP_CLEARANCE_M,
                top - (g.palm_to_pad_centre_m - PALM_CLEARANCE_M))
    approach = np.array([0.0, 0.0, -1.0])
    axes = ((approach, np.array([math.cos(y), math.sin(y), 0.0])) for y in np.deg2rad(np.arange(0.0, 180.0, 2.0)))
    return _best(points, np.array([com[0], com[1], z_pad]), axes, g, "top-down")


def _side(points: np.ndarray, com: np.ndarray, table_z: float, g: GripperSpec) -> OracleGrasp | None:
    z_pad = max(com[2], table_z + FINGER_HALF_WIDTH_M + TIP_CLEARANCE_M)
    axes = ((np.array([math.cos(h), math.sin(h), 0.0]), np.array([-math.sin(h), math.cos(h), 0.0]))
            for h in np.deg2rad(np.arange(0.0, 360.0, 15.0)))
    return _best(points, np.array([com[0], com[1], z_pad]), axes, g, "side")


def oracle_grasp(points_base: np.ndarray, com_base: np.ndarray, table_z: float = 0.0,
                 gripper: GripperSpec = BUILTIN_GRIPPER) -> OracleGrasp | None:
    """Best grasp for surface points ``points_base`` (N, 3) and centre of mass ``com_base`` (3,); None if none fits."""
    return _top_down(points_base, com_base, table_z, gripper) or _side(points_base, com_base, table_z, gripper)
