"""Crash-tolerant local workers: a segfaulting trial becomes error rows, every other trial still runs once."""

import os
import signal

from grasptune_sdk.bench import pool
from grasptune_sdk.bench.plan import Trial
from grasptune_sdk.bench.rows import TrialRow
from grasptune_sdk.bench.runner import crash_rows


def fake_init(marker_dir):
    os.environ["FAKE_MARKERS"] = marker_dir


def fake_run(trial, controllers, recorded):
    """Segfaults on category 'crash'; on 'flaky' only the first time (a marker file remembers)."""
    if trial.category == "crash":
        os.kill(os.getpid(), signal.SIGSEGV)
    marker = os.path.join(os.environ["FAKE_MARKERS"], f"{trial.category}-{trial.index}")
    if trial.category == "flaky" and not os.path.exists(marker):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return [TrialRow(trial.generator, trial.category, c, trial=trial.index, stable_hold=True, reason=f"pid {os.getpid()}")
            for c in controllers]


FNS = pool.WorkerFns(init=fake_init, run=fake_run, crashed=crash_rows)


def tasks(*cats, n=2):
    return [(Trial("oracle", c, 0.0, i, 100 + i), ["raw", "scripted"], None) for c in cats for i in range(n)]


def test_segfault_is_recorded_and_run_goes_on(tmp_path):
    got, logs = [], []
    pool.run_pool(tasks("apple", "crash", "pear"), 2, (str(tmp_path),), got.extend, logs.append, FNS)
    by_trial = {}
    for r in got:
        by_trial.setdefault((r.category, r.trial), []).append(r)
    assert set(by_trial) == {(c, i) for c in ("apple", "crash", "pear") for i in range(2)}
    assert all(len(rs) == 2 for rs in by_trial.values())  # every trial exactly once, both controllers
    for i in range(2):
        crashed = by_trial[("crash", i)]
        assert all(r.error and "SIGSEGV" in r.reason and not r.stable_hold for r in crashed)
    assert all(r.stable_hold for (c, _), rs in by_trial.items() if c != "crash" for r in rs)
    assert logs and "died" in logs[0]


def test_transient_crash_is_rerun_once_and_succeeds(tmp_path):
    got = []
    pool.run_pool(tasks("flaky", "apple", n=1), 2, (str(tmp_path),), got.extend, lambda m: None, FNS)
    assert sorted((r.category, r.controller) for r in got) == [
        ("apple", "raw"), ("apple", "scripted"), ("flaky", "raw"), ("flaky", "scripted")]
    assert not any(r.error for r in got)


def test_in_process_runs_in_order(tmp_path):
    got = []
    pool.run_in_process(tasks("apple", n=3), (str(tmp_path),), got.extend, FNS)
    assert [r.trial for r in got] == [0, 0, 1, 1, 2, 2] and {r.reason for r in got} == {f"pid {os.getpid()}"}


def sleepy_run(trial, controllers, recorded):
    import time
    import zlib

    # 20-70 ms, varying by trial as real trials do: two workers that always finished together would hand their
    # next trials to each other at random (the parent cannot say which idle process takes which submission)
    time.sleep(0.02 + 0.05 * (zlib.crc32(f"{trial.category}{trial.index}".encode()) % 11) / 10)
    return [TrialRow(trial.generator, trial.category, c, trial=trial.index, reason=f"pid {os.getpid()}")
            for c in controllers]


def test_free_workers_stay_on_their_class(tmp_path):
    """Twelve classes of four trials on two workers: each class runs on one worker, except the first two
    (the worker that starts first may take both queued trials before its twin is up), one that the worker
    which finishes first shares at the very end, and the rare swap when both finish at the same moment (the
    parent cannot say which idle process takes which submission). Plan order puts every class on both."""
    got = []
    cats = [f"class{k}" for k in range(12)]
    pool.run_pool(tasks(*cats, n=4), 2, (str(tmp_path),), got.extend, lambda m: None,
                  pool.WorkerFns(init=fake_init, run=sleepy_run, crashed=crash_rows))
    ran = sorted((r.category, r.trial) for r in got if r.controller == "raw")
    assert ran == sorted((c, i) for c in cats for i in range(4))
    workers_of = {c: {r.reason for r in got if r.category == c} for c in cats}
    assert len({r.reason for r in got}) == 2  # both workers did work
    assert sum(len(w) for w in workers_of.values()) <= len(cats) + 5, workers_of
