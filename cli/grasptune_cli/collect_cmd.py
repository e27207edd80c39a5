"""``grasptune collect``: scripted demonstrations into a resumable on-disk store."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Optional

import typer

from grasptune_sdk.errors import InvalidInputError

from . import options as opt
from .output import emit_json, json_stdout, user_errors


def collect(
    out: Path = typer.Option(..., help="Store folder (created; re-run the same command to resume)."),
    classes: str = typer.Option("all", help="'all' or comma-separated categories."),
    per_class: int = typer.Option(20, help="Kept trajectories per class (paper: 20)."),
    seed: int = typer.Option(0, help="Base seed."),
    noise_mm_max: float = typer.Option(20.0, help="Largest oracle lateral offset (mm), drawn uniformly."),
    noise_deg_max: float = typer.Option(10.0, help="Largest oracle yaw error (deg), drawn uniformly."),
    generators: str = typer.Option("oracle", help="Proposal sources, used in turn per attempt, e.g. oracle,vgn "
                                   "(a generator that admits nothing for a scene falls back to the oracle)."),
    workers: int = typer.Option(1, help="Worker processes (whole classes each)."),
    tactile_res: str = typer.Option("200x350", help="200x350 or 100x175."),
    tactile: str = typer.Option("sim-indentation", help="Simulated tactile backend (sim-indentation, sim-noisy, ...)."),
    weights: Optional[str] = typer.Option(None, help="Generator weights (file or models folder) for the generators "
                                          "that take them (vgn, contact-graspnet)."),
    objects: Optional[Path] = typer.Option(None, help="Mesh folder replacing the catalogue."),
    format: str = typer.Option("store", "--format", help="store (the training store) | lerobot (also write "
                               "OUT/lerobot, a LeRobot dataset; needs the 'lerobot' extra)."),
    json_out: bool = typer.Option(False, "--json", help="Print the per-class report as JSON only."),
) -> None:
    """Collect scripted demonstrations that reach stable post-close contact, balanced over classes."""
    from grasptune_sdk.collect import CollectConfig, collect as run_collect, count_kept

    with user_errors(), json_stdout(json_out):
        if workers < 1:
            raise InvalidInputError("workers", workers, ">= 1")
        if format not in ("store", "lerobot"):
            raise InvalidInputError("format", format, "store | lerobot")
        if format == "lerobot":
            from grasptune_sdk.learn.lerobot_export import require_lerobot

            require_lerobot()  # fail before collecting, not after
        objects_dir = str(objects.resolve()) if objects else None
        cfg = CollectConfig(classes=opt.classes(classes, objects_dir), per_class=per_class, seed=seed,
                            noise_mm_max=noise_mm_max, noise_deg_max=noise_deg_max,
                            tactile_shape=opt.tactile_shape(tactile_res), objects_dir=objects_dir,
                            generators=opt.generator_names(generators), tactile=opt.sim_tactile(tactile),
                            weights=weights)
        check_weights(cfg)
        result: dict = {}

        def work() -> None:
            try:
                result["reports"] = run_collect(cfg, out, workers=workers)
            except BaseException as exc:  # surfaced in the main thread
                result["error"] = exc

        thread = threading.Thread(target=work, daemon=True)
        t0 = time.time()
        thread.start()
        _progress(thread, out, len(cfg.classes) * per_class, count_kept)
        if "error" in result:
            raise result["error"]
        reports = result["reports"]
        doc = {"out": str(out), "wall_s": time.time() - t0,
               "classes": [r.__dict__ for r in reports],
               "trajectories": sum(r.kept for r in reports), "records": sum(r.records for r in reports)}
        if format == "lerobot":
            from .export_cmd import run_export

            doc["lerobot"] = run_export(Path(out), Path(out) / "lerobot", "grasptune/demonstrations")
        (Path(out) / "collect_report.json").write_text(json.dumps(doc, indent=2))
    if json_out:
        emit_json(doc)
    else:
        typer.echo(f"kept {doc['trajectories']} trajectories, {doc['records']} records in {doc['wall_s']:.0f} s -> {out}")
        if "lerobot" in doc:
            typer.echo(f"LeRobot dataset: {doc['lerobot']['frames']} frames -> {doc['lerobot']['root']}")


def check_weights(cfg) -> None:
    """Build each generator once with the weights, so ``--weights BAD_PATH`` fails before collecting."""
    from grasptune_sdk.component_options import field_names
    from grasptune_sdk.plugins import build_registry

    if cfg.weights is None:
        return
    registry = build_registry()
    takers = [g for g in cfg.generators if "weights" in field_names(registry.options("proposal", g))]
    if not takers:
        raise InvalidInputError("weights", cfg.weights, f"a generator that takes weights; none of "
                                f"{', '.join(cfg.generators)} does")
    for g in takers:
        registry.make("proposal", g, {"weights": cfg.weights})


def _progress(thread: threading.Thread, out: Path, total: int, count_kept) -> None:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("trajectories"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=Console(stderr=True)) as bar:
        task = bar.add_task("collect", total=total)
        while thread.is_alive():
            bar.update(task, completed=count_kept(out))
            thread.join(0.5)
        bar.update(task, completed=count_kept(out))
