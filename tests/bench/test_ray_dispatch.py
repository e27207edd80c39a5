"""The Ray backend's own dispatch on a local cluster, with stand-in actors (no simulation): idle actors stay
on their class, and a trial whose actor dies comes back as lost while every other trial still runs."""

import os
import time

import pytest

from grasptune_sdk.bench import ray_backend
from grasptune_sdk.bench.plan import Trial
from grasptune_sdk.bench.rows import TrialRow

ray = pytest.importorskip("ray", reason="the Ray backend's tests need ray[default]")


class StandInActor:
    """Mirrors ``EvalActor``'s interface; dies (as a segfault would) on category 'crash'."""

    def __init__(self, *init_args) -> None:
        pass

    def run_trial(self, trial, controllers, recorded):
        if trial.category == "crash":
            os._exit(1)
        time.sleep(0.05)
        return [TrialRow(trial.generator, trial.category, c, trial=trial.index, reason=f"pid {os.getpid()}")
                for c in controllers]


@pytest.mark.slow
def test_actors_stay_on_their_class_and_a_dead_actor_loses_only_its_trial():
    cats = [f"class{k}" for k in range(6)]
    tasks = [(Trial("oracle", c, 0.0, i, 100 + i), ["raw"], None) for c in cats for i in range(4)]
    tasks.insert(13, (Trial("oracle", "crash", 0.0, 0, 7), ["raw"], None))
    got = []
    ray_backend.connect("local", 3)
    try:
        actor_cls = ray.remote(num_cpus=1, max_restarts=0)(StandInActor)
        lost = ray_backend._first_pass(ray, actor_cls, tasks, 3, (), got.extend)
    finally:
        ray.shutdown()
    assert [t[0].category for t in lost] == ["crash"]
    assert sorted((r.category, r.trial) for r in got) == [(c, i) for c in cats for i in range(4)]
    workers_of = {c: {r.reason for r in got if r.category == c} for c in cats}
    # each class on one actor, but for the start-up, the end and the actor that died mid-run
    assert sum(len(w) for w in workers_of.values()) <= len(cats) + 4, workers_of
