"""The Stage III execution reward (paper, Stage III), from per-step contact features and the outcome:

``r_t = w_h I_hold + w_b q_bilateral + w_r q_ready + w_p q_post - w_d I_drop - w_tau I_timeout
- w_i q_imbalance - w_a ||a_t||^2``

* ``q_bilateral``: bilateral support, the weak-side (bottleneck) area relative to the post-close
  60 px level, capped at 1; 0 unless both fingers touch;
* ``q_ready``: 1 for strict readiness, 0.5 for soft readiness only;
* ``q_imbalance``: the balance ``B`` whenever anything touches;
* the terminal terms (``I_hold``, ``q_post``, ``I_drop``, ``I_timeout``) are paid on the episode's last step;
  ``q_post`` is :func:`grasptune_sdk.contact.post_close_quality` of the post-close contact.

The paper gives no weights; the defaults make the 3 s hold dominate (an episode of up to 200 steps of
shaping sums to well under ``w_h``) and keep the action penalty small next to a useful motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..contact import POST_MIN_PX, ContactFeatures, SideFeatures, balance, post_close_quality


@dataclass(frozen=True)
class RewardWeights:
    hold: float = 10.0  # w_h
    bilateral: float = 0.02  # w_b
    ready: float = 0.05  # w_r
    post: float = 2.0  # w_p
    drop: float = 5.0  # w_d
    timeout: float = 1.0  # w_tau
    imbalance: float = 0.02  # w_i
    action: float = 0.005  # w_a


@dataclass(frozen=True)
class RewardInfo:
    """What the environment reports after one refinement step (areas in reference pixels).

    Terminal fields are read only when ``terminal`` is true: ``stable_hold`` (held 3 s), ``dropped``
    (lifted, then lost), ``timeout`` (the refinement limit forced final closure), and the post-close
    contact ``post_area_left_px`` / ``post_area_right_px``.
    """

    area_left_px: float
    area_right_px: float
    soft_ready: bool = False
    strict_ready: bool = False
    terminal: bool = False
    stable_hold: bool = False
    dropped: bool = False
    timeout: bool = False
    post_area_left_px: float = 0.0
    post_area_right_px: float = 0.0


@dataclass(frozen=True)
class RewardTerms:
    """Each term before weighting, and the weighted total."""

    hold: float
    bilateral: float
    ready: float
    post: float
    drop: float
    timeout: float
    imbalance: float
    action: float
    total: float


def _post_quality(left_px: float, right_px: float) -> float:
    f = ContactFeatures(SideFeatures(left_px, 0.0, 0.0, 0.0), SideFeatures(right_px, 0.0, 0.0, 0.0),
                        balance(left_px, right_px))
    return post_close_quality(f)


def step_reward(info: RewardInfo, action: np.ndarray, w: RewardWeights | None = None) -> RewardTerms:
    """The reward of one step; ``action`` is the normalised action sent (clipped to [-1, 1])."""
    w = w or RewardWeights()
    left, right = float(info.area_left_px), float(info.area_right_px)
    both = left > 0 and right > 0
    q_b = min(min(left, right) / POST_MIN_PX, 1.0) if both else 0.0
    q_r = 1.0 if (info.strict_ready and both) else 0.5 if (info.soft_ready and both) else 0.0
    q_i = balance(left, right) if left + right > 0 else 0.0
    a2 = float(np.sum(np.clip(np.asarray(action, dtype=np.float64), -1, 1) ** 2))
    t = info.terminal
    hold = float(t and info.stable_hold)
    post = _post_quality(info.post_area_left_px, info.post_area_right_px) if t else 0.0
    drop, timeout = float(t and info.dropped), float(t and info.timeout)
    total = (w.hold * hold + w.bilateral * q_b + w.ready * q_r + w.post * post
             - w.drop * drop - w.timeout * timeout - w.imbalance * q_i - w.action * a2)
    return RewardTerms(hold, q_b, q_r, post, drop, timeout, q_i, a2, float(total))
