"""Local execution of trials in worker processes that survive a worker's hard crash.

A Python exception inside a trial never reaches here (the runner turns it into error rows). A *hard* crash
(segfault in a native library, the OOM killer, ``kill -9``) takes the whole process down and breaks the
``ProcessPoolExecutor``. Then every trial that was in flight is rerun once, each alone in a fresh process,
so the one that crashes is identified; if it crashes again it is recorded as an error row with the exit
signal as its reason, and the run goes on with a fresh pool. At most ``workers`` trials are in flight at a
time, so "in flight" is exact, and a worker that frees up takes a trial of the object class it ran last
(:mod:`~grasptune_sdk.bench.dispatch`: a class change costs a model compile). Workers exit when the parent
dies, so an interrupted run leaves none behind.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import dataclass
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable

from . import runner
from .dispatch import ClassQueue, busy_classes, task_class
from .plan import Trial
from .rows import TrialRow

Task = tuple[Trial, list[str], "TrialRow | None"]  # trial, controllers still missing, recorded proposal row
OnRows = Callable[[list[TrialRow]], None]
_CTX = mp.get_context("spawn")  # fresh interpreters: no inherited GL or MuJoCo state


def _watch_parent(parent_pid: int, period_s: float = 1.0) -> None:
    """Exit this worker when its parent is gone (a killed ``grasptune eval`` must not leave workers)."""

    def loop() -> None:
        while True:
            time.sleep(period_s)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=loop, name="watch-parent", daemon=True).start()


def _initializer(init: Callable, *init_args) -> None:
    _watch_parent(os.getppid())
    init(*init_args)


def _run_tagged(run: Callable, *task) -> tuple[int, list[TrialRow]]:
    """``run(*task)`` in a worker, with the worker's pid: the parent learns which worker is free again."""
    return os.getpid(), run(*task)


@dataclass(frozen=True)
class WorkerFns:
    """What a worker process runs: ``init(*init_args)`` once, then ``run(trial, controllers, recorded)`` per
    task, and ``crashed(trial, controllers, reason)`` builds the rows of a trial that killed its process.
    Module-level functions (picklable); replaceable in tests."""

    init: Callable = runner.init_worker
    run: Callable = runner.run_trial
    crashed: Callable = runner.crash_rows


DEFAULT_FNS = WorkerFns()


def run_in_process(tasks: list[Task], init_args: tuple, on_rows: OnRows, fns: WorkerFns = DEFAULT_FNS) -> None:
    """Run every task in this process (``--workers 0``: debugging; a hard crash ends the run)."""
    fns.init(*init_args)
    for trial, controllers, recorded in tasks:
        on_rows(fns.run(trial, controllers, recorded))


def run_pool(tasks: list[Task], workers: int, init_args: tuple, on_rows: OnRows,
             log: Callable[[str], None] = print, fns: WorkerFns = DEFAULT_FNS) -> None:
    """Run every task in ``workers`` processes, surviving hard worker crashes (see the module doc)."""
    queue = ClassQueue(tasks)
    while queue:
        suspects = _run_until_broken(queue, workers, init_args, on_rows, fns)
        if suspects:
            log(f"a worker process died; rerunning its {len(suspects)} in-flight trial(s) one at a time")
        for task in suspects:
            on_rows(run_isolated(task, init_args, fns))


def _run_until_broken(queue: ClassQueue, workers: int, init_args: tuple, on_rows: OnRows,
                      fns: WorkerFns) -> list[Task]:
    """Drain ``queue`` through one pool; returns the tasks in flight when the pool broke (else [])."""
    with ProcessPoolExecutor(max_workers=workers, mp_context=_CTX, initializer=_initializer,
                             initargs=(fns.init, *init_args)) as pool:
        inflight: dict[Future, Task] = {}
        last_class: dict[int, str] = {}  # worker pid -> class of the task it finished last
        free: list[int | None] = []  # pids known to be idle (at most `workers` tasks are in flight)
        while queue or inflight:
            while queue and len(inflight) < workers:
                pid = free.pop() if free else None  # None: a worker that has not finished a task yet
                task = queue.take(last_class.get(pid), busy_classes(last_class, pid, inflight.values()))
                try:
                    inflight[pool.submit(_run_tagged, fns.run, *task)] = task
                except BrokenProcessPool:  # broke between two submissions: this task never ran
                    queue.put_back(task)
                    return _salvage(inflight, on_rows)
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                return _salvage(inflight, on_rows)
            for fut in done:
                pid, rows = fut.result()
                last_class[pid] = task_class(inflight.pop(fut))
                free.append(pid)
                on_rows(rows)
    return []


def _salvage(inflight: dict[Future, Task], on_rows: OnRows) -> list[Task]:
    """Keep the results that did finish; return the tasks the broken pool lost."""
    wait(inflight)
    lost = []
    for fut, task in inflight.items():
        if fut.exception() is None:
            on_rows(fut.result()[1])
        else:
            lost.append(task)
    return lost


def _isolated_main(conn, fns: WorkerFns, init_args: tuple, task: Task) -> None:
    _watch_parent(os.getppid())
    fns.init(*init_args)
    conn.send(fns.run(*task))
    conn.close()


def run_isolated(task: Task, init_args: tuple, fns: WorkerFns = DEFAULT_FNS) -> list[TrialRow]:
    """Run one task alone in a fresh process; a second hard crash becomes error rows naming the signal."""
    parent, child = _CTX.Pipe(duplex=False)
    proc = _CTX.Process(target=_isolated_main, args=(child, fns, init_args, task), daemon=True)
    proc.start()
    child.close()
    rows = None
    try:
        rows = parent.recv()
    except EOFError:  # the process died before sending
        pass
    proc.join()
    if rows is not None:
        return rows
    trial, controllers, _ = task
    return fns.crashed(trial, controllers, f"error: worker process died ({_describe_exit(proc.exitcode)}) "
                                                 "on this trial, also when rerun alone")


def _describe_exit(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"signal {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"
