"""``grasptune eval``'s evaluation engine: plan, skip what is done, run the rest, append as trials finish.

Resumable by construction: completed (trial, controller) pairs are read back from ``results.jsonl`` and
never rerun; a trial with some controllers done reuses the proposal recorded in its rows. Execution is
in this process (``workers=0``), in crash-tolerant local worker processes, or on Ray (``ray_address``).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Callable

from . import pool
from .config import EvalConfig
from .plan import plan
from .rows import TrialRow
from .results import ResultsStore


@dataclass(frozen=True)
class Execution:
    """How to run (not part of the run's identity): ``workers`` 0 = in this process; ``ray_address`` =
    Ray (``workers`` is then the number of actors, ``None`` = one per cluster CPU)."""

    workers: int | None = 1
    ray_address: str | None = None


def pending(config: EvalConfig, store: ResultsStore) -> list[pool.Task]:
    """Trials with the controllers still missing for each, and a recorded row to reuse its proposal."""
    done: dict[tuple, dict[str, TrialRow]] = {}
    for r in store.trial_rows(config.seed):
        done.setdefault(r.key, {})[r.controller] = r
    todo = []
    for trial in plan(config):
        have = done.get(trial.key, {})
        missing = [c for c in config.controllers if c not in have]
        if missing:
            todo.append((trial, missing, _reusable(have)))
    return todo


def _reusable(rows: dict[str, TrialRow]) -> TrialRow | None:
    """A finished row of the trial whose proposal can be reused (not one whose proposal step failed)."""
    for r in rows.values():
        if r.proposal is not None or (not r.error and not r.admitted):
            return r
    return None


def run(config: EvalConfig, store: ResultsStore, execution: Execution = Execution(),
        on_rows: Callable[[list[TrialRow]], None] | None = None, log: Callable[[str], None] | None = None,
        tasks: list[pool.Task] | None = None, fns: pool.WorkerFns = pool.DEFAULT_FNS) -> int:
    """Run every pending trial (or ``tasks``); returns how many trials were executed now. ``fns``: what the
    local workers run (replaceable in tests)."""
    todo = pending(config, store) if tasks is None else tasks
    if not todo:
        return 0
    log = log or eprint

    def sink(rows: list[TrialRow]) -> None:
        now = time.time()  # wall-clock of the append, for the run's measured duration
        rows = [r if r.finished_at is not None else r.replace(finished_at=now) for r in rows]
        store.append(rows)
        if on_rows:
            on_rows(rows)

    # a no-op (hashing the files) when evaluate_pending or an earlier run prepared them already
    prepare_objects(config, workers=execution.workers or 1)
    init_args = (config.to_json(), str(store.dir.resolve()))
    if execution.ray_address:
        from .ray_backend import run_ray

        run_ray(todo, execution.ray_address, execution.workers, init_args, sink, log)
    elif not execution.workers:
        pool.run_in_process(todo, init_args, sink, fns)
    else:
        pool.run_pool(todo, execution.workers, init_args, sink, log, fns)
    return len(todo)


def mesh_plan(config: EvalConfig) -> list:
    """:func:`grasptune_sdk.sim.mesh_prep.plan` of ``--objects`` (empty for the built-in catalogue)."""
    if not config.objects_dir:
        return []
    from ..sim import mesh_prep

    return mesh_prep.plan(config.objects_dir)


def mesh_estimate_seconds(items: list, workers: int) -> float:
    """Wall-time estimate of preparing ``items`` (a :func:`mesh_plan`) with ``workers`` processes."""
    if not items:
        return 0.0
    from ..sim import mesh_prep

    return mesh_prep.estimate_seconds(items, workers)


def prepare_objects(config: EvalConfig, on_mesh: Callable | None = None, items: list | None = None,
                    workers: int = 1) -> None:
    """Decompose (and cache) the ``--objects`` meshes before any trial worker starts (in this process, or
    ``workers`` helper processes side by side): the trial workers then read the cache instead of each
    running the same CoACD decompositions. Ray nodes that do not share this machine's cache folder still
    decompose on their own."""
    if config.objects_dir:
        from ..sim import mesh_prep

        mesh_prep.prepare(config.objects_dir, on_event=on_mesh, items=items, workers=workers)


def eprint(*args) -> None:
    print(*args, file=sys.stderr)
