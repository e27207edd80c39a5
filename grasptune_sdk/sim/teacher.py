"""A privileged demonstrator: the scripted controller with its pre-contact centring aimed by sim truth.

The scripted controller centres a proposal before contact on what the wrist depth image shows *between* the
open fingers (``depth_cues.py``). When a proposal is off by more than the pad overlap, most of the object lies
outside that region and the rule under-corrects; in the hard world most of its failures end with the lateral
residual at the +-15 mm envelope and the object touching neither finger (docs/results.md, issue 11).

:class:`TruthCentredTeacher` replaces only that pre-contact rule: until a pad first touches, it drives the
lateral residual toward where the true object geometry says the pads should be, at the full per-command rate,
clipped to the envelope. Every other rule (contact balancing, pad centring, yaw, forward motion, the closure
schedule's cues) is the scripted controller's. It reads simulator truth, so it is a measuring instrument
(``benchmarks/teacher_bound.py``: how much better pre-contact centring could gain under the envelope), never a
deployable policy, and it is not registered as a policy component. Its step output has the scripted layout
(action and 8-d cue), so it could serve as a demonstrator; it is not wired into ``grasptune collect``, because
the bound it measured on the hard distribution is small (docs/results.md).

:class:`AimedScripted` is the same replacement with a fixed aim instead of a truth target (lateral and yaw);
``benchmarks/aim_bound.py`` replays it over a grid of aims to bound what any aim-then-scripted controller
could hold. ``drive_toward`` is the one full-rate pre-contact rule both use.

Frames: the proposal's TCP frame (x across the pad, y the closing axis, z the approach), metres.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..controllers import ScriptedController
from ..envelope import EnvelopeBounds
from ..observation import STATE_RESIDUAL, Observation
from ..protocols import PolicyOutput
from ..types import ActionScale, GraspProposal, GripperSpec

MIN_BAND_POINTS = 3  # fewer true surface points across the pads than this: no target, the scripted rule acts


def lateral_target_m(points_base_m: np.ndarray, proposal: GraspProposal, gripper: GripperSpec,
                     bounds: EnvelopeBounds) -> np.ndarray | None:
    """Where the lateral residual ``(x_m, y_m)`` should go so that the pads straddle the true object.

    ``points_base_m`` (N, 3) are true surface samples in the base frame. Of the points in the pads' band along
    the approach (``|z| <= pad_length / 2`` in the proposal's TCP frame), the target x is the middle of their
    x extent, and the target y the middle of the y extent of those within half a pad width of it, both clipped
    to the envelope's lateral limit. None when fewer than ``MIN_BAND_POINTS`` points lie in the band.
    """
    R, t = proposal.pose[:3, :3], proposal.pose[:3, 3]
    local = (np.asarray(points_base_m, dtype=np.float64) - t) @ R
    band = np.abs(local[:, 2]) <= gripper.pad_length_m / 2.0
    if band.sum() < MIN_BAND_POINTS:
        return None
    x = local[band, 0]
    x_mid = 0.5 * (x.min() + x.max())
    across = band & (np.abs(local[:, 0] - x_mid) <= gripper.pad_width_m / 2.0)
    y = local[across, 1] if across.sum() >= MIN_BAND_POINTS else local[band, 1]
    y_mid = 0.5 * (y.min() + y.max())
    return np.clip(np.array([x_mid, y_mid]), -bounds.lateral_m, bounds.lateral_m)


class TruthCentredTeacher:
    """The scripted controller whose pre-contact lateral centring is aimed by sim truth (module docstring).

    ``world`` is a :class:`~grasptune_sdk.sim.SimWorld` (its ``object_points_base()`` and gripper are read at
    every pre-contact tick, so an object pushed during the approach is followed). ``bounds`` must be the
    executing Refiner's envelope (both default to :class:`EnvelopeBounds`): the current residual is read back
    from the observation's state, which the Refiner normalises by those bounds.
    """

    name: ClassVar[str] = "truth-centred"
    refines: ClassVar[bool] = True

    def __init__(self, world, scripted: ScriptedController | None = None, bounds: EnvelopeBounds | None = None,
                 scale: ActionScale | None = None) -> None:
        self.world = world
        self.scripted = scripted or ScriptedController()
        self.bounds = bounds or EnvelopeBounds()
        self.scale = scale or world.arm.action_scale  # what one action unit moves, as the envelope applies it
        self._proposal: GraspProposal | None = None
        self._touched = False

    def reset(self, proposal: GraspProposal) -> None:
        self.scripted.reset(proposal)
        self._proposal, self._touched = proposal, False

    def act(self, obs: Observation) -> PolicyOutput:
        out = self.scripted.act(obs)
        f = obs.features
        self._touched = self._touched or (f.left.area_px + f.right.area_px) > 0
        if self._touched or self._proposal is None:
            return out
        target = lateral_target_m(self.world.object_points_base(), self._proposal, self.world.gripper.spec,
                                  self.bounds)
        if target is None:
            return out
        return drive_toward(out, obs, target, None, self.bounds, self.scale)


def drive_toward(out: PolicyOutput, obs: Observation, target_xy_m: np.ndarray, target_yaw_rad: float | None,
                 bounds: EnvelopeBounds, scale: ActionScale) -> PolicyOutput:
    """``out`` with its lateral (and, when ``target_yaw_rad`` is given, yaw) action replaced by the full-rate
    command that moves the current residual (read back from ``obs.state``, normalised by ``bounds``) toward the
    target residual (proposal TCP frame, metres and radians); the scripted cue's u entries follow the action."""
    res = obs.state[STATE_RESIDUAL].astype(np.float64)
    u = np.asarray(out.action, dtype=np.float64).copy()
    u[:2] = np.clip((np.asarray(target_xy_m) - res[:2] * bounds.lateral_m) / np.array([scale.x_m, scale.y_m]),
                    -1.0, 1.0)
    if target_yaw_rad is not None:
        u[3] = float(np.clip((target_yaw_rad - res[3] * bounds.yaw_rad) / scale.yaw_rad, -1.0, 1.0))
    cue = None if out.cue is None else np.asarray(out.cue, dtype=np.float64).copy()
    if cue is not None:
        cue[:2] = u[:2]  # p_t's u_x, u_y are the teacher's own action (the scripted cue layout)
        if target_yaw_rad is not None:
            cue[3] = u[3]
    return PolicyOutput(u, cue)


class AimedScripted:
    """The scripted controller aimed at a fixed residual before contact: a measuring instrument.

    Until a pad first touches it drives the residual toward ``(x_m, y_m, yaw_rad)`` (proposal TCP frame, clipped
    to ``bounds``) at the full per-command rate; from the first touch on it is the scripted controller. Replayed
    over a grid of aims (``benchmarks/aim_bound.py``) it asks whether *any* place the envelope reaches would
    have held a trial the scripted controller drops. Reads no sim truth itself; the grid search is the oracle.
    """

    name: ClassVar[str] = "aimed-scripted"
    refines: ClassVar[bool] = True

    def __init__(self, x_m: float, y_m: float, yaw_rad: float, scale: ActionScale,
                 bounds: EnvelopeBounds | None = None, scripted: ScriptedController | None = None) -> None:
        self.bounds = bounds or EnvelopeBounds()
        b = self.bounds
        self.target_xy_m = np.clip(np.array([x_m, y_m], dtype=np.float64), -b.lateral_m, b.lateral_m)
        self.target_yaw_rad = float(np.clip(yaw_rad, -b.yaw_rad, b.yaw_rad))
        self.scale, self.scripted = scale, scripted or ScriptedController()
        self._touched = False

    def reset(self, proposal: GraspProposal) -> None:
        self.scripted.reset(proposal)
        self._touched = False

    def act(self, obs: Observation) -> PolicyOutput:
        out = self.scripted.act(obs)
        f = obs.features
        self._touched = self._touched or (f.left.area_px + f.right.area_px) > 0
        if self._touched:
            return out
        return drive_toward(out, obs, self.target_xy_m, self.target_yaw_rad, self.bounds, self.scale)
