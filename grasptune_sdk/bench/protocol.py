"""One ``grasptune eval`` run end to end: train what the protocol needs, evaluate what is pending, then
recompute ``summary.json`` and the report from ``results.jsonl``.

Every step is resumable: training jobs whose ``policy.pt`` exists are skipped, finished trials are never
rerun, and the summary and report are rebuilt from the results file on every call (resumed or not).
"""

from __future__ import annotations

import json
import time
from typing import Any, Callable

from . import evaluate, training
from .config import EvalConfig
from .evaluate import Execution
from .presets import COLLECT_S, TRAIN_JOB_S, estimate_eval_seconds, format_duration, measured_trial_seconds
from .report import write_report
from .results import ResultsStore
from .rows import TrialRow
from .summary import summarize

Log = Callable[[str], None]
REESTIMATE_AFTER = 4  # trials of this session after which the estimate is redone from measured times
GENERATOR_NOTE = ("The paper ran this protocol on GraspNet proposals; GraspNet cannot run on this machine, so "
                  "the proposals here come from `{gens}` (selectable with --generator).")


def notes(config: EvalConfig) -> list[str]:
    """Caveats the report states about this run's protocol."""
    out = []
    if config.protocol in ("heldout", "ablation") and "graspnet" not in config.generators:
        out.append(GENERATOR_NOTE.format(gens=", ".join(config.generators)))
    if config.protocol == "heldout":
        out.append("Each fold's policy was trained with its five classes excluded from every stage "
                   f"(`grasptune train --exclude-classes`, preset `{config.train.preset}`); folds evaluated: "
                   + "; ".join(f"{f}: {', '.join(m)}" for f, m in config.folds.items()) + ".")
    if config.protocol == "ablation":
        out.append(f"Every variant trained under the same budget (preset `{config.train.preset}`) and evaluated on "
                   "one proposal bank: each trial's admitted proposal and seed are shared by all controllers.")
    if len(config.seeds) > 1:
        out.append("Seeds are replicates: each base seed has its own episode seeds"
                   + (" and training seed" if config.protocol != "main" else "")
                   + "; +- is the sample standard deviation across seeds.")
    return out


def train_if_needed(config: EvalConfig, store: ResultsStore, workers: int, log: Log) -> list[training.TrainJob]:
    """Train the protocol's missing policies, printing the time estimate first and again once measured."""
    all_jobs = training.jobs(config, store.dir)
    todo = [j for j in all_jobs if not j.trained]
    if not todo:
        return all_jobs
    assert config.train is not None
    preset = config.train.preset
    est = COLLECT_S.get(preset, 400.0) + len(todo) * TRAIN_JOB_S.get(preset, 1700.0)
    log(f"training {len(todo)} of {len(all_jobs)} policies (preset {preset}): ~{format_duration(est)} estimated "
        "(documented per-job constant)")
    walls: list[float] = []

    def done(job: training.TrainJob, wall_s: float, left: int) -> None:
        walls.append(wall_s)
        if left:
            log(f"trained {job.name} seed {job.seed} in {format_duration(wall_s)}; "
                f"~{format_duration(left * sum(walls) / len(walls))} of training left (measured)")

    return training.run_training(config, store.dir, max(1, workers), log, done)


def evaluate_pending(config: EvalConfig, store: ResultsStore, execution: Execution, log: Log,
                     on_rows: Callable[[list[TrialRow]], None] | None = None, tasks: list | None = None,
                     on_mesh: Callable | None = None) -> int:
    """Evaluate every pending trial (``tasks``: ``evaluate.pending`` already computed by the caller), printing a
    wall-time estimate before (mesh preparation included) and again once measured. ``--objects`` meshes not
    yet decomposed are prepared here, once, before any worker starts; ``on_mesh`` receives each
    :class:`~grasptune_sdk.sim.mesh_prep.MeshEvent`."""
    if tasks is None:
        tasks = evaluate.pending(config, store)
    n_workers = execution.workers or 1
    est, source = estimate_eval_seconds(tasks, config.tactile_shape, n_workers, measured_trial_seconds(list(store.rows())))
    meshes = evaluate.mesh_plan(config) if tasks else []
    prep = [m for m in meshes if m.status != "cached"]
    n_eps = sum(len(m) for _, m, _ in tasks)
    prep_s = evaluate.mesh_estimate_seconds(prep, n_workers)
    prep_note = (f", of which ~{format_duration(prep_s)} preparing {len(prep)} of {len(meshes)} meshes "
                 "(once; cached for later runs)") if prep else ""
    log(f"{len(tasks)} trials ({n_eps} episodes) to run; ~{format_duration(est + prep_s)} estimated with "
        f"{n_workers} worker(s) ({source}){prep_note}")
    if prep:
        evaluate.prepare_objects(config, on_mesh, meshes, workers=n_workers)
    seen = {"n": 0, "t0": time.time()}
    fresh: list[dict] = []

    def sink(rows: list[TrialRow]) -> None:
        seen["n"] += 1
        fresh.extend(r.to_json() for r in rows)
        if seen["n"] == REESTIMATE_AFTER and len(tasks) > 2 * REESTIMATE_AFTER:
            left = tasks[seen["n"]:]
            est2, _ = estimate_eval_seconds(left, config.tactile_shape, n_workers, measured_trial_seconds(fresh))
            log(f"measured on this run's first {seen['n']} trials: ~{format_duration(est2)} left")
        if on_rows:
            on_rows(rows)

    return evaluate.run(config, store, execution, on_rows=sink, log=log, tasks=tasks)


def finalize(config: EvalConfig, store: ResultsStore, html: bool = False) -> dict[str, Any]:
    """Recompute ``summary.json`` and the report from ``results.jsonl``; returns the summary."""
    summary = summarize(list(store.trial_rows(config.seed)), list(config.controllers))
    summary["run"] = {"protocol": config.protocol, "preset": config.preset, "generators": list(config.generators),
                      "seeds": list(config.seeds), "notes": notes(config),
                      "training": training.training_walls(training.jobs(config, store.dir)),
                      "replays": _replays(store)}
    (store.dir / "summary.json").write_text(json.dumps(summary, indent=2))
    write_report(store.dir, summary, config, html_report=html)
    return summary


def _replays(store: ResultsStore) -> list[dict]:
    """The index of ``--record-failures`` replays kept in the run directory (empty when none)."""
    path = store.dir / "replays" / "index.json"
    return json.loads(path.read_text()) if path.is_file() else []


def run(config: EvalConfig, store: ResultsStore, execution: Execution = Execution(), *, html: bool = False,
        log: Log = evaluate.eprint, on_rows: Callable[[list[TrialRow]], None] | None = None) -> dict[str, Any]:
    """Train (heldout / ablation), evaluate what is pending, and rebuild summary and report."""
    train_if_needed(config, store, execution.workers or 1, log)
    evaluate_pending(config, store, execution, log, on_rows)
    return finalize(config, store, html)
