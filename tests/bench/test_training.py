"""Training orchestration: one shared demonstration store, the right stage processes, and resumability.

The stage processes run ``python -m grasptune_sdk.learn.recipe`` (never the CLI); here they are recorded as the
argument lists :func:`grasptune_sdk.learn.recipe.stage_args` gives them."""

import json

import pytest

from grasptune_sdk.bench import training
from grasptune_sdk.bench.options import Request, build_config
from grasptune_sdk.learn.recipe import StageJob, stage_args


@pytest.fixture
def calls(monkeypatch):
    """Replace the stage processes and the collection with recorders; stage 3 writes policy.pt like the real one."""
    seen = []

    def fake_stage(job):
        seen.append(["train", *stage_args(job)])
        if job.stage == "3":
            (job.out / "policy.pt").write_bytes(b"ckpt")

    def fake_collect(data, preset, seed, workers, tactile_shape, generators, *rest):
        seen.append(["collect", "--out", str(data), "--preset", preset, "--generators", ",".join(generators)])

    monkeypatch.setattr(training, "_stage_process", fake_stage)
    monkeypatch.setattr(training, "collect_demos", fake_collect)
    return seen


def test_heldout_collects_once_and_excludes_each_fold(tmp_path, calls):
    cfg = build_config(Request(protocol="heldout", preset="smoke", folds=("A", "C"), seeds=(0, 1)), tmp_path)
    training.run_training(cfg, tmp_path, workers=2, log=lambda m: None)
    collects = [c for c in calls if c[0] == "collect"]
    assert len(collects) == 1 and collects[0][collects[0].index("--out") + 1] == str((tmp_path / "demos").resolve())
    trains = [c for c in calls if c[0] == "train"]
    assert len(trains) == 2 * 2 * 3  # folds x seeds x stages
    for c in trains:
        assert c[c.index("--data") + 1] == cfg.train.data_dir and c[c.index("--preset") + 1] == "smoke"
    a_seed1 = [c for c in trains if "fold_A/seed_1" in c[c.index("--out") + 1]]
    assert [c[c.index("--stage") + 1] for c in a_seed1] == ["1", "2", "3"]
    assert a_seed1[0][a_seed1[0].index("--exclude-classes") + 1] == "lemon,plum,peach,softball,rubiks_cube"
    assert a_seed1[0][a_seed1[0].index("--seed") + 1] == "1"
    calls.clear()
    training.run_training(cfg, tmp_path, workers=2, log=lambda m: None)
    assert calls == []  # every policy.pt exists: nothing is retrained, nothing recollected


def test_interrupted_job_resumes_at_its_first_unfinished_stage(tmp_path, calls):
    cfg = build_config(Request(protocol="ablation", preset="smoke", ablations=("no-tactile",)), tmp_path)
    (job,) = training.jobs(cfg, tmp_path)
    job.out_dir.mkdir(parents=True)
    (job.out_dir / "stages.json").write_text(json.dumps({"1": {"wall_s": 3.0}}))
    (job.out_dir / "policy.pt").write_bytes(b"half-copied")  # stage 3 never finished: not trusted
    assert not job.trained
    training.run_training(cfg, tmp_path, workers=1, log=lambda m: None)
    stages = [c[c.index("--stage") + 1] for c in calls if c[0] == "train"]
    assert stages == ["2", "3"] and all(c[c.index("--ablation") + 1] == "no-tactile" for c in calls if c[0] == "train")
    assert job.trained and set(job.finished_stages()) == {"1", "2", "3"}


def test_a_hand_placed_policy_counts_as_trained(tmp_path, calls):
    cfg = build_config(Request(protocol="heldout", preset="smoke", folds=("D",)), tmp_path)
    (job,) = training.jobs(cfg, tmp_path)
    job.out_dir.mkdir(parents=True)
    (job.out_dir / "policy.pt").write_bytes(b"mine")
    training.run_training(cfg, tmp_path, workers=1, log=lambda m: None)
    assert calls == []


def test_stage_arguments_round_trip_through_the_recipe_entry_point(tmp_path, monkeypatch):
    from grasptune_sdk.learn import recipe

    job = StageJob("2", tmp_path / "d", tmp_path / "o", "smoke", 3, "no-tactile", ("lemon", "plum"), (100, 175),
                   "sim-noisy")
    got = []
    monkeypatch.setattr(recipe, "run_stage", got.append)
    recipe.main(stage_args(job))
    assert got == [job]
