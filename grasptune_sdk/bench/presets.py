"""Evaluation sizes from a smoke test to the paper's, and the wall-time estimate printed before a run.

=========  ==============================================  ===========================================
preset     main / ablation (per generator)                 heldout (per fold)
=========  ==============================================  ===========================================
smoke      2 classes x {0 %} x 1 trial                     1 class x {0 %} x 1 trial
reduced    20 classes x {0, 20, 40 %} x 5 = 300 trials     5 classes x {0, 20, 40 %} x 5 = 75 trials
           (ablation: x 2 = 120-trial proposal bank)
paper      20 x 3 x 100 = 6,000 trials per controller      5 x 3 x 20 = 300 trials per method
           (ablation: x 20 = the paper's 1,200-trial bank)
=========  ==============================================  ===========================================

Explicit ``--classes`` / ``--occlusion`` / ``--trials`` override the preset. Each preset also picks the
``grasptune train`` budget of the heldout / ablation protocols (smoke -> smoke, reduced -> default,
paper -> paper).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InvalidInputError
from .plan import row_key

PAPER_OCCLUSIONS = (0.0, 0.2, 0.4)
SMOKE_CLASSES = ("golf_ball", "lemon")


@dataclass(frozen=True)
class EvalSize:
    """How big a run is: classes (``None`` = all; heldout: per fold, ``None`` = all five), levels, trials."""

    n_classes: int | None
    occlusions: tuple[float, ...]
    trials: int
    train_preset: str


PRESETS: dict[str, dict[str, EvalSize]] = {
    "smoke": {"main": EvalSize(2, (0.0,), 1, "smoke"), "heldout": EvalSize(1, (0.0,), 1, "smoke"),
              "ablation": EvalSize(2, (0.0,), 1, "smoke")},
    "reduced": {"main": EvalSize(None, PAPER_OCCLUSIONS, 5, "default"),
                "heldout": EvalSize(None, PAPER_OCCLUSIONS, 5, "default"),
                "ablation": EvalSize(None, PAPER_OCCLUSIONS, 2, "default")},
    "paper": {"main": EvalSize(None, PAPER_OCCLUSIONS, 100, "paper"),
              "heldout": EvalSize(None, PAPER_OCCLUSIONS, 20, "paper"),
              "ablation": EvalSize(None, PAPER_OCCLUSIONS, 20, "paper")},
}

# Documented constants for the estimate before any trial of the run has finished, measured on the 2-vCPU
# development box at 200x350 (runs of the core issue: mean episode 0.14-0.45 s; proposal step per trial
# oracle ~0.05 s, vgn ~0.3 s, antipodal ~0.8 s); 100x175 episodes are ~30 % cheaper. Other generators: 1 s.
EPISODE_S = {(200, 350): 0.45, (100, 175): 0.3}
LEARNED_EPISODE_EXTRA_S = 0.3  # up to 200 policy calls of ~1.3 ms each
PROPOSAL_S = {"oracle": 0.05, "vgn": 0.3, "antipodal": 0.8}
WORKER_START_S = 5.0
# Training wall time per `grasptune train` job (stages I-III incl. PPO on 400 demonstrations / 11,192 records):
# measured on the same box, smoke 0.7-1 min per job (40 demonstrations), default 456 + 329 + 900 s = 28 min
# (runs/train_default, contended); the first job also collects the demonstrations when the store is empty.
TRAIN_JOB_S = {"smoke": 60.0, "default": 1700.0, "paper": 1700.0}
COLLECT_S = {"smoke": 60.0, "default": 400.0, "paper": 400.0}


def preset_size(preset: str, protocol: str) -> EvalSize:
    if preset not in PRESETS:
        raise InvalidInputError("preset", preset, " | ".join(PRESETS))
    return PRESETS[preset][protocol]


def trial_seconds_constant(generator: str, controllers: list[str], tactile_shape: tuple[int, int]) -> float:
    """The documented-constant estimate of one trial (proposal + every controller's episode)."""
    ep = EPISODE_S.get(tuple(tactile_shape), 0.45)
    per_ctrl = sum(ep + (LEARNED_EPISODE_EXTRA_S if c.startswith("grasptune") else 0.0) for c in controllers)
    return PROPOSAL_S.get(generator, 1.0) + per_ctrl


def measured_trial_seconds(rows: list[dict]) -> dict[str, float]:
    """Mean measured wall time of one trial per generator, from this run's own finished rows."""
    per_trial: dict[tuple, tuple[str, float]] = {}
    for r in rows:
        if r.get("trial_wall_s") is not None:
            key = row_key(r, 0)
            per_trial[key] = (r["generator"], float(r["trial_wall_s"]))
    sums: dict[str, list[float]] = {}
    for gen, s in per_trial.values():
        sums.setdefault(gen, []).append(s)
    return {g: sum(v) / len(v) for g, v in sums.items()}


def estimate_eval_seconds(tasks: list, tactile_shape: tuple[int, int], workers: int,
                          measured: dict[str, float] | None = None) -> tuple[float, str]:
    """Wall-time estimate of ``tasks`` and where its per-trial figure came from ("measured" / "constant")."""
    measured = measured or {}
    total, sources = 0.0, set()
    for trial, controllers, _ in tasks:
        if trial.generator in measured:
            total += measured[trial.generator]
            sources.add("measured on this run's trials")
        else:
            total += trial_seconds_constant(trial.generator, controllers, tactile_shape)
            sources.add("documented constants")
    return total / max(workers, 1) + (WORKER_START_S if tasks else 0.0), " + ".join(sorted(sources))


def format_duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"
