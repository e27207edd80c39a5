"""``--world ideal`` reproduces rows the landed code wrote before worlds existed (tests/fixtures)."""

import json
from pathlib import Path

from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.plan import Trial
from grasptune_sdk.bench.runner import TrialWorker
from tests.recorded import requires_recorded_mujoco

FIXTURE = Path(__file__).parents[1] / "fixtures" / "ideal_world_rows.json"
FIELDS = ("admitted", "stable_hold", "reason", "phase", "refinement_steps", "final_close_trigger",
          "post_close_ready", "final_residual", "proposal")


@requires_recorded_mujoco
def test_ideal_world_reproduces_the_landed_rows(tmp_path):
    rows = json.loads(FIXTURE.read_text())["rows"]
    rows = [r for r in rows if r["generator"] == "oracle"]  # VGN's are in the slow run-level comparison
    cfg = EvalConfig(generators=("oracle",), controllers=("raw", "scripted"), classes=("golf_ball", "tomato_soup_can"),
                     occlusions=(0.4,), trials=1, noise_mm=25.0, noise_deg=15.0, world="ideal", episode_timeout_s=0)
    worker = TrialWorker(cfg, str(tmp_path))
    by_trial: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["category"] in cfg.classes:
            by_trial.setdefault((r["category"], r["seed"], r["trial"]), []).append(r)
    assert len(by_trial) == 2
    for (category, seed, index), expected in by_trial.items():
        trial = Trial(generator="oracle", category=category, occlusion=0.4, seed=seed, index=index,
                      run_seed=expected[0]["run_seed"], fold=expected[0]["fold"])
        got = {r.controller: r.to_json() for r in worker.run_trial(trial, ["raw", "scripted"])}
        for want in expected:
            for f in FIELDS:
                assert got[want["controller"]].get(f) == want.get(f), (category, want["controller"], f)
    worker.world.close()
