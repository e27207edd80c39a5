"""Stage I: the contact-semantic encoder ``Z_t = f_theta(o_t)`` (paper, Methodology, Stage I).

Data flow (B = batch, d = token width, T = tokens per map = (64 / patch)^2)::

    D (B,64,64) --E_D--> V (B,T,d)           T^L, T^R (B,64,64) --E_T (shared)--> U^L, U^R (B,T,d)
    Q~ = Q + g_x(x~)                    (B,7,d)  seven role-specific queries conditioned on the state
    C  = A_cross^T(Q~, [U^L, U^R])     (B,7,d)  tactile block (pre-norm residual cross-attention + 4x FFN)
    C- = A_cross^V(C, V)               (B,7,d)  depth block, separate parameters
    alpha = 1 - exp(-(S^L + S^R) / 10), S in reference pixels (state entries 0, 1 times 1000)
    s^C = alpha * LN((<C> + <C->) / 2)           <.> = mean over the 7 slots
    M = [s^D, s^L, s^R, s^T, |s^L - s^R|]        token means per modality, s^T over [U^L, U^R]
    Z = LN(FiLM(P_theta[M, s^C], x~) + E_h(h)),  FiLM(u) = u * (1 + 0.1 tanh gamma(x~)) + 0.1 beta(x~)

Tokenizers are ViT patch embeddings (Conv2d kernel = stride = patch, learned positions, LayerNorm):
the paper's CNN tokenizer is ~5x slower to train on this CPU (specs/learning.md sections 3 and 6); the
patch size is a config knob (16 -> 16 tokens per map, 8 -> the paper's 64). Left and right stay named
separately up to the concatenated tactile context and the ordered summaries ``s^L, s^R``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from ..errors import InvalidInputError
from ..observation import HISTORY_DIM, HISTORY_LEN, LEGACY_STATE_DIM, POLICY_GRID, STATE_DIM
from .normalize import InputNormalizer

N_QUERIES = 7
QUERY_NAMES = ("d_left", "d_right", "d_weak", "d_balance", "risk", "soft", "final")
# state entries computed from the tactile maps (areas, centroids, peaks, balance, contact/readiness flags,
# weak-side area): what the no-tactile ablation masks; residual pose, finger state, progress stay
TACTILE_STATE_IDX = (0, 1, 2, 3, 4, 5, 6, 7, 8, 15, 16, 17, 18, 19, 20, 22)
TACTILE_HISTORY_IDX = (0, 1, 2, 3, 4)  # areas, peaks, balance
GATE_SCALE_PX = 10.0
FILM_SCALE = 0.1


@dataclass(frozen=True)
class EncoderConfig:
    """Sizes and switches. ``use_queries=False`` is the no-semantic ablation, ``mask_tactile`` no-tactile."""

    d_model: int = 128
    z_dim: int = 256
    patch: int = 16
    heads: int = 4
    ffn_mult: int = 4
    use_queries: bool = True
    mask_tactile: bool = False
    # how many leading state entries the encoder reads: STATE_DIM, or LEGACY_STATE_DIM for checkpoints
    # trained before the depth-target entries (the layout only ever grows at the end)
    state_dim: int = STATE_DIM

    def __post_init__(self) -> None:
        if not LEGACY_STATE_DIM <= self.state_dim <= STATE_DIM:
            raise InvalidInputError("state_dim", self.state_dim, f"{LEGACY_STATE_DIM}..{STATE_DIM}")
        if POLICY_GRID[0] % self.patch or POLICY_GRID[1] % self.patch:
            raise InvalidInputError("patch", self.patch, f"a divisor of the {POLICY_GRID} policy grid")
        if self.d_model % self.heads:
            raise InvalidInputError("heads", self.heads, f"a divisor of d_model={self.d_model}")


def state_prefix(state: torch.Tensor, width: int) -> torch.Tensor:
    """The first ``width`` state entries (B, width): a checkpoint of an older, shorter layout reads its prefix."""
    return state if state.shape[-1] == width else state[..., :width]


def contact_gate(area_left_px: torch.Tensor, area_right_px: torch.Tensor) -> torch.Tensor:
    """``alpha = 1 - exp(-(S^L + S^R) / 10)`` with areas in pixels (negative areas count as 0)."""
    total = area_left_px.clamp(min=0) + area_right_px.clamp(min=0)
    return 1.0 - torch.exp(-total / GATE_SCALE_PX)


def film(u: torch.Tensor, gamma: torch.Tensor, beta: torch.Tensor) -> torch.Tensor:
    """``u * (1 + 0.1 tanh(gamma)) + 0.1 beta``: a bounded modulation that cannot erase ``u``."""
    return u * (1.0 + FILM_SCALE * torch.tanh(gamma)) + FILM_SCALE * beta


class PatchTokenizer(nn.Module):
    """(B, 64, 64) map -> (B, T, d) tokens."""

    def __init__(self, patch: int, d_model: int) -> None:
        super().__init__()
        n_tokens = (POLICY_GRID[0] // patch) * (POLICY_GRID[1] // patch)
        self.proj = nn.Conv2d(1, d_model, kernel_size=patch, stride=patch)
        self.pos = nn.Parameter(torch.randn(1, n_tokens, d_model) * 0.02)
        self.norm = nn.LayerNorm(d_model)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        tokens = self.proj(x.unsqueeze(1)).flatten(2).transpose(1, 2)
        return self.norm(tokens + self.pos)


class CrossBlock(nn.Module):
    """``R = X + Attn(LN_q X, LN_c Y)``; ``out = R + FFN(LN_f R)`` with a 4x GELU FFN."""

    def __init__(self, d_model: int, heads: int, ffn_mult: int) -> None:
        super().__init__()
        self.ln_q, self.ln_c, self.ln_f = nn.LayerNorm(d_model), nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.attn = nn.MultiheadAttention(d_model, heads, batch_first=True)
        self.ffn = nn.Sequential(nn.Linear(d_model, ffn_mult * d_model), nn.GELU(),
                                 nn.Linear(ffn_mult * d_model, d_model))

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        ctx = self.ln_c(y)
        r = x + self.attn(self.ln_q(x), ctx, ctx, need_weights=False)[0]
        return r + self.ffn(self.ln_f(r))


def _mlp(n_in: int, hidden: int, n_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, hidden), nn.GELU(), nn.Linear(hidden, n_out))


class ContactSemanticEncoder(nn.Module):
    """Raw observation tensors -> ``(Z (B, z_dim), C (B, 7, d))``; see the module docstring.

    Inputs: depth, tactile_left, tactile_right (B, 64, 64) metres; state (B, STATE_DIM), of which the first
    ``config.state_dim`` entries are read; history (B, 3, 12); layouts in :mod:`grasptune_sdk.observation`.
    ``C`` is the tactile block's query readout the Stage I contact-query head reads; it has 0 slots when
    ``use_queries`` is off.
    """

    def __init__(self, config: EncoderConfig | None = None) -> None:
        super().__init__()
        cfg = self.config = config or EncoderConfig()
        d, z = cfg.d_model, cfg.z_dim
        self.normalizer = InputNormalizer(cfg.state_dim)
        self.depth_tokens = PatchTokenizer(cfg.patch, d)
        self.tactile_tokens = PatchTokenizer(cfg.patch, d)  # E_T, shared by both fingers
        if cfg.use_queries:
            self.queries = nn.Parameter(torch.randn(N_QUERIES, d) * 0.02)
            self.query_state = _mlp(cfg.state_dim, d, d)  # g_x
            self.tactile_block = CrossBlock(d, cfg.heads, cfg.ffn_mult)
            self.depth_block = CrossBlock(d, cfg.heads, cfg.ffn_mult)
            self.semantic_norm = nn.LayerNorm(d)
        self.joint = nn.Linear((6 if cfg.use_queries else 5) * d, z)  # P_theta
        self.film = _mlp(cfg.state_dim, z, 2 * z)  # gamma(x~), beta(x~)
        self.history_proj = nn.Linear(HISTORY_LEN * HISTORY_DIM, z)  # E_h
        self.out_norm = nn.LayerNorm(z)
        state_keep = torch.ones(cfg.state_dim)
        hist_keep = torch.ones(HISTORY_DIM)
        if cfg.mask_tactile:
            state_keep[list(TACTILE_STATE_IDX)] = 0.0
            hist_keep[list(TACTILE_HISTORY_IDX)] = 0.0
        self.register_buffer("state_keep", state_keep, persistent=False)
        self.register_buffer("history_keep", hist_keep, persistent=False)

    def forward(self, depth: torch.Tensor, tactile_left: torch.Tensor, tactile_right: torch.Tensor,
                state: torch.Tensor, history: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        cfg, nrm = self.config, self.normalizer
        b = state.shape[0]
        state = state_prefix(state, cfg.state_dim)
        if cfg.mask_tactile:
            tactile_left, tactile_right = torch.zeros_like(tactile_left), torch.zeros_like(tactile_right)
            state, history = state * self.state_keep, history * self.history_keep
        x = nrm.state(state)
        v = self.depth_tokens(nrm.depth(depth))
        both = self.tactile_tokens(nrm.tactile(torch.cat([tactile_left, tactile_right], dim=0)))
        u_l, u_r = both[:b], both[b:]
        u = torch.cat([u_l, u_r], dim=1)
        s_d, s_l, s_r, s_t = v.mean(1), u_l.mean(1), u_r.mean(1), u.mean(1)
        parts = [s_d, s_l, s_r, s_t, (s_l - s_r).abs()]
        if cfg.use_queries:
            q = self.queries.unsqueeze(0) + self.query_state(x).unsqueeze(1)
            c = self.tactile_block(q, u)
            c_bar = self.depth_block(c, v)
            alpha = contact_gate(state[:, 0] * 1000.0, state[:, 1] * 1000.0).unsqueeze(1)
            parts.append(alpha * self.semantic_norm(0.5 * (c.mean(1) + c_bar.mean(1))))
        else:
            c = v.new_zeros(b, 0, cfg.d_model)
        gamma, beta = self.film(x).chunk(2, dim=-1)
        h = self.history_proj(nrm.history(history).flatten(1))
        z = self.out_norm(film(self.joint(torch.cat(parts, dim=-1)), gamma, beta) + h)
        return z, c

    def encode(self, depth: torch.Tensor, tactile_left: torch.Tensor, tactile_right: torch.Tensor,
               state: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        """``Z`` only (B, z_dim): what Stage II/III and deployment use."""
        return self.forward(depth, tactile_left, tactile_right, state, history)[0]
