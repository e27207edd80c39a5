"""The policy-visible observation o_t = {D_t, T_t^L, T_t^R, x~_t, h_t} and how it is built.

Nothing here reads simulator ground truth: the builder sees only tactile maps, the local depth image,
the arm's reported state and the closure schedule's decision. The 8-d privileged cue p_t and sim truth
live on :class:`~grasptune_sdk.types.StepRecord`, never on :class:`Observation`.

Layouts (fixed; learned checkpoints depend on them):

``state`` (x~_t, ``STATE_DIM`` = 27, float32)::

    0  area_L / 1000 (ref px)      1  area_R / 1000        2,3  centroid_L (row ~ +x, col ~ +z) in [-1, 1]
    4,5  centroid_R                6  peak_L (mm)          7  peak_R (mm)          8  balance B
    9..12 residual (x/15 mm, y/15 mm, z/5 mm, yaw/5 deg)   13 finger opening / max opening
    14 last closing increment (normalised)                  15 freeze flag          16 strong-unilateral flag
    17 strict-ready flag   18 soft-ready flag   19 left-contact flag   20 right-contact flag
    21 refinement progress t / N_ref                        22 weak-side area / 1000   23 forward scale
    24,25 depth target (x, y) / lateral bound (15 mm): what the local depth image shows between the open fingers, TCP frame
          (:func:`~grasptune_sdk.depth_cues.object_between_fingers`; 0 when nothing is seen)
    26 depth-target-seen flag

Entries 24-26 were appended on 2026-12-24 (policy v6): a checkpoint trained on the first 24 reads that prefix
(:attr:`~grasptune_sdk.learn.encoder.EncoderConfig.state_dim`).

``history`` (h_t, ``HISTORY_LEN`` x ``HISTORY_DIM`` = 3 x 12): the previous three ticks' entries of
``[area_L, area_R, peak_L, peak_R, balance, residual x4, opening, close increment, forward scale]`` (same
scales), oldest first, zero-padded at the start of an episode.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from .closure import ClosureConfig, ClosureDecision
from .contact import ContactFeatures
from .depth_cues import DepthTarget, LocalDepthCamera, object_between_fingers
from .envelope import EnvelopeBounds

POLICY_GRID = (64, 64)
STATE_DIM = 27
LEGACY_STATE_DIM = 24  # the layout before the depth-target entries (policies up to v5)
HISTORY_LEN = 3
HISTORY_DIM = 12
CUE_DIM = 8
ACTION_DIM = 4

# Named indices into ``state`` (the layout above); readers use these, never bare numbers.
STATE_AREA_LEFT, STATE_AREA_RIGHT = 0, 1
STATE_CENTROID_LEFT = slice(2, 4)
STATE_CENTROID_RIGHT = slice(4, 6)
STATE_PEAK_LEFT, STATE_PEAK_RIGHT, STATE_BALANCE = 6, 7, 8
STATE_RESIDUAL = slice(9, 13)
STATE_OPENING = 13  # finger opening / max opening
STATE_CLOSE_INCREMENT, STATE_FREEZE, STATE_STRONG_UNILATERAL = 14, 15, 16
STATE_STRICT_READY, STATE_SOFT_READY, STATE_LEFT_CONTACT, STATE_RIGHT_CONTACT = 17, 18, 19, 20
STATE_PROGRESS, STATE_WEAK_AREA, STATE_FORWARD_SCALE = 21, 22, 23
STATE_DEPTH_TARGET, STATE_DEPTH_SEEN = slice(24, 26), 26


@dataclass(frozen=True)
class Observation:
    """What a policy sees at one refinement tick. Arrays are float32; depth and tactile in metres."""

    depth_m: np.ndarray  # (64, 64)
    tactile_left_m: np.ndarray  # (64, 64)
    tactile_right_m: np.ndarray  # (64, 64)
    state: np.ndarray  # (STATE_DIM,)
    history: np.ndarray  # (HISTORY_LEN, HISTORY_DIM)
    features: ContactFeatures  # the same contact features, typed, for rule-based controllers
    closure: ClosureDecision
    step: int
    opening_m: float = float("nan")  # commanded finger opening (metres)
    # what the depth image shows between the open fingers (TCP frame, metres; None: nothing seen), computed
    # once per tick by the builder: state entries 24-26 and the scripted controller's pre-contact centring
    depth_target: DepthTarget | None = None


def resize_map(map_m: np.ndarray, shape: tuple[int, int] = POLICY_GRID) -> np.ndarray:
    """Area-average a tactile map (or depth image) to the policy grid, float32."""
    m = np.asarray(map_m, dtype=np.float32)
    if m.shape == shape:
        return m
    return cv2.resize(m, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)


class ObservationBuilder:
    """Builds :class:`Observation` s for one episode and keeps the short history."""

    def __init__(self, max_opening_m: float, closure: ClosureConfig, bounds: EnvelopeBounds | None = None,
                 camera: LocalDepthCamera | None = None) -> None:
        self.max_opening_m = max_opening_m
        self.closure_cfg = closure
        self.bounds = bounds or EnvelopeBounds()
        self.camera = camera or LocalDepthCamera()
        self._history: deque[np.ndarray] = deque(maxlen=HISTORY_LEN)

    def reset(self) -> None:
        self._history.clear()

    def _residual_norm(self, residual: np.ndarray) -> np.ndarray:
        b = self.bounds
        return np.array([residual[0] / b.lateral_m, residual[1] / b.lateral_m,
                         residual[2] / max(b.axial_max_m, 1e-9), residual[3] / b.yaw_rad])

    def _depth_target(self, depth_m: np.ndarray, opening_m: float) -> DepthTarget | None:
        return object_between_fingers(depth_m, opening_m, self.camera) if np.isfinite(opening_m) else None

    def _depth_target_norm(self, target: DepthTarget | None) -> tuple[float, float, float]:
        """(x, y) of the object between the open fingers over the lateral bound, and a seen flag."""
        if target is None:
            return 0.0, 0.0, 0.0
        return target.x_m / self.bounds.lateral_m, target.y_m / self.bounds.lateral_m, 1.0

    def build(self, *, depth_m: np.ndarray, left_m: np.ndarray, right_m: np.ndarray, f: ContactFeatures,
              decision: ClosureDecision, residual: np.ndarray, opening_m: float, step: int) -> Observation:
        res_n = self._residual_norm(residual)
        # the cue is computed on the policy-grid depth, the very image the scripted teacher centres on
        depth = np.nan_to_num(resize_map(depth_m), nan=0.0, posinf=0.0, neginf=0.0)
        target = self._depth_target(depth, opening_m)
        close_n = decision.close_cue
        opening_n = opening_m / self.max_opening_m
        state = np.array([
            f.left.area_px / 1000.0, f.right.area_px / 1000.0,
            f.left.centroid_row, f.left.centroid_col, f.right.centroid_row, f.right.centroid_col,
            f.left.peak_m * 1e3, f.right.peak_m * 1e3, f.balance, *res_n, opening_n, close_n,
            float(decision.freeze), float(decision.strong_unilateral), float(decision.strict_ready),
            float(decision.soft_ready), float(f.left.area_px > 0), float(f.right.area_px > 0),
            step / self.closure_cfg.max_refine_steps, f.weak_px / 1000.0, decision.forward_scale,
            *self._depth_target_norm(target),
        ], dtype=np.float32)
        history = np.zeros((HISTORY_LEN, HISTORY_DIM), dtype=np.float32)
        for i, entry in enumerate(self._history):
            history[HISTORY_LEN - len(self._history) + i] = entry
        entry = np.array([state[STATE_AREA_LEFT], state[STATE_AREA_RIGHT], state[STATE_PEAK_LEFT],
                          state[STATE_PEAK_RIGHT], state[STATE_BALANCE], *res_n, opening_n, close_n,
                          decision.forward_scale], dtype=np.float32)
        self._history.append(entry)
        return Observation(depth, resize_map(left_m), resize_map(right_m), state, history, f, decision, step,
                           float(opening_m), target)
