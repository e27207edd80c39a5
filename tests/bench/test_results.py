"""results.jsonl is append-only, survives a torn last line, and never mixes two runs."""

import json

import pytest

from grasptune_sdk.bench.plan import EvalConfig, episode_seed, plan
from grasptune_sdk.bench.results import ResultsStore
from grasptune_sdk.errors import InvalidInputError, ResultsDirError


def test_torn_last_line_is_discarded(tmp_path):
    store = ResultsStore(tmp_path)
    store.open_run({"a": 1}, resume=False)
    store.append([{"x": 1}, {"x": 2}])
    with open(store.results_path, "a") as fh:
        fh.write('{"x": 3, "trunc')  # kill -9 mid-write
    assert [r["x"] for r in store.rows()] == [1, 2]
    ResultsStore(tmp_path).open_run({"a": 1}, resume=True)
    assert store.results_path.read_text().count("\n") == 2
    store.append([{"x": 3}])
    assert [r["x"] for r in store.rows()] == [1, 2, 3]


def test_refuses_other_run_keeps_unrelated_files(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    ResultsStore(tmp_path).open_run({"a": 1}, resume=False)
    ResultsStore(tmp_path).open_run({"a": 1}, resume=False)  # the same run again is fine
    with pytest.raises(ResultsDirError, match="different run"):
        ResultsStore(tmp_path).open_run({"a": 2}, resume=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_seeds_are_stable_and_shared():
    cfg = EvalConfig(classes=("apple", "pear"), occlusions=(0.0, 0.2), trials=3, seeds=(4,))
    seeds = {(t.category, t.occlusion, t.index): t.seed for t in plan(cfg)}
    cfg2 = EvalConfig(classes=("pear",), occlusions=(0.2,), trials=3, seeds=(4,))
    for t in plan(cfg2):  # removing other classes does not change a trial's seed
        assert seeds[(t.category, t.occlusion, t.index)] == t.seed
    assert len(set(seeds.values())) == len(seeds)
    assert episode_seed(4, "apple", 0.0, 0) != episode_seed(5, "apple", 0.0, 0)
    assert EvalConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg


@pytest.mark.parametrize("kwargs, field", [({"trials": 0}, "trials"), ({"occlusions": (1.2,)}, "occlusion"),
                                           ({"noise_mm": -1}, "noise_mm"), ({"controllers": ()}, "controllers")])
def test_config_validation(kwargs, field):
    with pytest.raises(InvalidInputError) as e:
        EvalConfig(**{"classes": ("apple",), **kwargs})
    assert e.value.field == field
