"""The deployed policy step (encoder + actor mean, batch 1) as a flat sequence of tensor kernels.

At batch 1 the step is ~80 tiny kernels, and in eager mode their Python dispatch costs as much as the
arithmetic: ``nn.Module.__call__`` (hooks, forward dispatch) around ~50 submodules, and
``F.multi_head_attention_forward``'s argument checking around two cross-attentions. :class:`ActorStep`
holds the same parameters and calls the same kernels on the same values in
the same order as :class:`~grasptune_sdk.learn.encoder.ContactSemanticEncoder` followed by
:meth:`~grasptune_sdk.learn.actor.ActorCritic.mean`, so its action is bit-identical to the module path
(``tests/learn/test_policy.py`` checks both on fixed observations for every encoder variant). Parameters
are used as they are (their ``requires_grad`` included: it steers ``matmul``'s kernel choice for the 3-d
attention inputs), except the stacked tokenizer kernels, positions and map normalisers and the state-MLP
first layers, which are copies taken when the step is built: build a new step after changing weights.
Inference only (call it under ``torch.inference_mode``); training keeps using the modules.

Fewer calls, same arithmetic: the three maps are normalised, tokenized and position-encoded as one stacked
tensor (element-wise IEEE operations give the same bits on any layout; layer norm works row by row),
Python-float constants are float32 0-d tensors, and the attention stays batch first, without
``MultiheadAttention``'s sequence-first transposes, while handing every matmul and SDPA the same values.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .actor import ActorCritic
from .encoder import FILM_SCALE, GATE_SCALE_PX, ContactSemanticEncoder, CrossBlock, PatchTokenizer, state_prefix
from .normalize import CLIP, InputNormalizer


def _linear(layer: nn.Linear) -> tuple[torch.Tensor, torch.Tensor | None]:
    return layer.weight, None if layer.bias is None else layer.bias


def _norm(layer: nn.LayerNorm) -> tuple[tuple[int, ...], torch.Tensor, torch.Tensor, float]:
    return tuple(layer.normalized_shape), layer.weight, layer.bias, layer.eps


class _Tokens:
    """Both :class:`PatchTokenizer` s (depth; tactile, shared by the fingers) from one grouped convolution.

    Each sample's depth, left and right maps are the three input channels of one conv with ``groups=3`` whose
    kernels are the depth kernel, then the tactile kernel twice: every output is the same patch-times-kernel
    sum as in the two separate convs (checked bit for bit by the tests), for one kernel launch instead of two
    and no channels computed only to be dropped.
    """

    def __init__(self, depth: PatchTokenizer, tactile: PatchTokenizer, normalizer: InputNormalizer) -> None:
        d_conv, t_conv = depth.proj, tactile.proj
        if (d_conv.kernel_size, d_conv.stride, d_conv.padding) != (t_conv.kernel_size, t_conv.stride, t_conv.padding):
            raise ValueError("ActorStep needs the depth and tactile tokenizers to share their patch geometry")
        self.width = d_conv.out_channels
        self.weight = torch.cat([d_conv.weight, t_conv.weight, t_conv.weight]).detach()  # cat copies
        self.bias = torch.cat([d_conv.bias, t_conv.bias, t_conv.bias]).detach()
        self.stride, self.padding = d_conv.stride, d_conv.padding
        self.pos = torch.stack([depth.pos[0], tactile.pos[0], tactile.pos[0]]).unsqueeze(0).detach()  # (1, 3, T, d)
        # the normaliser per channel: (depth - mean) / std, (tactile - 0) / scale; x - 0 is x exactly
        n = normalizer
        self.shift = torch.stack([n.depth_mean, torch.zeros(()), torch.zeros(())]).view(1, 3, 1, 1)
        self.scale = torch.stack([n.depth_std, n.tactile_scale, n.tactile_scale]).view(1, 3, 1, 1)
        self.norm = (_norm(depth.norm), _norm(tactile.norm))

    def __call__(self, maps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Raw depth, left and right maps stacked as (B, 3, 64, 64) -> depth tokens (B, T, d) and tactile tokens
        (B, 2, T, d) (left, then right)."""
        b, d = maps.shape[0], self.width
        x = ((maps - self.shift) / self.scale).clamp(-CLIP, CLIP)
        t = F.conv2d(x, self.weight, self.bias, self.stride, self.padding, groups=3)  # (B, 3d, h, w)
        tokens = t.view(b, 3, d, -1).transpose(2, 3) + self.pos  # (B, 3, T, d)
        return F.layer_norm(tokens[:, 0], *self.norm[0]), F.layer_norm(tokens[:, 1:], *self.norm[1])


