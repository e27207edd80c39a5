"""Pieces every trainer shares: budgets, progress bars on stderr, LR schedule, batching, Z encoding,
loss-curve plots."""

from __future__ import annotations

import math
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import torch

from ..errors import InvalidInputError
from .dataset import DemoArrays
from .inputs import record_tensors


@dataclass(frozen=True)
class Budget:
    """Epochs per stage and PPO environment steps; ``max_batches`` caps batches per epoch and
    ``batch_size`` overrides every stage's batch size (smoke runs on tiny sets); ``probe_episodes`` is how many
    fixed hard-world training scenes the Stage III warm start and final policy are each probed on."""

    stage1_epochs: int
    stage2_epochs: int
    distill_epochs: int
    ppo_steps: int
    max_batches: int | None = None
    batch_size: int | None = None
    probe_episodes: int = 60


PRESETS = {
    "smoke": Budget(1, 1, 1, 256, max_batches=4, batch_size=64, probe_episodes=8),
    "default": Budget(50, 50, 10, 20_000),  # the paper's budgets (our demonstration set is ~7x smaller)
    "paper": Budget(50, 50, 10, 20_000),  # the paper's Experimental Protocol
}


def get_budget(preset: str) -> Budget:
    if preset not in PRESETS:
        raise InvalidInputError("preset", preset, " | ".join(PRESETS))
    return PRESETS[preset]


def autocast(enabled: bool, device: torch.device):
    return torch.autocast(device.type, dtype=torch.bfloat16) if enabled else nullcontext()


def cosine_lr(step: int, total: int, warmup: int) -> float:
    """LR multiplier: linear warm-up then cosine decay to 0 (stepped per batch, as diffusion_policy)."""
    if step < warmup:
        return (step + 1) / warmup
    progress = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0)))


def batches(idx: np.ndarray, batch_size: int, rng: np.random.Generator | None,
            max_batches: int | None = None) -> Iterator[np.ndarray]:
    """Shuffled (when ``rng``) mini-batches of record indices, each sorted for gather locality."""
    order = rng.permutation(idx) if rng is not None else np.asarray(idx)
    n = math.ceil(len(order) / batch_size)
    for b in range(n if max_batches is None else min(n, max_batches)):
        yield np.sort(order[b * batch_size:(b + 1) * batch_size])


def n_batches(n_records: int, batch_size: int, max_batches: int | None) -> int:
    n = math.ceil(n_records / batch_size)
    return n if max_batches is None else min(n, max_batches)


@torch.no_grad()
def encode_all(encoder, arrays: DemoArrays, batch_size: int = 512, device: torch.device | str = "cpu") -> torch.Tensor:
    """Z for every record (R, z_dim) with the frozen encoder, float32 on ``device``."""
    encoder.eval()
    out = []
    for idx in batches(np.arange(len(arrays)), batch_size, None):
        out.append(encoder.encode(*record_tensors(arrays, idx, device=device)))
    return torch.cat(out)


@contextmanager
def progress(description: str, total: int, enabled: bool = True):
    """A rich progress bar on stderr; yields ``advance(n=1, **fields)`` (fields shown after the bar)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    prog = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    TextColumn("{task.fields[info]}"), console=Console(stderr=True), disable=not enabled)
    with prog:
        task = prog.add_task(description, total=total, info="")

        def advance(n: int = 1, **fields: float) -> None:
            info = " ".join(f"{k} {v:.4g}" for k, v in fields.items())
            prog.update(task, advance=n, info=info)

        yield advance


def save_curves(path: str | Path, curves: dict[str, list[float]], title: str, xlabel: str = "epoch",
                log_y: bool = False) -> Path:
    """Plot each named curve (x = 1..len) into a PNG with the Agg canvas (no global backend change)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name, ys in curves.items():
        if ys:
            ax.plot(np.arange(1, len(ys) + 1), ys, marker="o" if len(ys) < 30 else None, label=name)
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    if log_y and all(y > 0 for ys in curves.values() for y in ys):
        ax.set_yscale("log")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    return path
