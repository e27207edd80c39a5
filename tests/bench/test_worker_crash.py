"""A real evaluation whose worker process segfaults on one trial: that trial becomes error rows, the run goes on."""

import pytest

from grasptune_sdk.bench import evaluate, pool
from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.results import ResultsStore
from grasptune_sdk.bench.summary import summarize

from .crashing_worker import run_or_segfault


@pytest.mark.slow
def test_hard_worker_crash_is_recorded_and_the_run_goes_on(tmp_path):
    cfg = EvalConfig(controllers=("raw", "scripted"), classes=("golf_ball", "lemon"), trials=2, noise_mm=6.0,
                     tactile_shape=(100, 175), seeds=(3,), world="ideal")
    store = ResultsStore(tmp_path)
    store.open_run(cfg.to_json(), resume=False)
    logs = []
    evaluate.run(cfg, store, evaluate.Execution(workers=2), log=logs.append,
                 fns=pool.WorkerFns(run=run_or_segfault))
    rows = list(store.trial_rows(cfg.seed))
    assert len(rows) == 8 and len({(r.category, r.trial, r.controller) for r in rows}) == 8
    crashed = [r for r in rows if r.error]
    assert {(r.category, r.trial) for r in crashed} == {("lemon", 0)}
    assert all("SIGSEGV" in r.reason for r in crashed) and any("died" in m for m in logs)
    assert summarize(rows, list(cfg.controllers))["proposals"]["errors"] == 2
