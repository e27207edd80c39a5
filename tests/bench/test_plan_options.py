"""Plans over generators, seeds and folds; presets; controller bindings; pending work on resume."""

import json

import pytest

from grasptune_sdk.bench.config import EvalConfig, TrainSpec
from grasptune_sdk.bench.evaluate import pending
from grasptune_sdk.bench.options import Request, build_config
from grasptune_sdk.bench.plan import HELDOUT_FOLDS, bind, episode_seed, plan
from grasptune_sdk.bench.presets import estimate_eval_seconds, measured_trial_seconds
from grasptune_sdk.bench.results import ResultsStore
from grasptune_sdk.bench.training import jobs
from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.sim import CATEGORIES


def test_folds_are_the_papers_disjoint_partition():
    members = [c for f in HELDOUT_FOLDS.values() for c in f]
    assert len(members) == 20 and set(members) == set(CATEGORIES)
    assert HELDOUT_FOLDS["A"] == ("lemon", "plum", "peach", "softball", "rubiks_cube")


def test_generators_share_scenes_and_seeds_are_replicates():
    cfg = EvalConfig(generators=("vgn", "oracle"), classes=("apple",), occlusions=(0.0, 0.2), trials=2, seeds=(0, 1))
    trials = plan(cfg)
    assert len(trials) == 2 * 2 * 2 * 2 and len({t.key for t in trials}) == len(trials)
    by_gen = {g: {(t.run_seed, t.occlusion, t.index): t.seed for t in trials if t.generator == g} for g in cfg.generators}
    assert by_gen["vgn"] == by_gen["oracle"]  # every generator sees the same episode seeds
    assert {t.seed for t in trials if t.run_seed == 0}.isdisjoint({t.seed for t in trials if t.run_seed == 1})


@pytest.mark.parametrize("preset, protocol, per_gen", [("paper", "main", 6000), ("reduced", "main", 300),
                                                       ("paper", "ablation", 1200), ("smoke", "main", 2)])
def test_preset_sizes(tmp_path, preset, protocol, per_gen):
    cfg = build_config(Request(protocol=protocol, preset=preset, generators=("vgn", "oracle")), tmp_path)
    assert len([t for t in plan(cfg) if t.generator == "vgn"]) == per_gen


def test_heldout_paper_preset_is_300_trials_per_fold_and_trains_without_the_fold(tmp_path):
    cfg = build_config(Request(protocol="heldout", preset="paper"), tmp_path)
    assert cfg.generators == ("vgn",) and cfg.controllers == ("raw", "grasptune") and cfg.train.preset == "paper"
    trials = plan(cfg)
    assert all(sum(t.fold == f for t in trials) == 300 for f in "ABCD")
    assert all(t.category in HELDOUT_FOLDS[t.fold] for t in trials)
    js = jobs(cfg, tmp_path)
    assert [j.name for j in js] == ["fold_A", "fold_B", "fold_C", "fold_D"]
    assert js[1].exclude_classes == HELDOUT_FOLDS["B"] and js[1].out_dir == tmp_path / "train" / "fold_B" / "seed_0"
    b = bind(cfg, tmp_path, "C", 0)
    assert b["raw"].checkpoint is None and b["grasptune"].checkpoint.endswith("fold_C/seed_0/policy.pt")


def test_explicit_sizes_override_the_preset_and_smoke_heldout(tmp_path):
    cfg = build_config(Request(protocol="heldout", preset="smoke", folds=("B",), trials=3, seeds=(0, 1)), tmp_path)
    assert cfg.folds == {"B": ("foam_brick",)} and cfg.trials == 3 and cfg.train.preset == "smoke"
    assert len(jobs(cfg, tmp_path)) == 2  # one policy per (fold, seed)
    cfg = build_config(Request(protocol="heldout", classes=("pear", "lemon")), tmp_path)
    assert cfg.folds == {"A": ("lemon",), "B": ("pear",)}


def test_ablation_labels_and_jobs(tmp_path):
    cfg = build_config(Request(protocol="ablation", preset="smoke", ablations=("full", "no-tactile")), tmp_path)
    assert cfg.controllers == ("raw", "grasptune:full", "grasptune:no-tactile")
    assert [(j.name, j.ablation) for j in jobs(cfg, tmp_path)] == [("full", "full"), ("no-tactile", "no-tactile")]
    b = bind(cfg, tmp_path, "", 0)
    assert b["grasptune:no-tactile"].policy == "grasptune" and "no-tactile/seed_0" in b["grasptune:no-tactile"].checkpoint
    with pytest.raises(InvalidInputError, match="ablations"):
        build_config(Request(protocol="ablation", ablations=("nosuch",)), tmp_path)
    with pytest.raises(InvalidInputError, match="controllers"):
        build_config(Request(controllers=("grasptune:full",)), tmp_path)


