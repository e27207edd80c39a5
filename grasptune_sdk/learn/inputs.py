"""Turning observations and stored records into encoder input tensors: one definition for training,
PPO rollouts and deployment, so the three cannot drift apart."""

from __future__ import annotations

import numpy as np
import torch

from ..errors import InvalidInputError
from ..observation import HISTORY_DIM, HISTORY_LEN, POLICY_GRID, STATE_DIM, Observation
from .dataset import DemoArrays

ENCODER_INPUTS = ("depth", "tactile_left", "tactile_right", "state", "history")
_SHAPES = {"depth": POLICY_GRID, "tactile_left": POLICY_GRID, "tactile_right": POLICY_GRID,
           "state": (STATE_DIM,), "history": (HISTORY_LEN, HISTORY_DIM)}


def observation_tensors(obs: Observation) -> tuple[torch.Tensor, ...]:
    """(depth, tactile_left, tactile_right, state, history), each with a leading batch dim of 1, float32."""
    raw = (obs.depth_m, obs.tactile_left_m, obs.tactile_right_m, obs.state, obs.history)
    out = []
    for name, arr in zip(ENCODER_INPUTS, raw):
        a = np.asarray(arr, dtype=np.float32)
        if a.shape != _SHAPES[name]:
            raise InvalidInputError(f"obs.{name}", a.shape, f"shape {_SHAPES[name]}")
        out.append(torch.from_numpy(np.ascontiguousarray(a)).unsqueeze(0))
    return tuple(out)


def record_tensors(arrays: DemoArrays, idx: np.ndarray, fields: tuple[str, ...] = ENCODER_INPUTS,
                   device: str | torch.device = "cpu") -> tuple[torch.Tensor, ...]:
    """Gather records ``idx`` of ``fields`` as float32 tensors (maps are float16 in RAM)."""
    return tuple(torch.from_numpy(getattr(arrays, f)[idx]).to(device=device, dtype=torch.float32) for f in fields)
