"""Synthetic demonstrations with learnable structure, for tests, smoke runs and timing benchmarks.

Not physics: each episode has two Gaussian contact blobs whose areas grow at random rates; the state,
history and readiness flags are derived from those areas the way :mod:`grasptune_sdk.observation` lays
them out, and the action follows scripted-controller-like rules of the state (relieve the stronger side,
centre on the contact, advance while free). A model that reads its inputs can therefore lower every loss.
"""

from __future__ import annotations

import numpy as np

from .. import contact as C
from ..contact import POST_MAX_BALANCE, POST_MIN_PX, REF_SHAPE
from ..observation import HISTORY_DIM, HISTORY_LEN, POLICY_GRID, STATE_DIM

_PX_PER_GRID = (REF_SHAPE[0] * REF_SHAPE[1]) / (POLICY_GRID[0] * POLICY_GRID[1])


def _blob_maps(area_px: np.ndarray, centre_row: np.ndarray, peak_m: np.ndarray) -> np.ndarray:
    """(N, 64, 64) indentation maps: a disc-like Gaussian whose above-threshold area ~ ``area_px``."""
    n = area_px.shape[0]
    rows, cols = np.mgrid[0:POLICY_GRID[0], 0:POLICY_GRID[1]].astype(np.float32)
    radius = np.sqrt(np.maximum(area_px / _PX_PER_GRID, 0.0) / np.pi).astype(np.float32) + 1e-3
    cr = (centre_row.astype(np.float32) + 1.0) * POLICY_GRID[0] / 2.0
    d2 = (rows[None] - cr[:, None, None]) ** 2 + (cols[None] - POLICY_GRID[1] / 2.0) ** 2
    maps = peak_m.astype(np.float32)[:, None, None] * np.exp(-d2 / (2.0 * (radius[:, None, None] / 1.5) ** 2))
    maps[area_px <= 0] = 0.0
    return maps.reshape(n, *POLICY_GRID)


def synthetic_episode(rng: np.random.Generator, n_steps: int = 40) -> tuple[dict[str, np.ndarray], dict]:
    """One episode's per-step arrays (the keys :class:`~grasptune_sdk.learn.dataset.EpisodeWriter` takes)
    and its meta (``post_close_ready``, ``stable_hold``)."""
    t = np.arange(n_steps, dtype=np.float64)
    onset = rng.uniform(0, n_steps / 3, size=2)
    rate = rng.uniform(5.0, 40.0, size=2)
    area = np.maximum(t[:, None] - onset[None, :], 0.0) * rate[None, :]  # (N, 2) reference px
    left, right = area[:, 0], area[:, 1]
    rows = np.clip(rng.uniform(-0.6, 0.6, size=2)[None, :] * np.exp(-t[:, None] / n_steps), -1, 1)
    peak = np.minimum(area / 4000.0, 1.0) * 1.5e-3 * rng.uniform(0.6, 1.4, size=2)[None, :]
    total = left + right
    signed = np.divide(left - right, total, out=np.zeros_like(total), where=total > 0)
    bal = np.abs(signed)
    weak, strong = np.minimum(left, right), np.maximum(left, right)
    bilateral = (left > 0) & (right > 0)
    strict = bilateral & (weak >= C.STRICT_MIN_PX) & (bal <= C.STRICT_MAX_BALANCE)
    strict[1:] &= strict[:-1]  # two consecutive frames
    strict[0] = False
    soft = (bilateral & (strong >= C.SOFT_STRONG_MIN_PX) & (weak >= C.SOFT_WEAK_MIN_PX)
            & (peak.max(axis=1) >= C.SOFT_MIN_PEAK_M) & (bal <= C.SOFT_MAX_BALANCE))  # without the growth clause
    forward = np.where(total == 0, 1.0, np.where(bilateral, 0.25, 0.0))

    action = np.zeros((n_steps, 4), dtype=np.float32)
    action[:, 0] = 0.5 * rows.mean(axis=1) * (total > 0)
    action[:, 1] = -0.4 * signed
    action[:, 2] = 0.5 * forward
    action[:, 3] = 0.6 * (rows[:, 1] - rows[:, 0]) * bilateral
    residual = np.cumsum(action, axis=0) * np.array([0.1, 0.1, 0.08, 0.2])

    state = np.zeros((n_steps, STATE_DIM), dtype=np.float32)
    state[:, 0], state[:, 1] = left / 1000, right / 1000
    state[:, 2], state[:, 4] = rows[:, 0], rows[:, 1]
    state[:, 6], state[:, 7], state[:, 8] = peak[:, 0] * 1e3, peak[:, 1] * 1e3, bal
    state[:, 9:13] = np.clip(residual, -1, 1)
    state[:, 13] = np.clip(1.0 - t / n_steps, 0, 1)
    state[:, 14] = np.where(total == 0, 1.0, 0.3)
    state[:, 15] = (~bilateral) & (total > 0)
    state[:, 17], state[:, 18] = strict, soft
    state[:, 19], state[:, 20] = left > 0, right > 0
    state[:, 21], state[:, 22], state[:, 23] = t / 200.0, weak / 1000, forward
    entry = state[:, [0, 1, 6, 7, 8, 9, 10, 11, 12, 13, 14, 23]]
    history = np.zeros((n_steps, HISTORY_LEN, HISTORY_DIM), dtype=np.float32)
    for k in range(1, HISTORY_LEN + 1):  # history[t, -k] = entry[t - k]
        history[k:, HISTORY_LEN - k] = entry[:-k]
    cue = np.concatenate([action, state[:, [14, 23, 15, 16]]], axis=1).astype(np.float32)

    depth = (0.25 + 0.02 * rng.standard_normal((1, *POLICY_GRID))).astype(np.float32)
    depth = np.repeat(depth, n_steps, axis=0) - (t / n_steps * 0.005)[:, None, None].astype(np.float32)
    arrays = {
        "depth": depth,
        "tactile_left": _blob_maps(left, rows[:, 0], peak[:, 0]),
        "tactile_right": _blob_maps(right, rows[:, 1], peak[:, 1]),
        "state": state, "history": history, "cue": cue, "action": action,
        "area_left_px": left, "area_right_px": right, "peak_left_m": peak[:, 0], "peak_right_m": peak[:, 1],
        "soft_ready": soft.astype(np.float32), "strict_ready": strict.astype(np.float32),
    }
    post = bool(weak[-1] >= POST_MIN_PX and bal[-1] <= POST_MAX_BALANCE)
    return arrays, {"post_close_ready": post, "stable_hold": post, "seed": int(rng.integers(1 << 31))}


def synthetic_store(path, n_classes: int = 3, per_class: int = 4, n_steps: int = 24, seed: int = 0):
    """Write a small synthetic store with :class:`EpisodeWriter`; returns the writer."""
    from .dataset import EpisodeWriter

    rng = np.random.default_rng(seed)
    writer = EpisodeWriter(path, {"source": "synthetic", "seed": seed})
    done = writer.completed_ids()
    for c in range(n_classes):
        for i in range(per_class):
            eid = f"c{c}-e{i}"
            arrays, meta = synthetic_episode(rng, n_steps)
            if eid not in done:
                writer.write_episode(eid, f"class{c}", arrays, meta)
    return writer
