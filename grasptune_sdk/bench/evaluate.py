"""``grasptune eval``'s engine: plan, skip what is done, run the rest locally, append as trials finish.

Resumable by construction: completed (trial, controller) pairs are read back from ``results.jsonl`` and
never rerun; the summary is always recomputed from that file.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable

from .plan import EvalConfig, Trial, plan
from .results import ResultsStore
from . import runner


def pending(config: EvalConfig, store: ResultsStore) -> list[tuple[Trial, list[str]]]:
    """Trials with the controllers still missing for each."""
    done = {(r["generator"], r["category"], r["occlusion"], r["seed"], r["controller"]) for r in store.rows()}
    todo = []
    for trial in plan(config):
        missing = [c for c in config.controllers if (*trial.key, c) not in done]
        if missing:
            todo.append((trial, missing))
    return todo


def run(config: EvalConfig, store: ResultsStore, workers: int = 1,
        on_rows: Callable[[list[dict]], None] | None = None) -> int:
    """Run every pending trial; returns how many trials were executed now."""
    todo = pending(config, store)
    if not todo:
        return 0
    cfg_json = config.to_json()
    if workers <= 1:
        runner._init_worker(cfg_json)
        for trial, missing in todo:
            rows = runner.run_trial(trial, missing)
            store.append(rows)
            if on_rows:
                on_rows(rows)
        return len(todo)
    ctx = mp.get_context("spawn")  # fresh interpreters: no inherited GL or MuJoCo state
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=runner._init_worker,
                             initargs=(cfg_json,)) as pool:
        futures = [pool.submit(runner.run_trial, t, m) for t, m in todo]
        for fut in as_completed(futures):
            rows = fut.result()
            store.append(rows)
            if on_rows:
                on_rows(rows)
    return len(todo)


def eprint(*args) -> None:
    print(*args, file=sys.stderr)
