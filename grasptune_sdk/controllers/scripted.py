"""The ``scripted`` tactile controller, also the demonstrator the learned policy is trained from.

Rules, all on policy-visible contact features (TCP frame; the left finger is at -y):

* closing axis ``y``: move the TCP away from the stronger-contact side (toward that finger's outer side), so
  the stronger finger stops pushing the object while the opposing finger closes in and establishes
  support; proportional to the signed imbalance once both fingers touch;
* pad width axis ``x``: move toward the contact centroid, keeping the contact on the pads;
* yaw: with both fingers in contact at different pad rows (a flat face touched at its corners), turn
  toward face alignment;
* before any contact: move ``x`` and ``y`` toward the centroid of what the local depth image shows between
  the open fingers (``obs.depth_target``, computed once per tick by the observation builder; depth_cues.py), so a proposal that is off by more than the pad overlap still meets the
  object on both pads;
* approach ``z``: advance while the closure schedule allows forward motion (its forward-scale cue);
* strong unilateral contact freezes forward motion and only relieves the loaded finger.

Each step also emits the 8-d privileged cue ``p_t = [u_x, u_y, u_z, u_psi, delta_c, s_f, I_freeze, I_strong]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..observation import Observation
from ..protocols import PolicyOutput
from ..types import GraspProposal


@dataclass(frozen=True)
class ScriptedConfig:
    """Gains in normalised action units (see the arm's ActionScale for what one unit means)."""

    relieve_unilateral: float = 0.35  # |u_y| while one finger touches alone
    relieve_strong: float = 0.6  # |u_y| under strong unilateral loading
    balance_gain: float = 0.4  # u_y per unit of signed imbalance when both touch
    centre_gain: float = 0.5  # u_x per unit of contact-centroid row offset
    yaw_gain: float = 0.6  # u_yaw per unit of right-minus-left centroid row difference
    forward: float = 0.5  # u_z times the forward-scale cue
    deadband: float = 0.15  # ignore centroid offsets below this (pad-normalised)
    depth_gain_per_m: float = 250.0  # pre-contact u_x, u_y per metre of depth-centroid offset (4 mm -> 1)
    depth_deadband_m: float = 0.0015
    depth_max: float = 0.6  # |u| cap for depth centring (0.9 mm per tick at the simulation scale)


class ScriptedController:
    """Rule-based tactile refinement (see the module docstring)."""

    name: ClassVar[str] = "scripted"
    refines: ClassVar[bool] = True

    def __init__(self, config: ScriptedConfig | None = None) -> None:
        self.config = config or ScriptedConfig()

    def reset(self, proposal: GraspProposal) -> None:
        pass

    def act(self, obs: Observation) -> PolicyOutput:
        c, f, d = self.config, obs.features, obs.closure
        left, right = f.left.area_px, f.right.area_px
        total = left + right
        u = np.zeros(4)
        if total > 0:
            signed = (left - right) / total  # +1: only the left finger touches
            if d.strong_unilateral:
                u[1] = -np.sign(signed) * c.relieve_strong
            elif not f.bilateral or d.freeze:
                u[1] = -np.sign(signed) * c.relieve_unilateral
            else:
                u[1] = -c.balance_gain * signed
            rows = [s.centroid_row for s in (f.left, f.right) if s.area_px > 0]
            offset = float(np.mean(rows))
            if abs(offset) > c.deadband:
                u[0] = c.centre_gain * (offset - np.sign(offset) * c.deadband)
            if f.bilateral:
                diff = f.right.centroid_row - f.left.centroid_row
                if abs(diff) > c.deadband:
                    u[3] = c.yaw_gain * (diff - np.sign(diff) * c.deadband)
        else:
            u[0], u[1] = self._depth_centring(obs)
        u[2] = c.forward * d.forward_scale
        u = np.clip(u, -1.0, 1.0)
        cue = np.array([*u, d.close_cue, d.forward_scale, float(d.freeze), float(d.strong_unilateral)])
        return PolicyOutput(u, cue)

    def _depth_centring(self, obs: Observation) -> tuple[float, float]:
        """(u_x, u_y) toward the object seen between the open fingers; zeros when nothing is seen."""
        c = self.config
        target = obs.depth_target
        if target is None:
            return 0.0, 0.0
        out = []
        for offset_m in (target.x_m, target.y_m):
            excess = abs(offset_m) - c.depth_deadband_m
            out.append(float(np.sign(offset_m) * min(c.depth_max, c.depth_gain_per_m * excess)) if excess > 0 else 0.0)
        return out[0], out[1]
