"""Input normalisation of the policy observation, fitted on the training split and stored as buffers.

* tactile maps (metres): divided by one shared scale (E_T is shared, so both sides must see the same
  units); no offset, so "no contact" stays exactly 0;
* depth (metres): one scalar mean and std;
* state (``state_dim`` of the encoder) and history columns (12): per-dimension mean and std; a dimension that is constant in the
  training data gets std 1 (a 0/1 flag never seen set must not be blown up by a tiny std);
* everything is clipped to +-10 after normalisation, as CleanRL does for observations.

Actions are not normalised: they are already ``[-1, 1]^4`` by the Policy contract, which is what the
diffusion model's ``clip_sample`` assumes. The module is part of the encoder, so it travels in every
checkpoint and runs inside ``act()``.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from ..observation import HISTORY_DIM, STATE_DIM

CLIP = 10.0
MIN_STD = 1e-3
MAP_FIT_RECORDS = 4096


def _robust_std(x: np.ndarray, axis) -> np.ndarray:
    std = np.asarray(x.std(axis=axis), dtype=np.float64)
    return np.where(std < MIN_STD, 1.0, std)


class InputNormalizer(nn.Module):
    """Maps raw observation tensors (metres, state units) to normalised ones; see the module docstring."""

    def __init__(self, state_dim: int = STATE_DIM) -> None:
        super().__init__()
        self.register_buffer("tactile_scale", torch.ones(()))
        self.register_buffer("depth_mean", torch.zeros(()))
        self.register_buffer("depth_std", torch.ones(()))
        self.register_buffer("state_mean", torch.zeros(state_dim))
        self.register_buffer("state_std", torch.ones(state_dim))
        self.register_buffer("history_mean", torch.zeros(HISTORY_DIM))
        self.register_buffer("history_std", torch.ones(HISTORY_DIM))

    @torch.no_grad()
    def fit(self, depth: np.ndarray, tactile_left: np.ndarray, tactile_right: np.ndarray, state: np.ndarray,
            history: np.ndarray) -> "InputNormalizer":
        """Fit from training records (numpy, any float dtype). The maps may be a subsample of the records
        (:data:`MAP_FIT_RECORDS` is plenty for three scalars); state and history should be all of them."""
        tac = np.concatenate([tactile_left.ravel(), tactile_right.ravel()]).astype(np.float32)
        nz = tac[tac > 0]
        # 99.9th percentile of touching pixels: robust to a few spikes, keeps typical contact near 0..1
        scale = float(np.percentile(nz, 99.9)) if nz.size else 1e-3
        d = depth.astype(np.float32)
        self.tactile_scale.fill_(max(scale, 1e-5))
        self.depth_mean.fill_(float(d.mean()))
        self.depth_std.fill_(float(_robust_std(d.ravel(), 0)))
        self.state_mean.copy_(torch.as_tensor(state.mean(axis=0), dtype=torch.float32))
        self.state_std.copy_(torch.as_tensor(_robust_std(state, 0), dtype=torch.float32))
        h = history.reshape(-1, HISTORY_DIM)
        self.history_mean.copy_(torch.as_tensor(h.mean(axis=0), dtype=torch.float32))
        self.history_std.copy_(torch.as_tensor(_robust_std(h, 0), dtype=torch.float32))
        return self

    def tactile(self, t: torch.Tensor) -> torch.Tensor:
        return (t / self.tactile_scale).clamp(-CLIP, CLIP)

    def depth(self, d: torch.Tensor) -> torch.Tensor:
        return ((d - self.depth_mean) / self.depth_std).clamp(-CLIP, CLIP)

    def state(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.state_mean) / self.state_std).clamp(-CLIP, CLIP)

    def history(self, h: torch.Tensor) -> torch.Tensor:
        return ((h - self.history_mean) / self.history_std).clamp(-CLIP, CLIP)