class _Cross:
    """:class:`CrossBlock` with ``nn.MultiheadAttention``'s slow path (cross-attention, no mask, no dropout,
    ``batch_first``) written out: the in-projection split into q and packed kv, SDPA, out-projection."""

    def __init__(self, blk: CrossBlock) -> None:
        attn = blk.attn
        if attn.dropout != 0.0 or not attn.batch_first or not attn._qkv_same_embed_dim or attn.bias_k is not None:
            raise ValueError("ActorStep supports batch-first MultiheadAttention without dropout or bias_kv")
        e = self.embed = attn.embed_dim
        self.heads = attn.num_heads
        w, b = attn.in_proj_weight, attn.in_proj_bias
        self.q, self.kv = (w[:e], b[:e]), (w[e:], b[e:])
        self.out = _linear(attn.out_proj)
        self.ln_q, self.ln_c, self.ln_f = _norm(blk.ln_q), _norm(blk.ln_c), _norm(blk.ln_f)
        self.ffn_in, self.ffn_out = _linear(blk.ffn[0]), _linear(blk.ffn[2])
        self.gelu = blk.ffn[1].approximate

    def attention(self, query: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """(B, t, e) queries and (B, s, e) context -> (B, t, e), batch first throughout: the module's kernels on
        the same values without its sequence-first transposes. K and V stay strided views of the packed
        projection; SDPA's output is the same bits (tests/learn/test_policy.py, batch 1 and 3)."""
        b, t, e = query.shape
        h = self.heads
        hd = e // h
        q = F.linear(query, *self.q).view(b, t, h, hd).transpose(1, 2)  # (B, h, t, hd)
        kv = F.linear(context, *self.kv).view(b, -1, 2, h, hd).permute(2, 0, 3, 1, 4)  # (2, B, h, s, hd)
        out = F.scaled_dot_product_attention(q, kv[0], kv[1])  # (B, h, t, hd)
        return F.linear(out.transpose(1, 2).reshape(b, t, e), *self.out)

    def __call__(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        ctx = F.layer_norm(y, *self.ln_c)
        r = x + self.attention(F.layer_norm(x, *self.ln_q), ctx)
        hidden = F.gelu(F.linear(F.layer_norm(r, *self.ln_f), *self.ffn_in), approximate=self.gelu)
        return r + F.linear(hidden, *self.ffn_out)


class _StateMLPs:
    """Encoder ``_mlp`` s (``Linear, GELU, Linear``) that all read the normalised state: their first
    layers run as one linear layer (stacked rows, so each output is the same dot product), the GELU on the
    stacked hidden vector (element-wise), then each second layer on its own slice."""

    def __init__(self, *mlps: nn.Sequential) -> None:
        self.first = (torch.cat([m[0].weight for m in mlps]), torch.cat([m[0].bias for m in mlps]))
        self.widths = [m[0].out_features for m in mlps]
        self.second = [_linear(m[2]) for m in mlps]
        approx = {m[1].approximate for m in mlps}
        if len(approx) != 1:
            raise ValueError("ActorStep needs one GELU variant in the state MLPs")
        self.approx = approx.pop()

    def __call__(self, x: torch.Tensor) -> list[torch.Tensor]:
        hidden = F.gelu(F.linear(x, *self.first), approximate=self.approx)
        return [F.linear(h, *w) for h, w in zip(hidden.split(self.widths, dim=-1), self.second)]


class ActorStep:
    """``actor.mean(encoder.encode(...))`` for eval-mode modules; see the module docstring."""

    def __init__(self, encoder: ContactSemanticEncoder, actor: ActorCritic) -> None:
        cfg = self.config = encoder.config
        n = encoder.normalizer
        self.state_mean, self.state_std = n.state_mean, n.state_std
        self.history_mean, self.history_std = n.history_mean, n.history_std
        self.state_keep, self.history_keep = encoder.state_keep, encoder.history_keep
        self.tokens = _Tokens(encoder.depth_tokens, encoder.tactile_tokens, n)
        # float32 0-d tensors instead of Python floats: each op with a Python float wraps it in a tensor first
        # (~2 us), and a float32 operand holding the same value gives the same IEEE result
        self._one, self._half, self._film, self._px_per_m, self._neg_gate_px = (
            torch.tensor(v, dtype=torch.float32) for v in (1.0, 0.5, FILM_SCALE, 1000.0, -GATE_SCALE_PX))
        if cfg.use_queries:
            self.queries = encoder.queries.unsqueeze(0)
            self.state_mlps = _StateMLPs(encoder.film, encoder.query_state)  # gamma/beta, g_x
            self.tactile_block, self.depth_block = _Cross(encoder.tactile_block), _Cross(encoder.depth_block)
            self.semantic_norm = _norm(encoder.semantic_norm)
        else:
            self.state_mlps = _StateMLPs(encoder.film)
        self.joint, self.history_proj = _linear(encoder.joint), _linear(encoder.history_proj)
        self.out_norm = _norm(encoder.out_norm)
        trunk = actor.actor  # Linear, Tanh, Linear, Tanh
        self.trunk = (_linear(trunk[0]), _linear(trunk[2]))
        self.mean_head = _linear(actor.mean_head)

    def _encode(self, depth, tactile_left, tactile_right, state, history) -> torch.Tensor:
        cfg = self.config
        state = state_prefix(state, cfg.state_dim)
        if cfg.mask_tactile:
            tactile_left, tactile_right = torch.zeros_like(tactile_left), torch.zeros_like(tactile_right)
            state, history = state * self.state_keep, history * self.history_keep
        x = ((state - self.state_mean) / self.state_std).clamp(-CLIP, CLIP)
        film, *query_state = self.state_mlps(x)
        v, both = self.tokens(torch.stack([depth, tactile_left, tactile_right], dim=1))
        u = both.flatten(1, 2)
        s_l, s_r = both[:, 0].mean(1), both[:, 1].mean(1)
        parts = [v.mean(1), s_l, s_r, u.mean(1), (s_l - s_r).abs()]
        if cfg.use_queries:
            q = self.queries + query_state[0].unsqueeze(1)
            c = self.tactile_block(q, u)
            c_bar = self.depth_block(c, v)
            total = (state[:, :2] * self._px_per_m).clamp(min=0).sum(1)  # S^L + S^R: a sum of two is one add
            alpha = (self._one - torch.exp(total / self._neg_gate_px)).unsqueeze(1)  # -t / g == t / -g
            parts.append(alpha * F.layer_norm(self._half * (c.mean(1) + c_bar.mean(1)), *self.semantic_norm))
        gamma, beta = film.chunk(2, dim=-1)
        hist = ((history - self.history_mean) / self.history_std).clamp(-CLIP, CLIP)
        h = F.linear(hist.flatten(1), *self.history_proj)
        joint = F.linear(torch.cat(parts, dim=-1), *self.joint)
        z = joint * (self._one + self._film * torch.tanh(gamma)) + self._film * beta
        return F.layer_norm(z + h, *self.out_norm)

    def __call__(self, depth, tactile_left, tactile_right, state, history) -> torch.Tensor:
        """The action mean (B, 4) in [-1, 1]; call under ``torch.inference_mode``."""
        z = self._encode(depth, tactile_left, tactile_right, state, history)
        (w1, b1), (w2, b2) = self.trunk
        hidden = torch.tanh(F.linear(torch.tanh(F.linear(z, w1, b1)), w2, b2))
        return torch.tanh(F.linear(hidden, *self.mean_head))
