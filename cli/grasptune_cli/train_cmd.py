"""``grasptune train``: the three stages (and, for ``--stage all``, the demonstrations) from one command."""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import replace
from pathlib import Path
from typing import Optional

import typer

from grasptune_sdk.collect import RECIPE_GENERATORS, RECIPE_PER_CLASS
from grasptune_sdk.errors import InvalidInputError

from .output import user_errors



def _parse_stage(stage: str) -> list[str]:
    valid = {"1": ["1"], "2": ["2"], "3": ["3"], "all": ["collect", "1", "2", "3"]}
    if stage not in valid:
        raise InvalidInputError("stage", stage, "1, 2, 3 or all")
    return valid[stage]


def train(
    stage: str = typer.Option("all", help="1, 2, 3 (warm start + PPO) or all (collect if needed, then 1-3)."),
    data: Path = typer.Option(..., help="Demonstration store (collected here by --stage all when empty)."),
    out: Path = typer.Option(..., help="Output folder for checkpoints, loss curves and the training report."),
    exclude_classes: str = typer.Option("", help="Comma-separated classes left out of every stage."),
    ablation: Optional[str] = typer.Option(None, help="An ablation variant (see docs/model_card.md)."),
    seed: int = typer.Option(0, help="Training seed."),
    preset: str = typer.Option("default", help="smoke | default | paper (default = the paper's budgets)."),
    workers: int = typer.Option(2, help="Worker processes for demonstration collection."),
    demo_generators: str = typer.Option(",".join(RECIPE_GENERATORS),
                                        help="Proposal sources for the demonstrations --stage all "
                                        "collects, in turn per attempt (see `grasptune collect --generators`)."),
    tactile_res: str = typer.Option("200x350", help="Simulated tactile resolution for collection and PPO."),
    install: bool = typer.Option(False, help="Copy the final policy to the package's shipped default."),
    stage3_recipe: str = typer.Option("relabel", help="Stage III PPO recipe: relabel (annealed anchor, value "
                                      "warm-up, DAgger relabelling by the scripted teacher), annealed (the same "
                                      "without relabelling) or anchored (v4's fixed anchor)."),
) -> None:
    """Train GraspTune: Stage I encoder, Stage II diffusion, Stage III distillation and PPO in closed loop."""
    from grasptune_sdk.bench.categories import available_categories
    from grasptune_sdk.learn.ablations import ABLATIONS
    from grasptune_sdk.learn.trainutil import PRESETS

    with user_errors():
        stages = _parse_stage(stage)
        if preset not in PRESETS:
            raise InvalidInputError("preset", preset, " | ".join(PRESETS))
        from grasptune_sdk.learn.stage3 import RECIPES

        if stage3_recipe not in RECIPES:
            raise InvalidInputError("stage3-recipe", stage3_recipe, " | ".join(RECIPES))
        if ablation is not None and ablation not in ABLATIONS:
            raise InvalidInputError("ablation", ablation, ", ".join(ABLATIONS))
        excluded = tuple(c.strip() for c in exclude_classes.split(",") if c.strip())
        cats = available_categories(None)
        unknown = [c for c in excluded if c not in cats]
        if unknown:
            raise InvalidInputError("exclude-classes", ",".join(unknown), "categories from: " + ", ".join(cats))
        from .collect_cmd import _generator_names

        generators = _generator_names(demo_generators)
        out.mkdir(parents=True, exist_ok=True)
        timings: dict[str, float] = {}
        for s in stages:
            t0 = time.time()
            if s == "collect":
                _collect(data, preset, seed, workers, tactile_res, generators)
            elif s in ("1", "2"):
                _offline(int(s), data, out, preset, seed, ablation, excluded)
            else:
                _stage3(data, out, preset, seed, ablation, excluded, tactile_res, stage3_recipe)
            timings[s] = time.time() - t0
            typer.echo(f"stage {s}: {timings[s]:.0f} s", err=True)
        report = {"stages": stages, "wall_s": timings, "preset": preset, "seed": seed, "ablation": ablation,
                  "stage3_recipe": stage3_recipe,
                  "demo_generators": list(generators),
                  "exclude_classes": list(excluded), "data": str(data)}
        (out / "train_report.json").write_text(json.dumps(report, indent=2))
        final = out / "policy.pt"
        if install and final.exists():
            from grasptune_sdk.learn.policy import DEFAULT_CHECKPOINT

            Path(DEFAULT_CHECKPOINT).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(final, DEFAULT_CHECKPOINT)
            typer.echo(f"installed {final} as the shipped default {DEFAULT_CHECKPOINT}", err=True)
    typer.echo(f"done: {out} ({', '.join(f'{k} {v:.0f}s' for k, v in timings.items())})")


def _collect(data: Path, preset: str, seed: int, workers: int, tactile_res: str,
             generators: tuple[str, ...] = ("oracle",)) -> None:
    from grasptune_sdk.bench.categories import available_categories
    from grasptune_sdk.collect import CollectConfig, collect

    from .eval_cmd import _shape

    cfg = CollectConfig(classes=tuple(available_categories(None)), per_class=RECIPE_PER_CLASS[preset], seed=seed,
                        tactile_shape=_shape(tactile_res), generators=generators)
    reports = collect(cfg, data, workers=workers)
    typer.echo(f"demonstrations: {sum(r.kept for r in reports)} trajectories, "
               f"{sum(r.records for r in reports)} records", err=True)


def _offline(stage: int, data: Path, out: Path, preset: str, seed: int, ablation, excluded) -> None:
    from grasptune_sdk.learn.train import train_stage

    train_stage(stage, data, out, preset=preset, seed=seed, ablation=ablation, exclude_classes=excluded)


def _stage3(data: Path, out: Path, preset: str, seed: int, ablation, excluded, tactile_res: str,
            recipe: str = "relabel") -> None:
    from grasptune_sdk.bench.categories import available_categories
    from grasptune_sdk.learn.ablations import get_ablation
    from grasptune_sdk.learn.stage3 import run_stage3
    from grasptune_sdk.learn.train import train_stage
    from grasptune_sdk.learn.trainutil import get_budget

    from .eval_cmd import _shape

    res = train_stage(3, data, out, preset=preset, seed=seed, ablation=ablation, exclude_classes=excluded)
    warm = Path(res.checkpoint)
    budget = get_budget(preset)
    ab = get_ablation(ablation)
    if not ab.adapt or budget.ppo_steps <= 0:
        shutil.copy(warm, out / "policy.pt")
        return
    classes = tuple(c for c in available_categories(None) if c not in excluded)
    # no-pretraining: nothing learnt to stay near, so PPO runs unanchored
    report = run_stage3(warm, out, classes, budget.ppo_steps, seed=seed, tactile_shape=_shape(tactile_res),
                        recipe=recipe, anchored=ab.warm_start != "none",
                        probe_episodes=8 if preset == "smoke" else 60)
    d = report.to_json()
    typer.echo(f"Stage III probe (hard world, training scenes): warm start {d['warm_start']['successes']}/"
               f"{d['warm_start']['n']}, final {d['final']['successes']}/{d['final']['n']} "
               f"({d['final_minus_warm']['diff'] * 100:+.1f} points)", err=True)
    shutil.copy(report.ppo.checkpoint, out / "policy.pt")
