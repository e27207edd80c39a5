"""``GraspTunePolicy``: the learned residual policy behind the :class:`~grasptune_sdk.protocols.Policy` contract.

It loads an ``actor`` checkpoint (Stage III: encoder + PPO actor; deployed action = the Gaussian mean
``mu_phi(Z)``) or a ``diffusion`` checkpoint (the no-adaptation ablation: DDIM-sampled chunk, first action).
``act`` runs under ``torch.inference_mode`` on the calling thread with torch's intra-op threads set to
``num_threads`` (1 by default: a contended core gives 3-10x tails with more, specs/learning.md section 6).
The eager actor step runs as :class:`~grasptune_sdk.learn.fast_step.ActorStep` (the same kernels without
the module-call overhead; bit-identical actions). ``jit=True`` traces and freezes encoder + actor with
TorchScript instead.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from ..errors import CheckpointError
from ..observation import HISTORY_DIM, HISTORY_LEN, STATE_DIM, Observation
from ..protocols import PolicyOutput
from ..types import GraspProposal
from .checkpoint import LoadedCheckpoint, load_checkpoint
from .fast_step import ActorStep
from .inputs import observation_tensors

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent.parent / "assets" / "policy" / "grasptune_default.pt"
HOW_TO_TRAIN = (
    "train one with grasptune_sdk.learn.train.train_stage(1|2|3, data_dir, out_dir) and "
    "grasptune_sdk.learn.ppo.PPOTrainer(out_dir/'stage3_warm.pt', env_factory).train(out_dir), then pass "
    f"checkpoint_path=out_dir/'stage3.pt' or copy it to {DEFAULT_CHECKPOINT}"
)


class _ActorMean(nn.Module):
    """encoder + actor mean as one module (one trace, one call)."""

    def __init__(self, encoder: nn.Module, actor: nn.Module) -> None:
        super().__init__()
        self.encoder, self.actor = encoder, actor

    def forward(self, depth, tactile_left, tactile_right, state, history) -> torch.Tensor:
        return self.actor.mean(self.encoder.encode(depth, tactile_left, tactile_right, state, history))


class GraspTunePolicy:
    """The learned policy (``name = "grasptune"``). ``checkpoint_path=None`` loads the shipped default."""

    name: ClassVar[str] = "grasptune"
    refines: ClassVar[bool] = True
    requires: ClassVar[tuple[str, ...]] = ("torch",)

    def __init__(self, checkpoint_path: str | os.PathLike[str] | None = None, *, num_threads: int | None = 1,
                 jit: bool = False, ddim_steps: int | None = None, seed: int = 0) -> None:
        path = Path(checkpoint_path) if checkpoint_path is not None else DEFAULT_CHECKPOINT
        if checkpoint_path is None and not path.is_file():
            raise CheckpointError(f"no shipped default policy at {path}; {HOW_TO_TRAIN}")
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        self.checkpoint: LoadedCheckpoint = load_checkpoint(path, ("actor", "diffusion"))
        self.kind = self.checkpoint.kind
        self.meta = self.checkpoint.meta
        self.seed, self.ddim_steps = seed, ddim_steps
        self._generator = torch.Generator().manual_seed(seed)
        mods = self.checkpoint.modules
        if self.kind == "actor":
            self._net: nn.Module = _ActorMean(mods["encoder"], mods["actor"]).eval()
            # what act() runs: the traced module, or the flat eager step over the same parameters
            self._step = self._trace(self._net) if jit else ActorStep(self._net.encoder, self._net.actor)
        else:
            self._encoder, self._diffusion = mods["encoder"], mods["diffusion"]

    @staticmethod
    def _trace(net: nn.Module) -> nn.Module:
        example = (torch.zeros(1, 64, 64),) * 3 + (torch.zeros(1, STATE_DIM), torch.zeros(1, HISTORY_LEN, HISTORY_DIM))
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")  # TorchScript's deprecation notice; the traced graph is what we run
            return torch.jit.freeze(torch.jit.trace(net, example).eval())

    def reset(self, proposal: GraspProposal) -> None:
        """New episode: the diffusion sampler's noise restarts from the seed so episodes are repeatable."""
        self._generator.manual_seed(self.seed)

    def act(self, obs: Observation) -> PolicyOutput:
        """The normalised action ``a in [-1, 1]^4`` (float32, shape (4,)) for one observation."""
        inputs = observation_tensors(obs)
        with torch.inference_mode():
            if self.kind == "actor":
                a = self._step(*inputs)
            else:
                z = self._encoder.encode(*inputs)
                a = self._diffusion.sample(z, self.ddim_steps, generator=self._generator)[:, 0]
        return PolicyOutput(np.asarray(a[0], dtype=np.float32))
