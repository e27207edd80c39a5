"""Frozen value types shared by every part of GraspTune. Units and frames are in the field names.

Tactile map convention (simulated and real sensors alike): each finger's map is a 2-D array in
metres of indentation, indexed ``[row, col]``. Rows run along the pad **width**, in the TCP ``+x``
direction (row 0 at the most negative x). Columns run along the pad **length**, in the TCP ``+z``
(approach) direction (column 0 nearest the palm, the last column at the fingertip end). Both fingers
use the same TCP-frame axes, so a contact at TCP ``(x, z)`` lands on the same ``[row, col]`` of the
left and right maps: the maps are not mirrored images of each pad's own face.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ProposalError
from .geometry import ORTHONORMAL_TOL, rotation_error


@dataclass(frozen=True)
class GripperSpec:
    """Geometry of a parallel-jaw gripper in the canonical TCP frame.

    ``pad_offset_m`` is the distance from the fingertip end back to the pad centre along the approach;
    adapters use it to place the TCP on the pad centres.
    """

    name: str = "builtin-parallel"
    max_opening_m: float = 0.116
    pad_width_m: float = 0.020  # along TCP x
    pad_length_m: float = 0.035  # along TCP z
    pad_offset_m: float = 0.0195
    finger_thickness_m: float = 0.010
    palm_to_pad_centre_m: float = 0.060


BUILTIN_GRIPPER = GripperSpec()
# Robotiq 2F-85 (85 mm stroke) carrying the same 20 x 35 mm tactile pads: the hardware path's default gripper
# and the realistic simulated world's (grasptune_sdk.world_config).
ROBOTIQ_2F85_GRIPPER = GripperSpec(name="robotiq-2f85", max_opening_m=0.085)


@dataclass(frozen=True)
class GraspProposal:
    """One 6-DoF parallel-jaw grasp in the canonical TCP frame, robot base frame.

    ``pose`` is ``T_base_tcp`` (4x4 float64, metres); ``width_m`` is the suggested opening;
    ``score`` is the generator's native score; ``source`` names the generator.
    Construction validates everything, so an invalid proposal never reaches an arm.
    """

    pose: np.ndarray
    width_m: float
    score: float = 1.0
    source: str = "user"
    max_opening_m: float = BUILTIN_GRIPPER.max_opening_m

    def __post_init__(self) -> None:
        try:
            pose = np.array(self.pose, dtype=np.float64)
        except (TypeError, ValueError):
            raise ProposalError("pose", type(self.pose).__name__, "a (4, 4) array of finite floats") from None
        if pose.shape != (4, 4):
            raise ProposalError("pose", f"shape {pose.shape}", "shape (4, 4)")
        if not np.all(np.isfinite(pose)):
            raise ProposalError("pose", "non-finite entries", "finite values (no NaN or inf)")
        if not np.allclose(pose[3], [0.0, 0.0, 0.0, 1.0], atol=ORTHONORMAL_TOL):
            raise ProposalError("pose", f"last row {pose[3].tolist()}", "[0, 0, 0, 1]")
        err, det = rotation_error(pose[:3, :3])
        if err > ORTHONORMAL_TOL:
            raise ProposalError("pose", f"rotation off orthonormal by {err:.3g}", f"<= {ORTHONORMAL_TOL:g}")
        if det < 0:
            raise ProposalError("pose", f"rotation determinant {det:.6f}", "+1 (a proper rotation, not a reflection)")
        try:
            width = float(self.width_m)
        except (TypeError, ValueError):
            raise ProposalError("width_m", self.width_m, f"(0, {self.max_opening_m}] metres") from None
        if not (math.isfinite(width) and 0.0 < width <= self.max_opening_m):
            raise ProposalError("width_m", width, f"(0, {self.max_opening_m}] metres")
        try:
            score = float(self.score)
        except (TypeError, ValueError):
            raise ProposalError("score", self.score, "a finite float") from None
        if not math.isfinite(score):
            raise ProposalError("score", score, "a finite float")
        pose.setflags(write=False)
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "width_m", width)
        object.__setattr__(self, "score", score)
        object.__setattr__(self, "source", str(self.source))

    def to_json(self) -> dict[str, Any]:
        return {"pose": self.pose.tolist(), "width_m": self.width_m, "score": self.score, "source": self.source}


@dataclass(frozen=True)
class ActionScale:
    """How an arm backend turns a normalised action ``a in [-1, 1]^4`` into a TCP increment.

    ``dx = a0 * x_m``, ``dy = a1 * y_m``, ``dz = max(a2, 0) * z_m`` (no retreat along the approach),
    ``dyaw = a3 * yaw_rad``; then the per-command norm limits apply (``None`` means none).
    """

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    max_translation_norm_m: float | None = None
    max_yaw_norm_rad: float | None = None


SIM_ACTION_SCALE = ActionScale(x_m=0.0015, y_m=0.0015, z_m=0.0004, yaw_rad=math.radians(2.0))


@dataclass(frozen=True)
class TactileFrame:
    """Both fingers' indentation maps (metres) at one instant, in the convention of this module."""

    left_m: np.ndarray
    right_m: np.ndarray
    timestamp_s: float
    seq: int = 0


@dataclass(frozen=True)
class ArmState:
    """What the arm reports at one control tick (base frame)."""

    tcp_pose_base: np.ndarray
    finger_width_m: float
    time_s: float
    fault: str | None = None  # a fault reason (protective stop, lost connection, ...) or None


class Phase(str, enum.Enum):
    """Execution phases, in order. ``Outcome.phase`` is the last phase reached."""

    VALIDATE = "validate"
    APPROACH = "approach"
    REFINE = "refine"
    FINAL_CLOSE = "final_close"
    POST_CLOSE = "post_close"
    LIFT = "lift"
    HOLD = "hold"
    DONE = "done"


@dataclass(frozen=True)
class StepRecord:
    """One refinement tick: what was observed, asked for, and actually sent.

    ``action`` is the policy's normalised output; ``sent_delta`` the physical TCP increment
    ``(dx_m, dy_m, dz_m, dyaw_rad)`` that passed the envelope, with ``clip_reasons``.
    ``privileged`` holds simulator-only data (never shown to a policy); ``cue`` is the scripted
    controller's 8-d privileged cue p_t when the policy emits one.
    """

    step: int
    phase: Phase
    action: np.ndarray
    sent_delta: np.ndarray
    residual: np.ndarray
    clip_reasons: tuple[str, ...]
    finger_width_m: float
    area_left_px: float
    area_right_px: float
    balance: float
    latency_s: dict[str, float] = field(default_factory=dict)
    cue: np.ndarray | None = None
    privileged: Any = None


@dataclass(frozen=True)
class Outcome:
    """Result of one executed grasp."""

    stable_hold: bool
    phase: Phase
    refinement_steps: int
    reason: str
    trace: tuple[StepRecord, ...] = ()
    final_residual: np.ndarray | None = None
    held_s: float = 0.0
    final_close_trigger: str = ""
    post_close_ready: bool | None = None
