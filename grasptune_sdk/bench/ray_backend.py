"""Running the same trials as Ray tasks on Ray actors (one simulated world per actor): ``--ray ADDRESS``.

``ADDRESS`` is what ``ray.init(address=...)`` takes (``auto``, ``ray://host:10001``, ``host:6379``), or
``local`` to start a private single-machine cluster for this run (tests, trying it out). Each idle actor
takes a trial of the object class it ran last, as local workers do (:mod:`~grasptune_sdk.bench.dispatch`).
Rows come back to this process, which appends them to ``results.jsonl`` exactly as a local run does.
Because every trial depends only on its seed and proposal, the outcomes equal a local run's. An actor that
dies (segfault, node lost) loses its in-flight trials: each is rerun once on a fresh actor, alone, and
recorded as an error row if that actor dies too.
Cluster nodes need GraspTune installed in the same Python environment as the driver.
"""

from __future__ import annotations

import os
from typing import Callable

from ..errors import InvalidInputError, MissingDependencyError
from . import runner
from .dispatch import ClassQueue, busy_classes, task_class
from .pool import OnRows, Task

RUNTIME_ENV = {"env_vars": {"MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}}


def _ray():
    try:
        import ray
    except ImportError as exc:
        raise MissingDependencyError("ray[default]", "ray", "--ray (evaluation on a Ray cluster)") from exc
    return ray


class EvalActor:
    """A Ray actor holding one :class:`~grasptune_sdk.bench.runner.TrialWorker` (one MuJoCo world)."""

    def __init__(self, config_json: dict, run_dir: str) -> None:
        runner.init_worker(config_json, run_dir)

    def run_trial(self, trial, controllers, recorded):
        return runner.run_trial(trial, controllers, recorded)


def connect(address: str, n_actors: int) -> None:
    """``ray.init`` for an existing cluster, or a private local one sized for ``n_actors``."""
    ray = _ray()
    try:
        if address == "local":
            ray.init(num_cpus=n_actors, include_dashboard=False, log_to_driver=False, runtime_env=RUNTIME_ENV)
        else:
            ray.init(address=address, log_to_driver=False, runtime_env=RUNTIME_ENV)
    except (ConnectionError, ValueError, RuntimeError) as exc:  # no cluster there, bad address
        raise InvalidInputError("ray", address, "'local', 'auto' with a running cluster, or a reachable Ray address",
                                str(exc).splitlines()[0]) from None


def cluster_cpus() -> int:
    return int(_ray().cluster_resources().get("CPU", 1))


def run_ray(tasks: list[Task], address: str, n_actors: int | None, init_args: tuple, on_rows: OnRows,
            log: Callable[[str], None] = print) -> None:
    """Run every task on ``n_actors`` Ray actors (default: one per cluster CPU), then disconnect."""
    ray = _ray()
    connect(address, n_actors or os.cpu_count() or 1)
    try:
        n = n_actors or cluster_cpus()
        actor_cls = ray.remote(num_cpus=1, max_restarts=0)(EvalActor)
        lost = _first_pass(ray, actor_cls, tasks, n, init_args, on_rows)
        if lost:
            log(f"a Ray actor died; rerunning its {len(lost)} in-flight trial(s) one at a time")
        for task in lost:
            on_rows(_alone(ray, actor_cls, task, init_args))
    finally:
        ray.shutdown()  # stops a "local" cluster; only disconnects from an external one


def _first_pass(ray, actor_cls, tasks: list[Task], n: int, init_args: tuple, on_rows: OnRows) -> list[Task]:
    """Every idle actor takes a trial of the class it ran last (:mod:`~grasptune_sdk.bench.dispatch`); returns
    the tasks lost with a dead actor, or never started because every actor died."""
    queue = ClassQueue(tasks)
    actors = [actor_cls.remote(*init_args) for _ in range(n)]
    idle = list(range(n))  # indices into `actors`
    last_class: dict[int, str] = {}
    running: dict = {}  # ObjectRef -> (actor index, task)
    lost: list[Task] = []
    while queue or running:
        while queue and idle:
            i = idle.pop()
            task = queue.take(last_class.get(i), busy_classes(last_class, i, (t for _, t in running.values())))
            running[actors[i].run_trial.remote(*task)] = (i, task)
        if not running:  # every actor died with trials left
            break
        [ref], _ = ray.wait(list(running), num_returns=1)
        i, task = running.pop(ref)
        try:
            rows = ray.get(ref)
        except ray.exceptions.RayActorError:
            lost.append(task)  # the dead actor is not idle again
            last_class.pop(i, None)
            continue
        last_class[i] = task_class(task)
        idle.append(i)
        on_rows(rows)
    while queue:
        lost.append(queue.take(None, set()))
    return lost


def _alone(ray, actor_cls, task: Task, init_args: tuple) -> list[dict]:
    actor = actor_cls.remote(*init_args)
    try:
        return ray.get(actor.run_trial.remote(*task))
    except ray.exceptions.RayActorError as exc:
        trial, controllers, _ = task
        return runner.crash_rows(trial, controllers, f"error: Ray actor died on this trial, also when rerun alone "
                                                     f"({type(exc).__name__})")
    finally:
        ray.kill(actor)
