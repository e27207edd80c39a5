"""The evaluation plan: which trials a run consists of, their episode seeds, and which policy each
controller label runs in each trial.

A trial is one (replicate seed, fold, generator, category, occlusion, index) entry; every controller of the
run executes the same admitted proposal on the same episode seed. Seeds derive from the base seed and the
cell through a hash of the category *name*, so adding or reordering classes, folds or generators never
changes another trial's seed (and every generator sees the same scenes).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import LEARNED_POLICY, EvalConfig, TrainSpec

# The paper's four category-disjoint held-out folds (Held-out-category Transfer), in catalogue names.
HELDOUT_FOLDS: dict[str, tuple[str, ...]] = {
    "A": ("lemon", "plum", "peach", "softball", "rubiks_cube"),
    "B": ("foam_brick", "pear", "golf_ball", "apple", "tomato_soup_can"),
    "C": ("racquetball", "baseball", "mustard_bottle", "screwdriver", "strawberry"),
    "D": ("orange", "tennis_ball", "potted_meat_can", "cracker_box", "banana"),
}
VARIANT_SEP = ":"  # "grasptune:no-tactile" = the learned policy trained as ablation variant no-tactile


@dataclass(frozen=True)
class Trial:
    """One proposal-and-seed entry, executed by every controller. ``run_seed`` is the replicate's base seed."""

    generator: str
    category: str
    occlusion: float
    index: int
    seed: int
    run_seed: int = 0
    fold: str = ""

    @property
    def key(self) -> tuple:
        return (self.fold, self.run_seed, self.generator, self.category, self.occlusion, self.seed)


@dataclass(frozen=True)
class Binding:
    """What a controller label runs: a registered policy, with a checkpoint for learned ones."""

    label: str
    policy: str
    checkpoint: str | None


def episode_seed(base_seed: int, category: str, occlusion: float, index: int) -> int:
    """A 31-bit seed that depends only on the run seed and this cell entry."""
    ss = np.random.SeedSequence([base_seed, zlib.crc32(category.encode()), int(round(occlusion * 1000)), index])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)


TRAINING_BIT = 1 << 31  # evaluation seeds are 31-bit: training seeds have bit 31 set, so the two never meet


def training_seed(base_seed: int, category: str, index: int, stream: int = 0) -> int:
    """A scene seed for training (stream 0: demonstrations, 1: PPO episodes), disjoint by construction from
    every :func:`episode_seed` an evaluation uses, whatever its base seed: training scenes are never test scenes."""
    ss = np.random.SeedSequence([base_seed, zlib.crc32(category.encode()), 1000 + stream, index])
    return TRAINING_BIT | int(ss.generate_state(1)[0] & 0x7FFFFFFF)


def row_key(row: dict, default_seed: int) -> tuple:
    """The trial key of a results row (rows of older runs carry no ``fold`` / ``run_seed``)."""
    return (row.get("fold", ""), row.get("run_seed", default_seed), row["generator"], row["category"],
            row["occlusion"], row["seed"])


def plan(config: EvalConfig) -> list[Trial]:
    """All trials of a run, in the order they run: seed-major, then fold, class, occlusion, index and generator.

    A scene (class, occlusion, index) has the same seed for every generator, so with the generators innermost a
    worker runs a scene's trials back to back and a class's scenes one after another: they share its compiled
    model (a compile and its renderer cost ~0.3 s), the settled object and the placed occluder instead of
    rebuilding them once per generator. Outcomes do not depend on the order.
    """
    folds = config.folds or {"": config.classes}
    return [
        Trial(gen, cat, occ, i, episode_seed(s, cat, occ, i), s, fold)
        for s in config.seeds
        for fold, members in folds.items()
        for cat in members
        for occ in config.occlusions
        for i in range(config.trials)
        for gen in config.generators
    ]


def split_label(label: str) -> tuple[str, str | None]:
    """``"grasptune:no-tactile"`` -> ``("grasptune", "no-tactile")``; ``"raw"`` -> ``("raw", None)``."""
    policy, _, variant = label.partition(VARIANT_SEP)
    return policy, (variant or None)


def train_dir(run_dir: Path, job_name: str, seed: int) -> Path:
    """Where a training job of this run writes its checkpoints (``policy.pt`` is the final one)."""
    return Path(run_dir) / "train" / job_name / f"seed_{seed}"


def job_name(fold: str, variant: str | None) -> str:
    """Training-job folder: ``fold_A`` (heldout) or the variant name (ablation)."""
    return f"fold_{fold}" if fold else (variant or "full")


def bind(config: EvalConfig, run_dir: Path, fold: str, run_seed: int) -> dict[str, Binding]:
    """Every controller label's policy and checkpoint for one (fold, replicate) of the run.

    Main protocol: learned labels use ``--checkpoint`` (``{seed}`` in it is replaced by the base seed).
    Heldout / ablation: learned labels use the policy this run trained for that fold / variant and seed.
    """
    out = {}
    for label in config.controllers:
        policy, variant = split_label(label)
        ckpt = None
        if policy == LEARNED_POLICY:
            if config.protocol == "main":
                ckpt = config.checkpoint.format(seed=run_seed) if config.checkpoint else None
            else:
                ckpt = str(train_dir(run_dir, job_name(fold, variant), run_seed) / "policy.pt")
        out[label] = Binding(label, policy, ckpt)
    return out


def ablation_labels(train: TrainSpec) -> tuple[str, ...]:
    return tuple(f"{LEARNED_POLICY}{VARIANT_SEP}{v}" for v in train.variants)
