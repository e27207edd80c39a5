"""The throughput work of issue 14 changed no outcome: a small run reproduces, field for field, the rows the code
before it wrote (tests/fixtures/rows_before_issue14.json: the raw and scripted rows written by main at 83068c7;
the grasptune rows regenerated when policy v6 shipped, in a run whose raw and scripted rows matched these).

The run goes through ``evaluate.run`` in this process, so the scene-major trial order, the shared renderer
of each model, the pad-only tactile reads and the pose checks are all on the path. Every field is compared
except the timing ones. A change that is meant to change outcomes must regenerate the fixture with the
command stored in it, and say so.
"""

import json
from pathlib import Path

import pytest

from grasptune_sdk.bench import evaluate
from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.results import ResultsStore
from grasptune_sdk.bench.rows import TIMING_FIELDS as TIMING
from tests.recorded import requires_recorded_mujoco

FIXTURE = Path(__file__).parents[1] / "fixtures" / "rows_before_issue14.json"
KEY = ("generator", "category", "occlusion", "seed", "controller")


@requires_recorded_mujoco
@pytest.mark.parametrize("workers", [0, pytest.param(2, marks=pytest.mark.slow)])
def test_a_small_run_reproduces_the_rows_written_before_the_throughput_work(tmp_path, workers):
    """In this process, and (slow tier) in two worker processes that take trials by class affinity."""
    expected = {tuple(r[k] for k in KEY): r for r in json.loads(FIXTURE.read_text())["rows"]}
    config = EvalConfig(generators=("oracle", "vgn"), controllers=("raw", "scripted", "grasptune"),
                        classes=("banana", "lemon"), occlusions=(0.0, 0.4), trials=1)
    store = ResultsStore(tmp_path)
    store.open_run(config.to_json(), resume=False)
    assert evaluate.run(config, store, evaluate.Execution(workers=workers), log=lambda *a: None) == 8
    got = {tuple(r[k] for k in KEY): r for r in store.rows()}
    assert set(got) == set(expected) and len(got) == 24
    for key, want in expected.items():
        have = got[key]
        for field in sorted((set(want) | set(have)) - set(TIMING)):
            assert have.get(field) == want.get(field), (key, field)
