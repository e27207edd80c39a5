"""report.md / report.html: the paper-shaped tables and plots from this run's numbers only."""

import base64

from grasptune_sdk.bench.config import EvalConfig, TrainSpec
from grasptune_sdk.bench.report import write_report
from grasptune_sdk.bench.summary import summarize


def rows(controller, outcomes, **fields):
    base = {"generator": "vgn", "category": "lemon", "occlusion": 0.0, "fold": "", "run_seed": 0}
    return [{**base, **fields, "seed": 1000 * fields.get("run_seed", 0) + i, "controller": controller,
             "admitted": True, "stable_hold": bool(o), "reason": "", "n_proposals": 3, "n_admitted": 2}
            for i, o in enumerate(outcomes)]


def test_heldout_report_with_seeds(tmp_path):
    data = []
    for seed in (0, 1):
        for fold, cat in (("A", "lemon"), ("B", "pear")):
            for occ in (0.0, 0.4):
                data += rows("raw", [1, 0, 0, 1], fold=fold, category=cat, occlusion=occ, run_seed=seed)
                data += rows("grasptune", [1, 1, 0, 1], fold=fold, category=cat, occlusion=occ, run_seed=seed)
    cfg = EvalConfig(protocol="heldout", generators=("vgn",), controllers=("raw", "grasptune"), classes=("lemon", "pear"),
                     occlusions=(0.0, 0.4), trials=4, seeds=(0, 1), folds={"A": ("lemon",), "B": ("pear",)},
                     train=TrainSpec("smoke", "/d"))
    s = summarize(data, list(cfg.controllers))
    s["run"] = {"notes": ["The paper ran this protocol on GraspNet proposals"],
                "training": {"fold_A/seed_0": {"1": {"wall_s": 60.0}, "2": {"wall_s": 30.0}, "3": {"wall_s": 90.0}}}}
    md = write_report(tmp_path, s, cfg, html_report=True).read_text()
    for title in ("Table I", "Table II", "Table IV", "Table V", "Training (measured"):
        assert title in md
    assert "| fold A | lemon |" in md and "75.0 [" in md and "+25.0 [" in md  # 3/4 vs 2/4 in every cell
    assert "2 seeds" in md and "GraspNet" in md and "| fold_A/seed_0 | 1.0 | 0.5 | 1.5 | 3.0 |" in md
    for png in ("success_by_occlusion.png", "success_by_class.png", "heldout_folds.png", "seeds.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG" and f"]({png})" in md
    html = (tmp_path / "report.html").read_text()
    embedded = html.split('src="data:image/png;base64,')[1].split('"')[0]
    assert base64.b64decode(embedded)[:4] == b"\x89PNG" and html.count("<img") == 4 and "<table>" in html


def test_ablation_report_has_table_iii_and_bar_chart(tmp_path):
    ctrls = ["raw", "grasptune:full", "grasptune:no-tactile", "grasptune:bc-ppo", "grasptune:no-pretraining"]
    data = []
    for c, k in zip(ctrls, (1, 3, 2, 2, 0)):
        data += rows(c, [1] * k + [0] * (4 - k))
    cfg = EvalConfig(protocol="ablation", generators=("vgn",), controllers=tuple(ctrls), classes=("lemon",), trials=4,
                     train=TrainSpec("smoke", "/d", ("full", "no-tactile", "bc-ppo", "no-pretraining")))
    md = write_report(tmp_path, summarize(data, ctrls), cfg).read_text()
    assert "Table III" in md and "| w/o policy-visible tactile observations | 50.0 [" in md
    # 0 of 4: a Wilson interval, not "0.0 [0.0, 0.0]", and the small-n mark on the rate and the difference
    assert "| w/o residual policy pretraining | 0.0 [0.0, 49.0] (n=4)\u2020 | -75.0 [" in md
    assert "\u2020 fewer than 10 admitted trials" in md
    assert (tmp_path / "ablation.png").exists() and not (tmp_path / "report.html").exists()
    assert "Table II:" not in md
