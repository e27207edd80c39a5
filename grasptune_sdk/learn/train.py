"""Offline trainers: Stage I (encoder + heads), Stage II (diffusion, frozen encoder), Stage III warm start.

``train_stage(stage, data_dir, out_dir, preset)`` writes into ``out_dir``::

    stage1.pt  stage1_loss.png   kind "stage1": encoder + heads
    stage2.pt  stage2_loss.png   kind "diffusion": frozen encoder + EMA denoiser
    stage3_warm.pt stage3_loss.png  kind "actor": frozen encoder + distilled actor-critic (PPO starts here)

Each stage reads the previous one from ``out_dir`` (or ``previous=``). The PPO part of Stage III is
:class:`grasptune_sdk.learn.ppo.PPOTrainer`. Budgets come from :data:`~.trainutil.PRESETS`; progress bars
go to stderr. Optimisers: Stage I AdamW 3e-4; Stage II AdamW 1e-4, betas (0.95, 0.999), wd 1e-6, EMA
(diffusion_policy's low-dim recipe); distillation Adam 3e-4; cosine LR with warm-up, stepped per batch.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from ..errors import CheckpointError, InvalidInputError
from .ablations import Ablation, get_ablation
from .actor import ActorConfig, ActorCritic, distill_loss
from .checkpoint import LoadedCheckpoint, load_checkpoint, save_checkpoint
from .dataset import DemoDataset, load_dataset
from .diffusion import EMA, DiffusionConfig, DiffusionPolicy
from .encoder import ContactSemanticEncoder, EncoderConfig
from .heads import HeadConfig, StageIHeads, stage1_loss
from .inputs import ENCODER_INPUTS, record_tensors
from .normalize import MAP_FIT_RECORDS
from .trainutil import (Budget, autocast, batches, cosine_lr, encode_all, get_budget, n_batches, progress,
                        save_curves)
from .unet import UNetConfig

STAGE1_FIELDS = ENCODER_INPUTS + ("action_chunk", "reg", "ready", "cue")
STAGE1_SEMANTIC_FIELDS = ("use_semantic", "mask_tactile", "beta_c", "beta_p", "action_conditioning")
CHECKPOINT_NAMES = {1: "stage1.pt", 2: "stage2.pt", 3: "stage3_warm.pt"}


@dataclass(frozen=True)
class OptimConfig:
    lr: float
    weight_decay: float
    betas: tuple[float, float]
    batch_size: int
    warmup_steps: int


STAGE1_OPT = OptimConfig(3e-4, 1e-4, (0.9, 0.999), 256, 500)
STAGE2_OPT = OptimConfig(1e-4, 1e-6, (0.95, 0.999), 256, 500)
DISTILL_OPT = OptimConfig(3e-4, 0.0, (0.9, 0.999), 256, 100)


@dataclass
class StageResult:
    """``history`` holds per-epoch ``train`` / ``val`` losses (and components); ``wall_s`` the stage's time."""

    stage: int
    checkpoint: Path
    curves_png: Path | None
    history: dict[str, list[float]]
    wall_s: float
    train_records: int


@dataclass
class _Run:
    data: DemoDataset
    out: Path
    budget: Budget
    ablation: Ablation
    rng: np.random.Generator
    device: torch.device
    show: bool


