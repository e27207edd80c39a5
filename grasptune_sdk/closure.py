"""The contact-dependent finger-closure schedule (paper, Deployment).

Closure advances from bilateral engagement, unilateral contact and recent history; strong unilateral
loading pauses closure and forward motion while the policy adjusts the TCP; bilateral readiness (strict or
soft) triggers final closure; at the refinement limit the controller performs final closure anyway.

The schedule is the same for every controller: policies move the TCP, this module moves the fingers.
Its per-tick decision also yields the cues the scripted controller emits in p_t (closing increment,
forward scale, freeze and strong-unilateral flags), and the trigger flags in the execution vector.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import contact
from .contact import ContactFeatures


@dataclass(frozen=True)
class ClosureConfig:
    """Closing increments are reductions of the commanded opening per control tick, in metres.

    The defaults are for a 100 Hz loop; :meth:`for_period` rescales them to another control period.
    """

    free_close_m: float = 0.0008  # no contact yet: close at 8 cm/s (total opening)
    unilateral_close_m: float = 0.0003  # one finger touching: keep closing gently toward the other side
    bilateral_close_m: float = 0.0002  # both touching: squeeze slowly until ready
    settle_factor: float = 0.5  # closing slows by this factor while contact area is still growing fast
    growth_px: float = 200.0  # "growing fast": total area up by this much since the previous tick
    strong_px: float = 400.0  # strong unilateral loading: stronger side area at least this ...
    strong_peak_m: float = 1.0e-3  # ... or its peak at least this, while the other side is below weak_px
    weak_px: float = contact.SOFT_WEAK_MIN_PX
    bilateral_forward_scale: float = 0.25  # forward motion allowed once both fingers are engaged
    max_refine_steps: int = 200

    def for_period(self, period_s: float) -> "ClosureConfig":
        k = period_s / 0.01
        return ClosureConfig(
            self.free_close_m * k, self.unilateral_close_m * k, self.bilateral_close_m * k, self.settle_factor,
            self.growth_px, self.strong_px, self.strong_peak_m, self.weak_px, self.bilateral_forward_scale,
            self.max_refine_steps,
        )


@dataclass(frozen=True)
class ClosureDecision:
    """What the schedule decided this tick."""

    close_increment_m: float  # how much to reduce the commanded opening now (>= 0)
    forward_scale: float  # in [0, 1]: multiplies the policy's forward (dz) motion in the envelope
    freeze: bool  # unilateral contact: forward approach frozen
    strong_unilateral: bool  # strong one-sided loading: closure and forward motion paused
    strict_ready: bool
    soft_ready: bool
    final_close: bool  # trigger final closure now
    trigger: str  # why final closure fired ("strict", "soft", "limit") or ""
    close_cue: float  # the closing increment normalised to [0, 1] (the Delta-c entry of p_t)


class ClosureSchedule:
    """Stateful per-episode schedule. Call :meth:`update` once per refinement tick."""

    def __init__(self, config: ClosureConfig | None = None) -> None:
        self.config = config or ClosureConfig()
        self._previous: ContactFeatures | None = None

    def reset(self) -> None:
        self._previous = None

    def update(self, f: ContactFeatures, step: int) -> ClosureDecision:
        cfg, prev = self.config, self._previous
        strict = contact.strict_ready(f, prev)
        soft = contact.soft_ready(f, prev)
        left_on, right_on = f.left.area_px > 0, f.right.area_px > 0
        strong_side = f.left if f.left.area_px >= f.right.area_px else f.right
        strong = (
            f.weak_px < cfg.weak_px
            and (strong_side.area_px >= cfg.strong_px or strong_side.peak_m >= cfg.strong_peak_m)
        )
        unilateral = left_on != right_on or (f.weak_px < cfg.weak_px and f.strong_px > 0)
        if strong:
            inc, fwd = 0.0, 0.0
        elif unilateral:
            inc, fwd = cfg.unilateral_close_m, 0.0
        elif left_on and right_on:
            inc, fwd = cfg.bilateral_close_m, cfg.bilateral_forward_scale
        else:
            inc, fwd = cfg.free_close_m, 1.0
        if prev is not None and f.total_px - prev.total_px >= cfg.growth_px:
            inc *= cfg.settle_factor
        trigger = "strict" if strict else "soft" if soft else ""
        if not trigger and step >= cfg.max_refine_steps:
            trigger = "limit"
        self._previous = f
        cue = inc / cfg.free_close_m if cfg.free_close_m > 0 else 0.0
        return ClosureDecision(inc, fwd, unilateral and not strong, strong, strict, soft, bool(trigger), trigger, cue)