def test_main_checkpoint_template_per_seed(tmp_path):
    cfg = EvalConfig(classes=("apple",), controllers=("raw", "grasptune"), checkpoint="/ck/s{seed}.pt", seeds=(3,))
    assert bind(cfg, tmp_path, "", 3)["grasptune"].checkpoint == "/ck/s3.pt"


def test_config_round_trip_and_legacy_run_json():
    cfg = EvalConfig(protocol="heldout", classes=("lemon",), folds={"A": ("lemon",)},
                     train=TrainSpec("smoke", "/d"), generators=("vgn",), seeds=(0, 1))
    assert EvalConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    legacy = {"generator": "oracle", "controllers": ["raw"], "classes": ["apple"], "occlusions": [0.0], "trials": 2,
              "seed": 7, "noise_mm": 0.0, "noise_deg": 0.0, "tactile_shape": [200, 350], "grip_force_n": 10.0,
              "objects_dir": None, "weights": None, "checkpoint": None, "extra": {}}
    old = EvalConfig.from_json(legacy)
    assert old.generators == ("oracle",) and old.seeds == (7,) and old.protocol == "main"


def row(trial, controller, **kw):
    return {"generator": trial.generator, "category": trial.category, "occlusion": trial.occlusion, "seed": trial.seed,
            "trial": trial.index, "controller": controller, "run_seed": trial.run_seed, "fold": trial.fold, **kw}


def test_pending_skips_done_and_reuses_the_recorded_proposal(tmp_path):
    cfg = EvalConfig(classes=("apple",), trials=3, controllers=("raw", "scripted"))
    store = ResultsStore(tmp_path)
    store.open_run(cfg.to_json(), resume=False)
    t0, t1, t2 = plan(cfg)
    prop = {"pose": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "width_m": 0.05, "score": 1.0, "source": "x"}
    store.append([row(t0, "raw", admitted=True, proposal=prop), row(t0, "scripted", admitted=True, proposal=prop)])
    store.append([row(t1, "raw", admitted=True, proposal=prop, n_proposals=4)])
    store.append([row(t2, "raw", admitted=False, error=True, reason="error in proposal: boom")])
    todo = {t.index: (missing, rec) for t, missing, rec in pending(cfg, store)}
    assert set(todo) == {1, 2}
    assert todo[1][0] == ["scripted"] and todo[1][1].proposal == prop and todo[1][1].n_proposals == 4
    assert todo[2] == (["scripted"], None)  # the proposal step failed: ask the generator again


def test_legacy_rows_count_as_done(tmp_path):
    cfg = EvalConfig(classes=("apple",), trials=1, controllers=("raw",), seeds=(5,))
    store = ResultsStore(tmp_path)
    store.open_run(cfg.to_json(), resume=False)
    (t,) = plan(cfg)
    r = row(t, "raw", admitted=True)
    del r["run_seed"], r["fold"]
    store.append([r])
    assert pending(cfg, store) == [] and t.seed == episode_seed(5, "apple", 0.0, 0)


def test_estimate_uses_measured_trial_times_when_there_are_some():
    cfg = EvalConfig(generators=("vgn",), classes=("apple",), trials=4, controllers=("raw", "scripted"))
    tasks = [(t, ["raw", "scripted"], None) for t in plan(cfg)]
    const, src = estimate_eval_seconds(tasks, (200, 350), 1)
    assert src == "documented constants" and const > 4 * 0.9
    rows = [row(tasks[0][0], c, trial_wall_s=10.0) for c in ("raw", "scripted")]
    est, src = estimate_eval_seconds(tasks, (200, 350), 2, measured_trial_seconds(rows))
    assert "measured" in src and est == pytest.approx(4 * 10.0 / 2 + 5.0)


def test_training_scenes_never_equal_evaluation_scenes():
    from grasptune_sdk.bench.plan import episode_seed, training_seed
    from grasptune_sdk.sim.catalogue import CATEGORIES

    cats = list(CATEGORIES)[:5]
    evaluation = {episode_seed(b, c, o, i) for b in range(3) for c in cats for o in (0.0, 0.2, 0.4) for i in range(50)}
    training = {training_seed(b, c, i, s) for b in range(3) for c in cats for i in range(400) for s in (0, 1)}
    assert len(training) > 0.99 * 3 * 5 * 400 * 2 and not (evaluation & training)
    assert min(training) >= 2**31 > max(evaluation)


def test_the_plan_runs_class_by_class_with_a_scenes_generators_back_to_back():
    cfg = EvalConfig(generators=("vgn", "oracle"), classes=("apple", "banana"), occlusions=(0.0, 0.4), trials=2)
    trials = plan(cfg)
    assert [t.category for t in trials] == ["apple"] * 8 + ["banana"] * 8
    for a, b in zip(trials[::2], trials[1::2]):  # one scene, every generator, consecutively
        assert (a.generator, b.generator) == ("vgn", "oracle")
        assert (a.category, a.occlusion, a.index, a.seed) == (b.category, b.occlusion, b.index, b.seed)