def _fit(run: _Run, name: str, epochs: int, opt_cfg: OptimConfig, params: list, loss_fn: Callable,
         evaluate: Callable[[], dict[str, float]], after_step: Callable[[], None] | None = None) -> dict:
    """The shared epoch loop: AdamW, per-batch cosine LR, grad-norm clip 1.0, per-epoch validation."""
    opt = torch.optim.AdamW(params, lr=opt_cfg.lr, betas=opt_cfg.betas, weight_decay=opt_cfg.weight_decay)
    bs = run.budget.batch_size or opt_cfg.batch_size
    per_epoch = n_batches(len(run.data.train_idx), bs, run.budget.max_batches)
    total = per_epoch * epochs
    warmup = min(opt_cfg.warmup_steps, max(1, total // 10))
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: cosine_lr(s, total, warmup))
    history: dict[str, list[float]] = {"train": [], "val_initial": [evaluate()["val"]]}
    with progress(name, total, run.show) as advance:
        for _ in range(epochs):
            losses = []
            for idx in batches(run.data.train_idx, bs, run.rng, run.budget.max_batches):
                loss = loss_fn(idx)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, 1.0)
                opt.step()
                sched.step()
                if after_step is not None:
                    after_step()
                losses.append(float(loss.detach()))
                advance(loss=losses[-1])
            history["train"].append(float(np.mean(losses)))
            for k, v in evaluate().items():
                history.setdefault(k, []).append(v)
    return history


def _val_mean(run: _Run, fn: Callable[[np.ndarray], dict[str, float]], batch: int = 512) -> dict[str, float]:
    """Record-weighted mean of ``fn(idx)`` over the validation split (NaN when it is empty)."""
    idx_all = run.data.val_idx
    if len(idx_all) == 0:
        return {"val": float("nan")}
    sums: dict[str, float] = {}
    with torch.no_grad():
        for idx in batches(idx_all, batch, None):
            for k, v in fn(idx).items():
                sums[k] = sums.get(k, 0.0) + v * len(idx)
    return {k: v / len(idx_all) for k, v in sums.items()}


def _stage1(run: _Run, encoder_config: EncoderConfig | None, bf16: bool) -> tuple[dict, dict]:
    ab, arr = run.ablation, run.data.arrays
    enc_cfg = replace(encoder_config or EncoderConfig(), use_queries=ab.use_semantic, mask_tactile=ab.mask_tactile)
    encoder = ContactSemanticEncoder(enc_cfg)
    tr = run.data.train_idx
    # a map subsample: gathering every training map would copy ~1.5 GB for three scalar statistics
    pick = np.sort(run.rng.choice(tr, size=min(len(tr), MAP_FIT_RECORDS), replace=False))
    encoder.normalizer.fit(arr.depth[pick], arr.tactile_left[pick], arr.tactile_right[pick], arr.state[tr],
                           arr.history[tr])
    heads = StageIHeads(HeadConfig(enc_cfg.d_model, enc_cfg.z_dim, run.data.horizon,
                                   action_conditioning=ab.action_conditioning, use_semantic=ab.use_semantic))
    encoder.to(run.device), heads.to(run.device)

    def losses(idx: np.ndarray, mixed: bool):
        d, tl, tr_, s, h, chunk, reg, ready, cue = record_tensors(arr, idx, STAGE1_FIELDS, run.device)
        with autocast(mixed, run.device):
            z, c = encoder(d, tl, tr_, s, h)
            pred = heads(z, c, chunk)
        return stage1_loss(pred.float(), chunk, reg, ready, cue, ab.beta_c, ab.beta_p)

    def evaluate() -> dict[str, float]:
        encoder.eval(), heads.eval()
        names = (("val", "total"), ("val_act", "act"), ("val_sem", "sem"), ("val_priv", "priv"))
        out = _val_mean(run, lambda idx: {k: float(getattr(losses(idx, False), n)) for k, n in names})
        encoder.train(), heads.train()
        return out

    params = list(encoder.parameters()) + list(heads.parameters())
    hist = _fit(run, "Stage I", run.budget.stage1_epochs, STAGE1_OPT, params, lambda idx: losses(idx, bf16).total,
                evaluate)
    return {"encoder": encoder.cpu(), "heads": heads.cpu()}, hist


