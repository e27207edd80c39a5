"""``grasptune eval``: the paired, seeded, resumable simulated benchmark (main, heldout and ablation protocols)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer

from grasptune_sdk.errors import InvalidInputError

from . import options as opt
from .output import emit_json, fail, json_stdout, user_errors

MAX_LOCAL_WORKERS = 64


def eval_command(
    protocol: str = typer.Option("main", help="main | heldout (four category-disjoint folds) | ablation."),
    generator: Optional[str] = typer.Option(None, help="Proposal source(s), comma-separated, e.g. vgn,antipodal,oracle "
                                            "(default: oracle for main, vgn for heldout/ablation)."),
    controllers: Optional[str] = typer.Option(None, help="Comma-separated policies, all run on the same proposals "
                                              "(default: raw,scripted | raw,grasptune | raw + every grasptune:<variant>)."),
    classes: Optional[str] = typer.Option(None, help="'all' or comma-separated categories (default: the preset's)."),
    occlusion: Optional[str] = typer.Option(None, help="Nominal occlusion levels, e.g. 0,0.2,0.4 (default: preset / 0)."),
    trials: Optional[int] = typer.Option(None, help="Trials per (class, occlusion) cell and controller (default: preset / 5)."),
    seed: int = typer.Option(0, help="Base seed; episode seeds derive from it."),
    seeds: Optional[str] = typer.Option(None, help="Several base seeds, e.g. 0,1,2: replicates (training too), "
                                        "reported as mean +- std. Overrides --seed."),
    preset: Optional[str] = typer.Option(None, help="smoke | reduced | paper (paper: 6,000 trials per controller per generator)."),
    folds: Optional[str] = typer.Option(None, help="Held-out folds to run (heldout; default A,B,C,D)."),
    ablations: Optional[str] = typer.Option(None, help="Ablation variants to train and compare (ablation; default all)."),
    train_preset: Optional[str] = typer.Option(None, help="`grasptune train --preset` for heldout/ablation "
                                               "(default: smoke for --preset smoke, else default / paper)."),
    data: Optional[Path] = typer.Option(None, help="Shared demonstration store for heldout/ablation (default DIR/demos)."),
    noise_mm: float = typer.Option(0.0, "--noise-mm", help="Oracle lateral offset magnitude (mm)."),
    noise_deg: float = typer.Option(0.0, "--noise-deg", help="Oracle yaw error magnitude (deg)."),
    workers: Optional[int] = typer.Option(None, help="Local worker processes, one MuJoCo world each (default 1; 0 = in "
                                          "this process). With --ray: Ray actors (default: one per cluster CPU)."),
    ray: Optional[str] = typer.Option(None, "--ray", help="Run episodes on Ray: an address, 'auto', or 'local' "
                                      "(a private local cluster). Needs the optional 'ray' extra of grasptune."),
    out: Optional[Path] = typer.Option(None, help="Results directory (may hold unrelated files)."),
    resume: Optional[Path] = typer.Option(None, help="Continue the interrupted run stored in this directory."),
    tactile_res: str = typer.Option("200x350", help="Simulated tactile resolution: 200x350 or 100x175."),
    tactile: str = typer.Option("sim-indentation", help="Simulated tactile backend: sim-indentation, sim-noisy "
                                "(white noise + dead taxels) or a plugin's (see `grasptune plugins`)."),
    objects: Optional[Path] = typer.Option(None, help="Folder of <category>.obj/.stl meshes replacing the catalogue."),
    grip_force: float = typer.Option(10.0, help="Grip force limit (N) in a world that does not draw one per trial "
                                     "(ideal); the realistic world draws it in the gripper's range."),
    world: str = typer.Option("realistic", help="Simulated world: realistic (one noisy camera, per-trial physics, "
                              "Robotiq 2F-85, noisy tactile), hard (realistic with 20-30 mm / 10-15 deg oracle "
                              "errors, mu 0.3-0.5 and a noisier sensor) or ideal (the world of runs before "
                              "2026-12-16); +change / -change compose."),
    views: Optional[int] = typer.Option(None, help="Fused proposal cameras (default: the world's; realistic 1, "
                                        "ideal 6). VGN's own protocol fuses 6."),
    oracle_error: Optional[str] = typer.Option(None, help="Oracle error model: realistic (heavy-tailed, centred on "
                                               "what the camera sees) or centred (true centre of mass, no error). "
                                               "Default: the world's."),
    episode_timeout: float = typer.Option(300.0, help="Seconds one controller's episode may take before it is "
                                          "recorded as an error and the run goes on (0 = no limit)."),
    weights: Optional[str] = typer.Option(None, help="Generator weights (file or models folder)."),
    checkpoint: Optional[str] = typer.Option(None, help="Policy checkpoint for the 'grasptune' controller (main "
                                             "protocol; '{seed}' in it is replaced by each base seed)."),
    html: bool = typer.Option(False, "--html", help="Also write DIR/report.html (one file, plots embedded)."),
    record_failures: int = typer.Option(0, "--record-failures", help="Re-simulate the first N failing episodes and "
                                        "keep their replays (MP4 + Rerun .rrd) in DIR/replays; the report links them. "
                                        "Needs the optional 'replay' extra."),
    json_out: bool = typer.Option(False, "--json", help="Print summary.json to stdout and nothing else."),
    from_log: Optional[list[Path]] = typer.Option(None, "--from-log", help="Summarize real-robot trial logs "
                                                  "(JSONL from `grasptune run`) instead of simulating; more logs "
                                                  "may follow as arguments."),
    more_logs: Optional[list[Path]] = typer.Argument(None, hidden=True),
) -> None:
    """Evaluate controllers on simulated trials; writes DIR/results.jsonl, DIR/summary.json and DIR/report.md."""
    from .from_log import collect_logs, from_log_command

    logs = collect_logs(from_log, more_logs)
    if logs is not None:
        return from_log_command(logs, out, json_out)
    from grasptune_sdk.bench import protocol as proto
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.results import ResultsStore
    from grasptune_sdk.bench.summary import format_table

    with user_errors(), json_stdout(json_out):
        execution = _execution(workers, ray)
        if record_failures < 0:
            raise InvalidInputError("record-failures", record_failures, "an integer >= 0")
        if resume is not None:
            store = ResultsStore(resume)
            config = EvalConfig.from_json(store.load_config())
            store.open_run(config.to_json(), resume=True)
        else:
            if out is None:
                fail("--out DIR is required (or --resume DIR)")
            objects_dir = str(objects.resolve()) if objects else None
            config = _build(out, protocol, preset, generator, controllers, classes, occlusion, trials, seed, seeds,
                            folds, ablations, train_preset, data, objects_dir, noise_mm=noise_mm, noise_deg=noise_deg,
                            tactile_shape=opt.tactile_shape(tactile_res), tactile=opt.sim_tactile(tactile),
                            grip_force_n=grip_force, weights=weights,
                            episode_timeout_s=episode_timeout, world=world, views=views, oracle_error=oracle_error,
                            checkpoint=str(Path(checkpoint).resolve()) if checkpoint else None)
            _check_components(config)
            store = ResultsStore(out)
            store.open_run(config.to_json(), resume=False)
        log = lambda msg: typer.echo(msg, err=True)  # noqa: E731
        try:
            proto.train_if_needed(config, store, execution.workers or 1, log)
            _evaluate_with_progress(proto, config, store, execution)
            if record_failures:
                _record_failures(store.dir, record_failures, log)
        except KeyboardInterrupt:
            proto.finalize(config, store, html=html)  # what finished is kept and summarised
            fail(f"interrupted; finished trials are in {store.results_path}; continue with "
                 f"`grasptune eval --resume {store.dir}`", code=130)
        summary = proto.finalize(config, store, html=html)
    if json_out:
        emit_json(summary)
    else:
        typer.echo(format_table(summary))
        typer.echo(f"results: {store.results_path}\nsummary: {store.dir / 'summary.json'}\nreport: {store.dir / 'report.md'}")


def _record_failures(run_dir: Path, n: int, log) -> None:
    from grasptune_sdk.replay.failures import record_failures

    index = record_failures(run_dir, n, log=log)
    log(f"{len(index)} failing episode replay(s) in {Path(run_dir) / 'replays'}")


def _execution(workers: Optional[int], ray: Optional[str]):
    from grasptune_sdk.bench.evaluate import Execution

    if ray is not None:
        if workers is not None and workers < 1:
            raise InvalidInputError("workers", workers, ">= 1 Ray actors")
        return Execution(workers=workers, ray_address=ray)
    n = 1 if workers is None else workers
    if not 0 <= n <= MAX_LOCAL_WORKERS:
        raise InvalidInputError("workers", n, f"[0, {MAX_LOCAL_WORKERS}] (0 = in this process)")
    return Execution(workers=n)


def _build(out: Path, protocol, preset, generator, controllers, classes, occlusion, trials, seed, seeds, folds,
           ablations, train_preset, data, objects_dir, **rest):
    from grasptune_sdk.bench.options import Request, build_config

    req = Request(protocol=protocol, preset=preset, generators=opt.names(generator), controllers=opt.names(controllers),
                  classes=None if classes is None else opt.classes(classes, objects_dir),
                  occlusions=None if occlusion is None else opt.floats("occlusion", occlusion), trials=trials,
                  seeds=opt.ints("seeds", seeds) if seeds else (seed,), folds=opt.names(folds),
                  ablations=opt.names(ablations),
                  train_preset=train_preset, data_dir=str(data) if data else None, objects_dir=objects_dir)
    return build_config(req, out, **rest)


def _check_components(config) -> None:
    """Fail fast, before any worker starts: unknown names, generators without a simulator hook, bad generator
    options (``--weights BAD_PATH``: each generator is built once here, as the workers will), no checkpoint."""
    from grasptune_sdk.bench.components import check_generator_flags, generator_options
    from grasptune_sdk.bench.config import LEARNED_POLICY
    from grasptune_sdk.bench.plan import split_label
    from grasptune_sdk.plugins import build_registry

    reg = build_registry()
    for gen in config.generators:
        opt.require_sim_generator(reg, gen, "generator")
        reg.make("proposal", gen, generator_options(reg, config, gen))
    check_generator_flags(reg, config)
    for label in config.controllers:
        policy, _ = split_label(label)
        reg.get("policy", policy)
        if policy == LEARNED_POLICY and config.protocol == "main":
            _check_checkpoint(config)
    if config.train is not None:
        from grasptune_sdk.learn.trainutil import PRESETS

        if config.train.preset not in PRESETS:
            raise InvalidInputError("train-preset", config.train.preset, " | ".join(PRESETS))


def _check_checkpoint(config) -> None:
    if config.checkpoint is None:
        from grasptune_sdk.learn.policy import DEFAULT_CHECKPOINT

        if not Path(DEFAULT_CHECKPOINT).is_file():
            raise InvalidInputError("checkpoint", None, "a policy.pt for the grasptune controller (--checkpoint)",
                                    "no shipped default policy; train one with `grasptune train`")
        return
    for s in config.seeds:
        path = config.checkpoint.format(seed=s)
        if not os.path.isfile(path):
            raise InvalidInputError("checkpoint", path, "an existing policy checkpoint file")


def _evaluate_with_progress(proto, config, store, execution) -> None:
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    from grasptune_sdk.bench import evaluate

    tasks = evaluate.pending(config, store)
    n_trials = len(tasks)
    console = Console(stderr=True)
    with Progress(SpinnerColumn(), TextColumn("[progress.description]{task.description}"), BarColumn(),
                  MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(), console=console,
                  transient=False) as bar:
        task = bar.add_task("trials", total=n_trials)
        held = {"n": 0, "ok": 0}
        meshes = {}

        def on_mesh(ev):
            # CoACD releases the GIL, so the bar (elapsed time, spinner) keeps moving during a decomposition
            if "task" not in meshes:
                meshes["task"] = bar.add_task("meshes", total=ev.total)
            what = "decomposing (CoACD)" if ev.status == "coacd" else "reading convex parts of"
            if ev.done:
                bar.update(meshes["task"], advance=1, description=f"meshes: {ev.name}: {ev.n_parts} parts "
                           f"({ev.status}) in {ev.seconds:.1f} s")
            else:
                bar.update(meshes["task"], description=f"meshes: {what} {ev.name} ({ev.index + 1}/{ev.total})")

        def on_rows(rows):
            for r in rows:
                held["n"] += 1
                held["ok"] += int(r.stable_hold)
            bar.update(task, advance=1, description=f"trials (held {held['ok']}/{held['n']} episodes)")

        proto.evaluate_pending(config, store, execution, lambda m: console.print(m, markup=False, highlight=False),
                               on_rows, tasks=tasks, on_mesh=on_mesh)
