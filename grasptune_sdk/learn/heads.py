"""Stage I heads and loss: action, action-chunk-conditioned contact queries, privileged cue.

* action head ``Z -> A_t`` (H x 4), the demonstrated residual actions (smooth-L1, ``L_act``);
* contact-query head: the chunk is projected into token space, ``C~^i = C^i + phi_A(A_t)`` for all 7 slots;
  five regression heads ``g_1..g_5`` (one output each: dL, dR, dW, dB, risk), ``g_6`` the soft-readiness
  logit, ``g_7`` the [strict, post] logits (``L_sem = sum_i MSE(r^i) + BCE(readiness)``);
* privileged head ``Z -> p_t`` (8), smooth-L1 on the entries that are present (NaN = masked, ``L_priv``).

``L_I = L_act + beta_c L_sem + beta_p L_priv`` with the paper's ``beta_c = 0.05``, ``beta_p = 0.10``.
During training ``A_t`` is the demonstrated next-H chunk; ``action_conditioning=False`` (ablation) drops
``phi_A`` and the slots see no chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ..observation import ACTION_DIM, CUE_DIM
from .encoder import _mlp

SLOT_OUTPUTS = (1, 1, 1, 1, 1, 1, 2)  # one per query slot: g_1..g_5 regression, g_6 soft, g_7 [strict, post]


@dataclass(frozen=True)
class HeadConfig:
    d_model: int = 128
    z_dim: int = 256
    horizon: int = 4
    hidden: int = 128
    action_conditioning: bool = True
    use_semantic: bool = True  # False with the encoder's use_queries=False (no-semantic ablation)


@dataclass
class StageIPrediction:
    action_chunk: torch.Tensor  # (B, H, 4)
    reg: torch.Tensor | None  # (B, 5)
    ready_logits: torch.Tensor | None  # (B, 3) [soft, strict, post]
    cue: torch.Tensor  # (B, 8)

    def float(self) -> "StageIPrediction":
        """The same prediction in float32 (losses are computed in fp32 after a bf16 forward)."""
        def f(t: torch.Tensor | None) -> torch.Tensor | None:
            return None if t is None else t.float()
        return StageIPrediction(f(self.action_chunk), f(self.reg), f(self.ready_logits), f(self.cue))


@dataclass
class StageILoss:
    total: torch.Tensor
    act: torch.Tensor
    sem: torch.Tensor
    priv: torch.Tensor


class StageIHeads(nn.Module):
    """Training-only heads on the encoder's ``(Z, C)``; see the module docstring."""

    def __init__(self, config: HeadConfig | None = None) -> None:
        super().__init__()
        cfg = self.config = config or HeadConfig()
        self.action = _mlp(cfg.z_dim, 2 * cfg.hidden, cfg.horizon * ACTION_DIM)
        self.privileged = _mlp(cfg.z_dim, cfg.hidden, CUE_DIM)
        if cfg.use_semantic:
            if cfg.action_conditioning:
                self.chunk_proj = _mlp(cfg.horizon * ACTION_DIM, cfg.d_model, cfg.d_model)  # phi_A
            self.slots = nn.ModuleList(
                nn.Sequential(nn.LayerNorm(cfg.d_model), nn.Linear(cfg.d_model, cfg.hidden), nn.GELU(),
                              nn.Linear(cfg.hidden, k))
                for k in SLOT_OUTPUTS)

    def forward(self, z: torch.Tensor, c: torch.Tensor, chunk: torch.Tensor) -> StageIPrediction:
        cfg = self.config
        act = self.action(z).view(-1, cfg.horizon, ACTION_DIM)
        cue = self.privileged(z)
        if not cfg.use_semantic:
            return StageIPrediction(act, None, None, cue)
        if cfg.action_conditioning:
            c = c + self.chunk_proj(chunk.flatten(1)).unsqueeze(1)
        outs = [head(c[:, i]) for i, head in enumerate(self.slots)]
        reg = torch.cat(outs[:5], dim=-1)
        ready = torch.cat(outs[5:], dim=-1)
        return StageIPrediction(act, reg, ready, cue)


def masked_smooth_l1(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Smooth-L1 averaged over the finite entries of ``target`` (0 when none are)."""
    mask = torch.isfinite(target)
    if not bool(mask.any()):
        return pred.sum() * 0.0
    return F.smooth_l1_loss(pred[mask], target[mask])


def stage1_loss(pred: StageIPrediction, chunk: torch.Tensor, reg: torch.Tensor, ready: torch.Tensor,
                cue: torch.Tensor, beta_c: float = 0.05, beta_p: float = 0.10) -> StageILoss:
    """``L_I``; targets: chunk (B, H, 4), reg (B, 5), ready (B, 3) in {0, 1}, cue (B, 8) possibly NaN."""
    act = F.smooth_l1_loss(pred.action_chunk, chunk)
    if pred.reg is not None and pred.ready_logits is not None:
        mse = ((pred.reg - reg) ** 2).mean(dim=0).sum()  # sum over the five slots of a per-slot MSE
        sem = mse + F.binary_cross_entropy_with_logits(pred.ready_logits, ready)
    else:
        sem = act * 0.0
    priv = masked_smooth_l1(pred.cue, cue)
    return StageILoss(act + beta_c * sem + beta_p * priv, act, sem, priv)