def _stage2(run: _Run, prev: LoadedCheckpoint) -> tuple[dict, dict]:
    encoder = prev.modules["encoder"].to(run.device).requires_grad_(False)
    arr = run.data.arrays
    z_all = encode_all(encoder, arr, device=run.device)
    chunks = torch.from_numpy(arr.action_chunk).to(run.device)
    unet = UNetConfig(horizon=run.data.horizon, cond_dim=encoder.config.z_dim)
    policy = DiffusionPolicy(DiffusionConfig(unet=unet)).to(run.device)
    ema = EMA(policy)
    gen = torch.Generator(device=run.device)

    def evaluate() -> dict[str, float]:
        gen.manual_seed(1234)  # the same noise every epoch: comparable validation curves
        out = _val_mean(run, lambda idx: {"val": float(ema.averaged.loss(z_all[idx], chunks[idx], gen))})
        if len(run.data.val_idx):
            idx = run.data.val_idx[:1024]
            sample = ema.averaged.sample(z_all[idx], generator=gen)
            out["val_ddim_action_mse"] = float(((sample - chunks[idx]) ** 2).mean())
        return out

    hist = _fit(run, "Stage II", run.budget.stage2_epochs, STAGE2_OPT, list(policy.parameters()),
                lambda idx: policy.loss(z_all[idx], chunks[idx]), evaluate, after_step=lambda: ema.update(policy))
    return {"encoder": encoder.cpu().requires_grad_(True), "diffusion": ema.averaged.cpu().requires_grad_(True)}, hist


def _teacher_chunks(run: _Run, prev: LoadedCheckpoint, z_all: torch.Tensor) -> torch.Tensor:
    """DDIM samples of the Stage II model for every record (diffusion warm start), else the demonstrations."""
    if run.ablation.warm_start != "diffusion":
        return torch.from_numpy(run.data.arrays.action_chunk).to(run.device)
    diffusion = prev.modules["diffusion"].to(run.device)
    gen = torch.Generator(device=run.device).manual_seed(int(run.rng.integers(1 << 31)))
    out = []
    with progress("teacher labels", math.ceil(len(z_all) / 1024), run.show) as advance:
        for idx in batches(np.arange(len(z_all)), 1024, None):
            out.append(diffusion.sample(z_all[idx], generator=gen))
            advance()
    return torch.cat(out)


def _stage3(run: _Run, prev: LoadedCheckpoint) -> tuple[dict, dict]:
    encoder = prev.modules["encoder"].to(run.device).requires_grad_(False)
    actor = ActorCritic(ActorConfig(z_dim=encoder.config.z_dim, horizon=run.data.horizon)).to(run.device)
    if run.ablation.warm_start == "none":  # no-pretraining: PPO starts from the fresh initialisation
        return {"encoder": encoder.cpu().requires_grad_(True), "actor": actor.cpu()}, {}
    z_all = encode_all(encoder, run.data.arrays, device=run.device)
    teacher = _teacher_chunks(run, prev, z_all)
    # single-step BC (bc-ppo) supervises only the mean on the demonstrated a_t
    lc, ls = (0.5, 0.1) if run.ablation.warm_start == "diffusion" else (0.0, 0.0)
    params = list(actor.actor.parameters()) + list(actor.mean_head.parameters()) + list(actor.chunk_head.parameters())

    def evaluate() -> dict[str, float]:
        return _val_mean(run, lambda idx: {"val": float(distill_loss(actor, z_all[idx], teacher[idx], lc, ls))})

    hist = _fit(run, "Stage III warm start", run.budget.distill_epochs, DISTILL_OPT, params,
                lambda idx: distill_loss(actor, z_all[idx], teacher[idx], lc, ls), evaluate)
    return {"encoder": encoder.cpu().requires_grad_(True), "actor": actor.cpu()}, hist


