"""The Ray backend: a local two-actor Ray cluster gives the rows of an in-process run, trial for trial; without
ray installed, ``--ray`` says what to install instead of failing with a traceback."""

import json
import os
import subprocess
import sys

import pytest

from grasptune_sdk.bench import evaluate, ray_backend
from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.results import ResultsStore
from grasptune_sdk.bench.rows import TIMING_FIELDS as TIMING
from grasptune_sdk.errors import MissingDependencyError

CFG = EvalConfig(controllers=("raw", "scripted"), classes=("golf_ball", "lemon"), trials=1,
                 tactile_shape=(100, 175), seeds=(3,))  # oracle: 2 trials x 2 controllers = 4 rows
INSTALL_HINT = "pip install 'grasptune[ray]'"


def run_rows(path, execution: evaluate.Execution) -> dict[tuple, str]:
    """Every row of a fresh run of CFG: key -> every field but the timing ones (as JSON, so NaN equals NaN)."""
    store = ResultsStore(path)
    store.open_run(CFG.to_json(), resume=False)
    logs = []
    assert evaluate.run(CFG, store, execution, log=logs.append) == 2
    assert not logs  # no actor died, nothing was rerun
    rows = {}
    for r in store.trial_rows(CFG.seed):
        fields = {k: v for k, v in r.to_json().items() if k not in TIMING}
        rows[(r.generator, r.category, r.occlusion, r.seed, r.trial, r.controller, r.run_seed)] = json.dumps(
            fields, sort_keys=True)
    return rows


@pytest.mark.slow
def test_local_two_actor_ray_cluster_gives_the_in_process_rows(tmp_path):
    pytest.importorskip("ray", reason="ray is not installed (pip install 'grasptune[ray]')")
    import ray

    local = run_rows(tmp_path / "local", evaluate.Execution(workers=0))
    on_ray = run_rows(tmp_path / "ray", evaluate.Execution(workers=2, ray_address="local"))
    assert len(local) == 4 and not any(json.loads(v)["error"] for v in local.values())
    assert on_ray == local
    assert not ray.is_initialized()  # the private cluster was shut down


def test_ray_backend_without_ray_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if it were not installed
    with pytest.raises(MissingDependencyError, match=r"--ray .*pip install 'grasptune\[ray\]'"):
        ray_backend._ray()
    store = ResultsStore(tmp_path)
    store.open_run(CFG.to_json(), resume=False)
    with pytest.raises(MissingDependencyError, match=r"grasptune\[ray\]"):
        evaluate.run(CFG, store, evaluate.Execution(workers=2, ray_address="local"))
    assert list(store.trial_rows(CFG.seed)) == []  # nothing ran, nothing was written


def test_eval_cli_with_ray_missing_is_one_line(tmp_path):
    hide_ray = "import sys; sys.modules['ray'] = None; from grasptune_cli.main import main; main()"
    args = ["eval", "--generator", "oracle", "--controllers", "raw", "--classes", "lemon", "--trials", "1",
            "--tactile-res", "100x175", "--ray", "local", "--workers", "2", "--out", str(tmp_path)]
    res = subprocess.run([sys.executable, "-c", hide_ray, *args], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert res.returncode == 2 and INSTALL_HINT in res.stderr and "Traceback" not in res.stderr, res.stderr
