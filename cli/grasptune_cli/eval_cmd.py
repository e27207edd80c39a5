"""``grasptune eval``: the paired, seeded, resumable simulated benchmark."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from grasptune_sdk.errors import InvalidInputError

from .output import emit_json, fail, json_stdout, user_errors

SECONDS_PER_EPISODE_EST = 1.6  # measured order of magnitude at 200 x 350 on this class of machine


def _floats(field: str, text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InvalidInputError(field, text, "comma-separated numbers, e.g. 0,0.2,0.4") from None


def _classes(text: str, objects_dir: Optional[str]) -> tuple[str, ...]:
    from grasptune_sdk.bench.categories import available_categories

    available = available_categories(objects_dir)
    if text == "all":
        return tuple(available)
    wanted = tuple(c.strip() for c in text.split(",") if c.strip())
    unknown = [c for c in wanted if c not in available]
    if unknown or not wanted:
        raise InvalidInputError("classes", ",".join(unknown) or text, f"'all' or names from: {', '.join(available)}")
    return wanted


def _shape(text: str) -> tuple[int, int]:
    try:
        rows, cols = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InvalidInputError("tactile-res", text, "200x350 or 100x175") from None
    return rows, cols


def eval_command(
    generator: str = typer.Option("oracle", help="Proposal source (see `grasptune plugins`)."),
    controllers: str = typer.Option("raw,scripted", help="Comma-separated policies, all run on the same proposals."),
    classes: str = typer.Option("all", help="'all' or comma-separated categories, e.g. apple,banana."),
    occlusion: str = typer.Option("0", help="Nominal occlusion levels, e.g. 0,0.2,0.4."),
    trials: int = typer.Option(5, help="Trials per (class, occlusion) cell and per controller."),
    seed: int = typer.Option(0, help="Base seed; episode seeds derive from it."),
    noise_mm: float = typer.Option(0.0, "--noise-mm", help="Oracle lateral offset magnitude (mm)."),
    noise_deg: float = typer.Option(0.0, "--noise-deg", help="Oracle yaw error magnitude (deg)."),
    workers: int = typer.Option(1, help="Local worker processes (one MuJoCo world each)."),
    out: Optional[Path] = typer.Option(None, help="Results directory (may hold unrelated files)."),
    resume: Optional[Path] = typer.Option(None, help="Continue the interrupted run stored in this directory."),
    tactile_res: str = typer.Option("200x350", help="Simulated tactile resolution: 200x350 or 100x175."),
    objects: Optional[Path] = typer.Option(None, help="Folder of <category>.obj/.stl meshes replacing the catalogue."),
    grip_force: float = typer.Option(10.0, help="Grip force limit (N)."),
    weights: Optional[str] = typer.Option(None, help="Generator weights (file or models folder)."),
    checkpoint: Optional[str] = typer.Option(None, help="Policy checkpoint for the 'grasptune' controller."),
    json_out: bool = typer.Option(False, "--json", help="Print summary.json to stdout and nothing else."),
) -> None:
    """Evaluate controllers on simulated trials; writes DIR/results.jsonl and DIR/summary.json."""
    from grasptune_sdk.bench import evaluate
    from grasptune_sdk.bench.plan import EvalConfig, plan
    from grasptune_sdk.bench.results import ResultsStore
    from grasptune_sdk.bench.summary import format_table, summarize

    with user_errors(), json_stdout(json_out):
        if resume is not None:
            store = ResultsStore(resume)
            config = EvalConfig.from_json(store.load_config())
            store.open_run(config.to_json(), resume=True)
        else:
            if out is None:
                fail("--out DIR is required (or --resume DIR)")
            objects_dir = str(objects.resolve()) if objects else None
            if workers < 1 or workers > 64:
                raise InvalidInputError("workers", workers, "[1, 64]")
            config = EvalConfig(
                generator=generator, controllers=tuple(c.strip() for c in controllers.split(",") if c.strip()),
                classes=_classes(classes, objects_dir), occlusions=_floats("occlusion", occlusion), trials=trials,
                seed=seed, noise_mm=noise_mm, noise_deg=noise_deg, tactile_shape=_shape(tactile_res),
                grip_force_n=grip_force, objects_dir=objects_dir, weights=weights, checkpoint=checkpoint,
            )
            _check_components(config)
            store = ResultsStore(out)
            store.open_run(config.to_json(), resume=False)
        todo = evaluate.pending(config, store)
        n_eps = sum(len(m) for _, m in todo)
        total = len(plan(config))
        eta_min = n_eps * SECONDS_PER_EPISODE_EST / max(workers, 1) / 60
        typer.echo(f"{total} trials x {len(config.controllers)} controllers; {len(todo)} trials to run "
                   f"(~{eta_min:.1f} min estimated with {workers} worker(s))", err=True)
        _run_with_progress(evaluate, config, store, workers, len(todo))
        rows = list(store.rows())
        summary = summarize(rows, list(config.controllers))
        (store.dir / "summary.json").write_text(json.dumps(summary, indent=2))
        _write_report(store.dir, summary, config)
    if json_out:
        emit_json(summary)
    else:
        typer.echo(format_table(summary))
        typer.echo(f"results: {store.results_path}\nsummary: {store.dir / 'summary.json'}")


def _check_components(config) -> None:
    from grasptune_sdk.plugins import build_registry

    reg = build_registry()
    reg.get("proposal", config.generator)
    for c in config.controllers:
        reg.get("policy", c)


def _run_with_progress(evaluate, config, store, workers: int, n_trials: int) -> None:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(stderr=True)
    with Progress(TextColumn("[progress.description]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=console, transient=False) as bar:
        task = bar.add_task("trials", total=n_trials)
        held = {"n": 0, "ok": 0}

        def on_rows(rows):
            for r in rows:
                held["n"] += 1
                held["ok"] += int(bool(r.get("stable_hold")))
            bar.update(task, advance=1, description=f"trials (held {held['ok']}/{held['n']} episodes)")

        evaluate.run(config, store, workers=workers, on_rows=on_rows)


def _write_report(out_dir: Path, summary: dict, config) -> None:
    try:
        from grasptune_sdk.bench.report import write_report
    except ImportError:
        return
    write_report(out_dir, summary, config)
