"""The safety envelope: the single gate between any controller and the arm.

Every TCP command of an episode passes through :class:`Envelope`; nothing else calls
``arm.servo_tcp`` or ``arm.move_free``. For a policy action it, in order:

1. rejects a non-finite or wrongly shaped output (clean abort with a reason, nothing sent);
2. clips the normalised action to ``[-1, 1]^4`` and scales it by the backend's :class:`ActionScale`
   (``dz`` only forward: ``max(a_z, 0)``);
3. applies the per-command norm limits of the backend (hardware: 3 mm, 2 deg);
4. applies contact-dependent forward-motion clipping (``dz *= forward_scale`` from the closure schedule);
5. clips the result so that the executed pose stays in the proposal-relative envelope
   (+-15 mm lateral, [0, 5] mm axial, +-5 deg yaw);

then sends the pose and returns a :class:`SentCommand` saying what was actually sent and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import apply_residual, is_rotation
from .types import ActionScale, GraspProposal


@dataclass(frozen=True)
class EnvelopeBounds:
    """Proposal-relative limits of the executed pose, in the proposal's TCP frame."""

    lateral_m: float = 0.015
    axial_min_m: float = 0.0
    axial_max_m: float = 0.005
    yaw_rad: float = math.radians(5.0)

    def lower(self) -> np.ndarray:
        return np.array([-self.lateral_m, -self.lateral_m, self.axial_min_m, -self.yaw_rad])

    def upper(self) -> np.ndarray:
        return np.array([self.lateral_m, self.lateral_m, self.axial_max_m, self.yaw_rad])


@dataclass(frozen=True)
class SentCommand:
    """What the envelope did with one action.

    ``delta`` is the increment actually applied ``(dx_m, dy_m, dz_m, dyaw_rad)`` in the proposal TCP frame;
    ``residual`` the commanded residual after it; ``reasons`` names every clip that changed the command.
    ``abort`` is a reason string when nothing was sent and the episode must end.
    """

    delta: np.ndarray
    residual: np.ndarray
    reasons: tuple[str, ...]
    abort: str = ""


def scale_action(action: np.ndarray, scale: ActionScale) -> tuple[np.ndarray, list[str]]:
    """Normalised ``[-1, 1]^4`` action to a physical TCP increment, with the per-command norm limits."""
    reasons: list[str] = []
    a = np.asarray(action, dtype=np.float64)
    clipped = np.clip(a, -1.0, 1.0)
    if np.any(clipped != a):
        reasons.append("action outside [-1, 1]")
    delta = np.array([clipped[0] * scale.x_m, clipped[1] * scale.y_m,
                      max(clipped[2], 0.0) * scale.z_m, clipped[3] * scale.yaw_rad])
    if clipped[2] < 0:
        reasons.append("no retreat along approach")
    if scale.max_translation_norm_m is not None:
        norm = float(np.linalg.norm(delta[:3]))
        if norm > scale.max_translation_norm_m:
            delta[:3] *= scale.max_translation_norm_m / norm
            reasons.append("translation norm limit")
    if scale.max_yaw_norm_rad is not None and abs(delta[3]) > scale.max_yaw_norm_rad:
        delta[3] = math.copysign(scale.max_yaw_norm_rad, delta[3])
        reasons.append("yaw limit")
    return delta, reasons


class Envelope:
    """The gate for one episode: holds the arm, the fixed proposal and the commanded residual."""

    def __init__(self, arm, proposal: GraspProposal, bounds: EnvelopeBounds | None = None) -> None:
        self._arm = arm
        self.proposal = proposal
        self.bounds = bounds or EnvelopeBounds()
        self.residual = np.zeros(4)

    def refine(self, action: object, forward_scale: float = 1.0) -> SentCommand:
        """Gate one policy action (see module docstring) and send it."""
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            return self._abort(f"policy output is not numeric ({type(action).__name__})")
        if a.shape != (4,):
            return self._abort(f"policy output has {a.size} values, expected 4 [dx, dy, dz, dyaw]")
        if not np.all(np.isfinite(a)):
            return self._abort(f"policy output is not finite: {a.tolist()}")
        delta, reasons = scale_action(a, self._arm.action_scale)
        fs = float(np.clip(forward_scale, 0.0, 1.0)) if math.isfinite(forward_scale) else 0.0
        if delta[2] > 0 and fs < 1.0:
            delta[2] *= fs
            reasons.append("contact forward clip")
        target = self.residual + delta
        bounded = np.clip(target, self.bounds.lower(), self.bounds.upper())
        if np.any(bounded != target):
            reasons.append("proposal envelope")
        delta = bounded - self.residual
        self.residual = bounded
        self._arm.servo_tcp(apply_residual(self.proposal.pose, bounded))
        return SentCommand(delta, bounded.copy(), tuple(reasons))

    def hold(self) -> None:
        """Re-send the current residual (keeps the TCP where it is)."""
        self._arm.servo_tcp(apply_residual(self.proposal.pose, self.residual))

    def scripted(self, pose_base: np.ndarray) -> None:
        """A scripted motion (approach, lift): checked for a finite proper pose, then sent."""
        self._arm.servo_tcp(self._checked(pose_base))

    def move_free(self, pose_base: np.ndarray) -> None:
        """Free-space move to the pre-grasp, checked like :meth:`scripted`."""
        self._arm.move_free(self._checked(pose_base))

    @staticmethod
    def _checked(pose_base: np.ndarray) -> np.ndarray:
        T = np.asarray(pose_base, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not is_rotation(T[:3, :3], 1e-5):
            raise ValueError("scripted TCP target is not a finite proper pose")
        return T

    def _abort(self, reason: str) -> SentCommand:
        return SentCommand(np.zeros(4), self.residual.copy(), (), abort=reason)
