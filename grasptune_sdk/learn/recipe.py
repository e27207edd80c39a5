"""The training recipe's stages as library calls: demonstrations, Stage I/II offline, Stage III warm start + PPO.

``grasptune train`` and the heldout/ablation protocols (:mod:`grasptune_sdk.bench.training`) both run these;
the protocols run each stage in a child process (``python -m grasptune_sdk.learn.recipe --stage k ...``), so a
stage's memory and torch threads end with it. Nothing here imports the CLI.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

STAGES = ("1", "2", "3")


@dataclass(frozen=True)
class StageJob:
    """One training stage: ``stage`` "1" | "2" | "3"; ``data`` the demonstration store; ``out`` the job folder;
    ``tactile_shape`` taxels per pad and ``tactile`` the simulated backend Stage III's PPO episodes read."""

    stage: str
    data: Path
    out: Path
    preset: str = "default"
    seed: int = 0
    ablation: str | None = None
    exclude_classes: tuple[str, ...] = ()
    tactile_shape: tuple[int, int] = (200, 350)
    tactile: str = "sim-indentation"
    stage3_recipe: str = "relabel"  # grasptune_sdk.learn.stage3.RECIPES


def collect_demos(data: Path, preset: str, seed: int, workers: int, tactile_shape: tuple[int, int],
                  generators: tuple[str, ...], tactile: str = "sim-indentation", weights: str | None = None):
    """Collect (or finish collecting) the recipe's demonstrations over every class; returns the class reports."""
    from ..bench.categories import available_categories
    from ..collect import RECIPE_PER_CLASS, CollectConfig, collect

    cfg = CollectConfig(classes=tuple(available_categories(None)), per_class=RECIPE_PER_CLASS[preset], seed=seed,
                        tactile_shape=tactile_shape, generators=generators, tactile=tactile, weights=weights)
    return collect(cfg, data, workers=workers)


def run_stage(job: StageJob):
    """Run one stage into ``job.out`` (Stage III leaves the final ``policy.pt``); returns Stage III's
    :class:`~grasptune_sdk.learn.stage3.Stage3Report` when PPO ran, else None."""
    from .train import train_stage

    if job.stage in ("1", "2"):
        train_stage(int(job.stage), job.data, job.out, preset=job.preset, seed=job.seed, ablation=job.ablation,
                    exclude_classes=job.exclude_classes)
        return None
    return _stage3(job)


def _stage3(job: StageJob):
    from ..bench.categories import available_categories
    from .ablations import get_ablation
    from .stage3 import run_stage3
    from .train import train_stage
    from .trainutil import get_budget

    res = train_stage(3, job.data, job.out, preset=job.preset, seed=job.seed, ablation=job.ablation,
                      exclude_classes=job.exclude_classes)
    warm = Path(res.checkpoint)
    budget = get_budget(job.preset)
    ab = get_ablation(job.ablation)
    if not ab.adapt or budget.ppo_steps <= 0:
        shutil.copy(warm, job.out / "policy.pt")
        return None
    classes = tuple(c for c in available_categories(None) if c not in job.exclude_classes)
    # no-pretraining: nothing learnt to stay near, so PPO runs unanchored
    report = run_stage3(warm, job.out, classes, budget.ppo_steps, seed=job.seed, tactile_shape=job.tactile_shape,
                        recipe=job.stage3_recipe, anchored=ab.warm_start != "none",
                        probe_episodes=budget.probe_episodes, tactile=job.tactile)
    shutil.copy(report.ppo.checkpoint, job.out / "policy.pt")
    return report


def probe_line(report) -> str:
    """One line on Stage III's probe: warm start vs final policy on hard-world training scenes."""
    d = report.to_json()
    return (f"Stage III probe (hard world, training scenes): warm start {d['warm_start']['successes']}/"
            f"{d['warm_start']['n']}, final {d['final']['successes']}/{d['final']['n']} "
            f"({d['final_minus_warm']['diff'] * 100:+.1f} points)")


def stage_args(job: StageJob) -> list[str]:
    """The command-line arguments of :func:`main` for ``job`` (what the protocols' child processes get)."""
    args = ["--stage", job.stage, "--data", str(job.data), "--out", str(job.out), "--preset", job.preset,
            "--seed", str(job.seed), "--tactile-res", f"{job.tactile_shape[0]}x{job.tactile_shape[1]}",
            "--tactile", job.tactile, "--stage3-recipe", job.stage3_recipe]
    if job.exclude_classes:
        args += ["--exclude-classes", ",".join(job.exclude_classes)]
    if job.ablation:
        args += ["--ablation", job.ablation]
    return args


def main(argv: list[str] | None = None) -> None:
    """``python -m grasptune_sdk.learn.recipe --stage 1|2|3 --data D --out O ...``: one stage, in this process."""
    p = argparse.ArgumentParser(prog="python -m grasptune_sdk.learn.recipe")
    p.add_argument("--stage", choices=STAGES, required=True)
    p.add_argument("--data", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--preset", default="default")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ablation", default=None)
    p.add_argument("--exclude-classes", default="")
    p.add_argument("--tactile-res", default="200x350")
    p.add_argument("--tactile", default="sim-indentation")
    p.add_argument("--stage3-recipe", default="relabel")
    a = p.parse_args(argv)
    rows, cols = (int(v) for v in a.tactile_res.split("x"))
    a.out.mkdir(parents=True, exist_ok=True)
    report = run_stage(StageJob(a.stage, a.data, a.out, a.preset, a.seed, a.ablation,
                                tuple(c for c in a.exclude_classes.split(",") if c), (rows, cols), a.tactile,
                                a.stage3_recipe))
    if report is not None:
        print(probe_line(report), file=sys.stderr)


if __name__ == "__main__":
    main()
