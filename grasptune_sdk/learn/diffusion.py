"""Stage II: an epsilon-prediction diffusion policy over H-step action chunks, conditioned on Z.

In-house cosine DDPM (``squaredcos_cap_v2``, 100 training steps, fixed-small variance, ``clip_sample``)
and a few-step DDIM sampler (eta 0, "leading" spacing, ``set_alpha_to_one``), the settings of
diffusion_policy's low-dim configs. specs/learning.md section 1.5 measured this formulation equal to
diffusers' schedulers to 0.0 and ~3x faster per step; not depending on diffusers saves ~128 MB and 2 s of
import. EMA follows diffusion_policy's ``EMAModel`` (inv_gamma 1, power 0.75, max 0.9999, per step).

Loss ``L_II = E || eps - eps_omega(A^(l), l, Z) ||^2`` with ``l`` uniform in [0, T).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import InvalidInputError
from ..observation import ACTION_DIM
from .unet import ConditionalUnet1D, UNetConfig


def cosine_betas(num_steps: int, max_beta: float = 0.999) -> torch.Tensor:
    """``beta_i = min(1 - abar((i+1)/T) / abar(i/T), max_beta)``, ``abar(t) = cos((t + 0.008) / 1.008 * pi/2)^2``."""
    def abar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2
    return torch.tensor([min(1 - abar((i + 1) / num_steps) / abar(i / num_steps), max_beta)
                         for i in range(num_steps)], dtype=torch.float64)


class CosineSchedule:
    """Noise schedule and the DDPM / DDIM update rules (all float32 on the chunk's device)."""

    def __init__(self, num_train_steps: int = 100) -> None:
        if num_train_steps < 2:
            raise InvalidInputError("num_train_steps", num_train_steps, "an integer >= 2")
        self.num_train_steps = num_train_steps
        self.betas = cosine_betas(num_train_steps).float()
        self.alphas_cumprod = torch.cumprod(1.0 - self.betas.double(), dim=0).float()

    def _abar(self, t: torch.Tensor, ref: torch.Tensor) -> torch.Tensor:
        return self.alphas_cumprod.to(ref.device)[t].view(-1, *([1] * (ref.dim() - 1)))

    def add_noise(self, x0: torch.Tensor, eps: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """``sqrt(abar_t) x0 + sqrt(1 - abar_t) eps`` for integer steps ``t`` (B,)."""
        a = self._abar(t, x0)
        return a.sqrt() * x0 + (1 - a).sqrt() * eps

    def ddim_timesteps(self, num_steps: int) -> list[int]:
        """Leading spacing, e.g. T=100, n=10 -> [90, 80, ..., 0]."""
        if not 1 <= num_steps <= self.num_train_steps:
            raise InvalidInputError("num_steps", num_steps, f"1..{self.num_train_steps}")
        ratio = self.num_train_steps // num_steps
        return [i * ratio for i in reversed(range(num_steps))]

    def ddim_step(self, eps: torch.Tensor, t: int, x_t: torch.Tensor, num_steps: int) -> torch.Tensor:
        """One deterministic DDIM update from ``t`` to ``t - T // num_steps`` (x0 clipped to [-1, 1])."""
        prev = t - self.num_train_steps // num_steps
        a_t = float(self.alphas_cumprod[t])
        a_prev = float(self.alphas_cumprod[prev]) if prev >= 0 else 1.0
        x0 = ((x_t - math.sqrt(1 - a_t) * eps) / math.sqrt(a_t)).clamp(-1.0, 1.0)
        return math.sqrt(a_prev) * x0 + math.sqrt(1 - a_prev) * eps

    def ddpm_step(self, eps: torch.Tensor, t: int, x_t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """One ancestral DDPM update from ``t`` to ``t - 1`` with fixed-small variance."""
        a_t = float(self.alphas_cumprod[t])
        a_prev = float(self.alphas_cumprod[t - 1]) if t > 0 else 1.0
        alpha_t, beta_t = a_t / a_prev, 1 - a_t / a_prev
        x0 = ((x_t - math.sqrt(1 - a_t) * eps) / math.sqrt(a_t)).clamp(-1.0, 1.0)
        mean = (math.sqrt(a_prev) * beta_t / (1 - a_t)) * x0 + (math.sqrt(alpha_t) * (1 - a_prev) / (1 - a_t)) * x_t
        if t == 0:
            return mean
        var = max((1 - a_prev) / (1 - a_t) * beta_t, 1e-20)
        return mean + math.sqrt(var) * noise


@dataclass(frozen=True)
class DiffusionConfig:
    unet: UNetConfig = UNetConfig()
    num_train_steps: int = 100
    inference_steps: int = 10  # DDIM steps for teacher labels and the no-adaptation deployment


class DiffusionPolicy(nn.Module):
    """The denoiser plus its schedule: :meth:`loss` for training, :meth:`sample` for chunks."""

    def __init__(self, config: DiffusionConfig | None = None) -> None:
        super().__init__()
        self.config = config or DiffusionConfig()
        self.model = ConditionalUnet1D(self.config.unet)
        self.schedule = CosineSchedule(self.config.num_train_steps)

    def loss(self, z: torch.Tensor, chunk: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Epsilon MSE for clean chunks (B, H, 4) in [-1, 1] given Z (B, cond_dim)."""
        b = chunk.shape[0]
        t = torch.randint(0, self.schedule.num_train_steps, (b,), generator=generator, device=chunk.device)
        eps = torch.randn(chunk.shape, generator=generator, device=chunk.device)
        noisy = self.schedule.add_noise(chunk, eps, t)
        return F.mse_loss(self.model(noisy, t, z), eps)

    @torch.no_grad()
    def sample(self, z: torch.Tensor, num_steps: int | None = None, method: str = "ddim",
               generator: torch.Generator | None = None) -> torch.Tensor:
        """Draw chunks (B, H, 4) in [-1, 1] for Z (B, cond_dim) with DDIM (``num_steps``) or full DDPM."""
        h = self.config.unet.horizon
        x = torch.randn((z.shape[0], h, ACTION_DIM), generator=generator, device=z.device)
        if method == "ddim":
            n = num_steps or self.config.inference_steps
            for t in self.schedule.ddim_timesteps(n):
                step = torch.full((z.shape[0],), t, dtype=torch.long, device=z.device)
                x = self.schedule.ddim_step(self.model(x, step, z), t, x, n)
        elif method == "ddpm":
            for t in reversed(range(self.schedule.num_train_steps)):
                step = torch.full((z.shape[0],), t, dtype=torch.long, device=z.device)
                noise = torch.randn(x.shape, generator=generator, device=z.device)
                x = self.schedule.ddpm_step(self.model(x, step, z), t, x, noise)
        else:
            raise InvalidInputError("method", method, "'ddim' or 'ddpm'")
        return x.clamp(-1.0, 1.0)


class EMA:
    """Exponential moving average of a module's parameters, diffusion_policy's ``EMAModel`` schedule:
    ``decay = 1 - (1 + step / inv_gamma) ** -power`` clamped to [0, max_value], 0 on the first update."""

    def __init__(self, model: nn.Module, inv_gamma: float = 1.0, power: float = 0.75,
                 max_value: float = 0.9999) -> None:
        self.averaged = copy.deepcopy(model).eval().requires_grad_(False)
        self.inv_gamma, self.power, self.max_value = inv_gamma, power, max_value
        self.step = 0

    def decay(self) -> float:
        step = self.step - 1
        if step <= 0:
            return 0.0
        return min(max(1 - (1 + step / self.inv_gamma) ** -self.power, 0.0), self.max_value)

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        d = self.decay()
        for avg, p in zip(self.averaged.parameters(), model.parameters()):
            avg.mul_(d).add_(p.detach(), alpha=1 - d)
        for avg_b, b in zip(self.averaged.buffers(), model.buffers()):
            avg_b.copy_(b)
        self.step += 1
