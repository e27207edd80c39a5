"""``grasptune train``: the three stages (and, for ``--stage all``, the demonstrations) from one command."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Optional

import typer

from grasptune_sdk.collect import RECIPE_GENERATORS
from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.learn.recipe import StageJob, collect_demos, probe_line, run_stage

from . import options as opt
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
    tactile: str = typer.Option("sim-indentation", help="Simulated tactile backend for collection and PPO."),
    weights: Optional[str] = typer.Option(None, help="Generator weights for the demonstrations' generators."),
    install: bool = typer.Option(False, help="Copy the final policy to the package's shipped default."),
    stage3_recipe: str = typer.Option("relabel", help="Stage III PPO recipe: relabel (annealed anchor, value "
                                      "warm-up, DAgger relabelling by the scripted teacher), annealed (the same "
                                      "without relabelling), privileged (relabel with a critic that also reads sim "
                                      "truth), truth-relabel (relabel with labels from the teacher that knows where "
                                      "the object is), truth-dagger (those labels at a fixed weight, no anchor) "
                                      "or anchored (v4's fixed anchor)."),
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
        generators = opt.generator_names(demo_generators, "demo-generators")
        shape, backend = opt.tactile_shape(tactile_res), opt.sim_tactile(tactile)
        out.mkdir(parents=True, exist_ok=True)
        timings: dict[str, float] = {}
        for s in stages:
            t0 = time.time()
            if s == "collect":
                reports = collect_demos(data, preset, seed, workers, shape, generators, backend, weights)
                typer.echo(f"demonstrations: {sum(r.kept for r in reports)} trajectories, "
                           f"{sum(r.records for r in reports)} records", err=True)
            else:
                report3 = run_stage(StageJob(s, data, out, preset, seed, ablation, excluded, shape, backend,
                                             stage3_recipe))
                if report3 is not None:
                    typer.echo(probe_line(report3), err=True)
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
