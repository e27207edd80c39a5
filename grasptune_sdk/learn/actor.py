"""Stage III: the PPO actor-critic on the frozen Z (paper, Stage III; specs/learning.md sections 1.2-1.3).

* actor: MLP (Tanh) -> single-step mean ``mu_phi(Z) = tanh(.)`` in [-1, 1]^4, plus an auxiliary chunk head
  ``A_phi(Z)`` (H x 4, tanh) that keeps the multi-step teacher during the warm start;
* a state-independent log-std, initialised at log 0.1 and clamped to [log 0.01, log 0.2] (DPPO's Gaussian
  baseline): CleanRL's std 1.0 would swamp a distilled mean;
* a separate Tanh critic ``V(Z)``;
* orthogonal init (gain sqrt 2 hidden, 0.01 actor output, 1.0 critic output), as CleanRL.

The warm-start loss is ``rho(mu, a0_teacher) + lambda_c rho(A, A_teacher) + lambda_s ||A_0 - mu||^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn
from torch.distributions import Normal

from ..observation import ACTION_DIM


@dataclass(frozen=True)
class ActorConfig:
    z_dim: int = 256
    hidden: int = 256
    horizon: int = 4
    init_std: float = 0.1
    min_std: float = 0.01
    max_std: float = 0.2


def _layer(n_in: int, n_out: int, gain: float) -> nn.Linear:
    layer = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


def _trunk(n_in: int, hidden: int) -> nn.Sequential:
    g = math.sqrt(2)
    return nn.Sequential(_layer(n_in, hidden, g), nn.Tanh(), _layer(hidden, hidden, g), nn.Tanh())


class ActorCritic(nn.Module):
    """Gaussian policy and value function on Z (B, z_dim); actions in normalised units."""

    def __init__(self, config: ActorConfig | None = None) -> None:
        super().__init__()
        cfg = self.config = config or ActorConfig()
        self.actor = _trunk(cfg.z_dim, cfg.hidden)
        self.mean_head = _layer(cfg.hidden, ACTION_DIM, 0.01)
        self.chunk_head = _layer(cfg.hidden, cfg.horizon * ACTION_DIM, 0.01)
        self.log_std = nn.Parameter(torch.full((ACTION_DIM,), math.log(cfg.init_std)))
        self.critic = nn.Sequential(_trunk(cfg.z_dim, cfg.hidden), _layer(cfg.hidden, 1, 1.0))

    def mean(self, z: torch.Tensor) -> torch.Tensor:
        """``mu_phi(Z)`` (B, 4): the deployed action."""
        return torch.tanh(self.mean_head(self.actor(z)))

    def mean_and_chunk(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.actor(z)
        chunk = torch.tanh(self.chunk_head(h)).view(-1, self.config.horizon, ACTION_DIM)
        return torch.tanh(self.mean_head(h)), chunk

    def std(self) -> torch.Tensor:
        cfg = self.config
        return self.log_std.clamp(math.log(cfg.min_std), math.log(cfg.max_std)).exp()

    def distribution(self, z: torch.Tensor) -> Normal:
        mu = self.mean(z)
        return Normal(mu, self.std().expand_as(mu))

    def value(self, z: torch.Tensor) -> torch.Tensor:
        return self.critic(z).squeeze(-1)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.mean(z)


class PrivilegedCritic(nn.Module):
    """``V(Z, p)``: a Tanh critic on Z and ``n_privileged`` sim-truth features (an asymmetric actor-critic).

    Stage III only: the features come from the simulator (``RefineEnv.critic_features``), so this critic is
    never part of a deployed checkpoint; the actor it trains still reads Z alone.
    """

    def __init__(self, z_dim: int, n_privileged: int, hidden: int = 256) -> None:
        super().__init__()
        self.net = nn.Sequential(_trunk(z_dim + n_privileged, hidden), _layer(hidden, 1, 1.0))

    def forward(self, z: torch.Tensor, privileged: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([z, privileged], dim=-1)).squeeze(-1)


def distill_loss(actor: ActorCritic, z: torch.Tensor, teacher_chunk: torch.Tensor, lambda_c: float = 0.5,
                 lambda_s: float = 0.1) -> torch.Tensor:
    """The warm-start objective for teacher chunks (B, H, 4); ``teacher_chunk[:, 0]`` is ``a0``."""
    mu, chunk = actor.mean_and_chunk(z)
    return (F.smooth_l1_loss(mu, teacher_chunk[:, 0]) + lambda_c * F.smooth_l1_loss(chunk, teacher_chunk)
            + lambda_s * ((chunk[:, 0] - mu) ** 2).sum(-1).mean())
