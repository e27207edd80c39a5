"""Stage I supervision targets and action chunks, computed from one demonstration (paper, Stage I).

For a record at step ``t`` of an ``N``-step episode, with horizon ``H`` and ``t' = min(t + H, N - 1)``:

* area changes ``(S_t'^j - S_t^j) / 64`` clipped to ``[-4, 4]`` for ``j in {L, R, W}``, ``S^W = min(S^L, S^R)``
  (areas in reference pixels, see :mod:`grasptune_sdk.contact`);
* balance change ``B_t' - B_t`` clipped to ``[-1, 1]``, ``B = |S^L - S^R| / (S^L + S^R)`` (0 at zero area);
* risk: the largest peak indentation of either finger over ``[t, t']``, divided by a fixed training scale
  (:attr:`TargetConfig.risk_scale_m`) and clipped to ``[0, 1]``;
* readiness: soft and strict readiness at ``t'`` (the consequence of executing the chunk) and the
  episode-level post-close readiness, as 0/1 floats;
* the action chunk ``A_t = [a_t, ..., a_{t+H-1}]``, repeating the last action past the episode end.

Near the end the window shrinks to what is available (``t' = N - 1``), as the paper states.
Only numpy: the data writer uses this module without importing torch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError

AREA_CHANGE_DIVISOR_PX = 64.0
AREA_CHANGE_CLIP = 4.0
REG_NAMES = ("d_area_left", "d_area_right", "d_area_weak", "d_balance", "risk")
READY_NAMES = ("soft", "strict", "post")


@dataclass(frozen=True)
class TargetConfig:
    """Horizon ``H`` (records) and the fixed risk normalisation scale (metres of indentation)."""

    horizon: int = 4
    risk_scale_m: float = 2.0e-3  # 2 mm: twice the closure schedule's strong-peak level

    def __post_init__(self) -> None:
        if self.horizon < 1:
            raise InvalidInputError("horizon", self.horizon, "an integer >= 1")
        if not self.risk_scale_m > 0:
            raise InvalidInputError("risk_scale_m", self.risk_scale_m, "> 0 metres")


@dataclass(frozen=True)
class StageITargets:
    """Per-record targets of one episode: ``reg`` (N, 5) in :data:`REG_NAMES` order, ``ready`` (N, 3) in
    :data:`READY_NAMES` order, ``action_chunk`` (N, H, 4)."""

    reg: np.ndarray
    ready: np.ndarray
    action_chunk: np.ndarray


def balance_series(area_left_px: np.ndarray, area_right_px: np.ndarray) -> np.ndarray:
    """Balance per step; 0 where the total area is 0."""
    total = area_left_px + area_right_px
    diff = np.abs(area_left_px - area_right_px)
    return np.divide(diff, total, out=np.zeros_like(total, dtype=np.float64), where=total > 0)


def future_index(n_steps: int, horizon: int) -> np.ndarray:
    """``t' = min(t + H, N - 1)`` for every ``t``."""
    return np.minimum(np.arange(n_steps) + horizon, n_steps - 1)


def action_chunks(action: np.ndarray, horizon: int) -> np.ndarray:
    """(N, 4) actions -> (N, H, 4) chunks ``[a_t .. a_{t+H-1}]``, repeating the last action at the end."""
    n = action.shape[0]
    idx = np.minimum(np.arange(n)[:, None] + np.arange(horizon)[None, :], n - 1)
    return np.asarray(action, dtype=np.float32)[idx]


def window_max(values: np.ndarray, horizon: int) -> np.ndarray:
    """``max(values[t : t' + 1])`` for every ``t`` (inclusive window)."""
    n = values.shape[0]
    idx = np.minimum(np.arange(n)[:, None] + np.arange(horizon + 1)[None, :], n - 1)
    return values[idx].max(axis=1)


def _check_len(name: str, arr: np.ndarray, n: int) -> np.ndarray:
    a = np.asarray(arr, dtype=np.float64)
    if a.shape != (n,):
        raise InvalidInputError(name, a.shape, f"shape ({n},) matching the episode length")
    return a


def stage1_targets(*, area_left_px: np.ndarray, area_right_px: np.ndarray, peak_left_m: np.ndarray,
                   peak_right_m: np.ndarray, soft_ready: np.ndarray, strict_ready: np.ndarray,
                   action: np.ndarray, post_close_ready: bool,
                   config: TargetConfig | None = None) -> StageITargets:
    """All Stage I targets of one episode (module docstring). Areas in reference px, peaks in metres."""
    cfg = config or TargetConfig()
    action = np.asarray(action, dtype=np.float32)
    if action.ndim != 2 or action.shape[1] != 4 or action.shape[0] < 1:
        raise InvalidInputError("action", action.shape, "shape (N, 4) with N >= 1")
    n = action.shape[0]
    left = _check_len("area_left_px", area_left_px, n)
    right = _check_len("area_right_px", area_right_px, n)
    peak = np.maximum(_check_len("peak_left_m", peak_left_m, n), _check_len("peak_right_m", peak_right_m, n))
    soft = _check_len("soft_ready", soft_ready, n)
    strict = _check_len("strict_ready", strict_ready, n)

    tp = future_index(n, cfg.horizon)
    weak = np.minimum(left, right)
    bal = balance_series(left, right)
    reg = np.empty((n, 5), dtype=np.float32)
    for j, area in enumerate((left, right, weak)):
        reg[:, j] = np.clip((area[tp] - area) / AREA_CHANGE_DIVISOR_PX, -AREA_CHANGE_CLIP, AREA_CHANGE_CLIP)
    reg[:, 3] = np.clip(bal[tp] - bal, -1.0, 1.0)
    reg[:, 4] = np.clip(window_max(peak, cfg.horizon) / cfg.risk_scale_m, 0.0, 1.0)

    ready = np.empty((n, 3), dtype=np.float32)
    ready[:, 0] = soft[tp] > 0.5
    ready[:, 1] = strict[tp] > 0.5
    ready[:, 2] = float(bool(post_close_ready))
    return StageITargets(reg, ready, action_chunks(action, cfg.horizon))
