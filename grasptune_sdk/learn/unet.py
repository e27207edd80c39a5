"""The Stage II denoiser: a conditional 1-D UNet over action chunks (B, H, 4), FiLM-conditioned on Z.

A re-implementation of diffusion_policy's ``ConditionalUnet1D`` (real-stanford/diffusion_policy,
``model/diffusion/conditional_unet1d.py``, specs/learning.md section 1.1): residual blocks of
Conv1d -> GroupNorm -> Mish, per-channel FiLM scale and bias from ``Mish -> Linear(cond)`` between the two
convolutions, a sinusoidal diffusion-step embedding concatenated with the global condition Z, stride-2
down / transposed-conv up sampling with skip concatenation. The default size (32, 64) with a 32-d step
embedding is the "small" UNet of specs/learning.md section 4 (0.46 M parameters): the stock
(256, 512, 1024) model takes ~11.5 h for 50 epochs on this CPU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from ..errors import InvalidInputError
from ..observation import ACTION_DIM


@dataclass(frozen=True)
class UNetConfig:
    horizon: int = 4
    cond_dim: int = 256  # Z
    step_embed_dim: int = 32
    down_dims: tuple[int, ...] = (32, 64)
    kernel_size: int = 5
    n_groups: int = 8

    def __post_init__(self) -> None:
        if self.horizon % (2 ** (len(self.down_dims) - 1)):
            raise InvalidInputError("horizon", self.horizon, f"a multiple of 2^{len(self.down_dims) - 1} "
                                    f"for down_dims={tuple(self.down_dims)}")
        if any(d % self.n_groups for d in self.down_dims):
            raise InvalidInputError("down_dims", tuple(self.down_dims), f"multiples of n_groups={self.n_groups}")


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        freq = torch.exp(torch.arange(half, device=t.device) * (-math.log(10000.0) / (half - 1)))
        arg = t.float()[:, None] * freq[None, :]
        return torch.cat([arg.sin(), arg.cos()], dim=-1)


class Conv1dBlock(nn.Sequential):
    def __init__(self, c_in: int, c_out: int, kernel: int, n_groups: int) -> None:
        super().__init__(nn.Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(n_groups, c_out), nn.Mish())


class CondResBlock1D(nn.Module):
    """Two conv blocks with FiLM ``scale * h + bias`` (from the condition) between them, plus a residual."""

    def __init__(self, c_in: int, c_out: int, cond_dim: int, kernel: int, n_groups: int) -> None:
        super().__init__()
        self.block1 = Conv1dBlock(c_in, c_out, kernel, n_groups)
        self.block2 = Conv1dBlock(c_out, c_out, kernel, n_groups)
        self.cond = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))
        self.residual = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()
        self.c_out = c_out

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        h = self.block1(x)
        scale, bias = self.cond(cond).view(-1, 2, self.c_out, 1).unbind(1)
        h = self.block2(scale * h + bias)
        return h + self.residual(x)


class ConditionalUnet1D(nn.Module):
    """``eps_omega(A^(l), l, Z)``: (B, H, 4) noisy chunk, (B,) integer step, (B, cond_dim) -> (B, H, 4)."""

    def __init__(self, config: UNetConfig | None = None) -> None:
        super().__init__()
        cfg = self.config = config or UNetConfig()
        dsed, k, g = cfg.step_embed_dim, cfg.kernel_size, cfg.n_groups
        self.step_encoder = nn.Sequential(SinusoidalPosEmb(dsed), nn.Linear(dsed, 4 * dsed), nn.Mish(),
                                          nn.Linear(4 * dsed, dsed))
        cond_dim = dsed + cfg.cond_dim
        dims = [ACTION_DIM, *cfg.down_dims]
        in_out = list(zip(dims[:-1], dims[1:]))
        self.down = nn.ModuleList()
        for i, (c_in, c_out) in enumerate(in_out):
            last = i == len(in_out) - 1
            self.down.append(nn.ModuleList([
                CondResBlock1D(c_in, c_out, cond_dim, k, g), CondResBlock1D(c_out, c_out, cond_dim, k, g),
                nn.Conv1d(c_out, c_out, 3, 2, 1) if not last else nn.Identity()]))
        mid = dims[-1]
        self.mid = nn.ModuleList([CondResBlock1D(mid, mid, cond_dim, k, g), CondResBlock1D(mid, mid, cond_dim, k, g)])
        self.up = nn.ModuleList()
        for c_in, c_out in reversed(in_out[1:]):  # as in diffusion_policy: the first level's skip is unused
            self.up.append(nn.ModuleList([
                CondResBlock1D(2 * c_out, c_in, cond_dim, k, g), CondResBlock1D(c_in, c_in, cond_dim, k, g),
                nn.ConvTranspose1d(c_in, c_in, 4, 2, 1)]))
        self.final = nn.Sequential(Conv1dBlock(cfg.down_dims[0], cfg.down_dims[0], k, g),
                                   nn.Conv1d(cfg.down_dims[0], ACTION_DIM, 1))

    def forward(self, chunk: torch.Tensor, step: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        cond = torch.cat([self.step_encoder(step), z], dim=-1)
        x = chunk.transpose(1, 2)
        skips = []
        for res1, res2, down in self.down:
            x = res2(res1(x, cond), cond)
            skips.append(x)
            x = down(x)
        for res in self.mid:
            x = res(x, cond)
        for res1, res2, up in self.up:
            x = torch.cat([x, skips.pop()], dim=1)
            x = up(res2(res1(x, cond), cond))
        return self.final(x).transpose(1, 2)