def _previous(stage: int, run: _Run, previous: str | os.PathLike[str] | None) -> LoadedCheckpoint:
    ab = run.ablation
    if stage == 2:
        name, kinds = CHECKPOINT_NAMES[1], ("stage1",)
    elif ab.warm_start == "diffusion":
        name, kinds = CHECKPOINT_NAMES[2], ("diffusion",)
    else:
        name, kinds = CHECKPOINT_NAMES[1], ("stage1", "diffusion")
    ckpt = load_checkpoint(Path(previous) if previous else run.out / name, kinds)
    theirs = ckpt.meta.get("ablation", {})
    if any(theirs.get(k) != getattr(ab, k) for k in STAGE1_SEMANTIC_FIELDS):
        raise CheckpointError(f"{ckpt.path} was trained as ablation {theirs.get('name')!r}, whose Stage I differs "
                              f"from {ab.name!r}")
    return ckpt


def train_stage(stage: int, data_dir: str | os.PathLike[str] | DemoDataset, out_dir: str | os.PathLike[str],
                preset: str = "default", seed: int = 0, ablation: str | Ablation | None = None,
                exclude_classes: tuple[str, ...] | list[str] = (), *, previous: str | os.PathLike[str] | None = None,
                encoder_config: EncoderConfig | None = None, budget: Budget | None = None, bf16: bool = False,
                num_threads: int | None = None, device: str = "cpu", show_progress: bool = True) -> StageResult:
    """Train one offline stage (1, 2, or 3 = the Stage III warm start) and write its checkpoint.

    ``data_dir`` is a store folder (or an already loaded :class:`DemoDataset`); ``exclude_classes`` are left
    out of every stage (held-out-category transfer). ``bf16`` turns on Stage I bf16 autocast: off by default
    because at one thread it measured slower here (967 vs 1615 samples/s, docs/model_card.md); the spec
    measured it 1.5x faster at two threads. ``budget`` overrides the preset's. ``num_threads`` sets torch's
    intra-op threads. For the no-adaptation ablation stage 3 has nothing to train and returns the Stage II
    checkpoint, which is then the final policy.
    """
    if stage not in (1, 2, 3):
        raise InvalidInputError("stage", stage, "1, 2 or 3 (3 = the Stage III warm start; PPO is ppo.PPOTrainer)")
    ab = get_ablation(ablation)
    budget = budget or get_budget(preset)
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    torch.manual_seed(seed)
    t0 = time.perf_counter()
    if isinstance(data_dir, DemoDataset):
        data = data_dir
    else:
        data = load_dataset(data_dir, exclude_classes=exclude_classes)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dev = torch.device(device)
    meta = {"stage": stage, "preset": preset, "seed": seed, "ablation": ab.to_dict(), "budget": asdict(budget),
            "exclude_classes": list(exclude_classes), "collection": data.manifest.get("collection", {}),
            "train_records": int(len(data.train_idx)), "val_records": int(len(data.val_idx))}
    run = _Run(data, out, budget, ab, np.random.default_rng(seed), dev, show_progress)
    if stage == 3 and not ab.adapt:
        ckpt = load_checkpoint(Path(previous) if previous else out / CHECKPOINT_NAMES[2], ("diffusion",))
        return StageResult(3, ckpt.path, None, {}, time.perf_counter() - t0, len(data.train_idx))
    if stage == 1:
        modules, hist = _stage1(run, encoder_config, bf16)
        kind = "stage1"
    elif stage == 2:
        modules, hist = _stage2(run, _previous(2, run, previous))
        kind = "diffusion"
    else:
        modules, hist = _stage3(run, _previous(3, run, previous))
        kind = "actor"
    wall = time.perf_counter() - t0
    meta.update(history=hist, wall_s=wall)
    path = save_checkpoint(out / CHECKPOINT_NAMES[stage], kind, modules, meta)
    png = save_curves(out / f"stage{stage}_loss.png", {k: v for k, v in hist.items() if k in ("train", "val")},
                      f"Stage {stage} ({ab.name}, {preset})", log_y=True) if hist else None
    (out / f"stage{stage}_history.json").write_text(json.dumps({"history": hist, "wall_s": wall}, indent=1))
    return StageResult(stage, path, png, hist, wall, len(data.train_idx))
