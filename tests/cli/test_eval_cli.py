"""`grasptune eval` end to end: JSON discipline, clean errors, and kill -9 then --resume."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

CMD = [sys.executable, "-m", "grasptune_cli"]
SMALL = ["eval", "--generator", "oracle", "--controllers", "raw,scripted", "--classes", "golf_ball,lemon",
         "--trials", "2", "--noise-mm", "6", "--tactile-res", "100x175", "--seed", "3"]


def run(args, env=None, **kw):
    env = env or dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(CMD + args, capture_output=True, text=True, env=env, timeout=600, **kw)


def outcomes(path):
    rows = [json.loads(l) for l in open(path)]
    return {(r["generator"], r["category"], r["occlusion"], r["seed"], r["controller"]):
            (r["stable_hold"], r.get("refinement_steps"), r["reason"]) for r in rows}


def test_json_is_one_document_and_files_written(tmp_path):
    (tmp_path / "unrelated.txt").write_text("keep me")
    res = run(SMALL + ["--out", str(tmp_path), "--json"])
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)  # stdout holds exactly one JSON document
    assert summary["proposals"]["trials"] == 4
    admitted = summary["proposals"]["trials_with_admitted"]
    assert admitted >= 1 and summary["controllers"]["raw"]["n"] == summary["controllers"]["scripted"]["n"] == admitted
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["comparisons"] == summary["comparisons"]
    rows = [json.loads(l) for l in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 8 and {"generator", "category", "occlusion", "seed", "controller", "stable_hold",
                               "reason"} <= set(rows[0])
    keys = [(r["generator"], r["category"], r["occlusion"], r["seed"], r["controller"]) for r in rows]
    assert len(set(keys)) == len(keys)
    seeds = {}
    for r in rows:  # the same trial has the same seed for every controller
        seeds.setdefault((r["category"], r["trial"]), set()).add(r["seed"])
    assert all(len(s) == 1 for s in seeds.values())
    assert (tmp_path / "unrelated.txt").read_text() == "keep me"
    assert (tmp_path / "report.md").exists() and (tmp_path / "success_by_class.png").exists()
    # a different run into the same directory is refused, with a message, not a traceback
    res = run(SMALL[:-2] + ["--seed", "4", "--out", str(tmp_path)])
    assert res.returncode != 0 and "different run" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("args, fragment", [
    (["--classes", "nosuch"], "classes"), (["--occlusion", "2"], "occlusion"), (["--trials", "0"], "trials"),
    (["--controllers", "raw,nosuch"], "no policy named 'nosuch'"), (["--tactile-res", "64x64"], "tactile_shape"),
    (["--protocol", "nosuch"], "protocol"), (["--preset", "huge"], "preset"), (["--seeds", "0,0"], "seeds"),
    (["--generator", "graspnet"], "propose_sim"), (["--protocol", "heldout", "--folds", "E"], "folds"),
])
def test_bad_input_is_one_line(tmp_path, args, fragment):
    res = run(["eval", "--out", str(tmp_path)] + args)
    assert res.returncode == 2 and fragment in res.stderr and "Traceback" not in res.stderr


def test_kill_then_resume_equals_uninterrupted(tmp_path):
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    assert run(SMALL + ["--out", str(ref)]).returncode == 0
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen(CMD + SMALL + ["--out", str(cut)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=env)
    results = cut / "results.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and (not results.exists() or results.read_text().count("\n") < 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with open(results, "a") as fh:
        fh.write('{"generator": "oracle", "categ')  # as if killed mid-write
    n_before = results.read_text().count("\n")
    assert 0 < n_before < 8
    res = run(["eval", "--resume", str(cut)])
    assert res.returncode == 0, res.stderr
    assert outcomes(results) == outcomes(ref / "results.jsonl")
    assert results.read_text().count("\n") == 8


def test_several_generators_and_seeds_in_one_run(tmp_path):
    args = ["eval", "--generator", "oracle,antipodal", "--controllers", "raw,scripted", "--classes", "golf_ball",
            "--trials", "1", "--occlusion", "0,0.2", "--seeds", "0,1", "--noise-mm", "6", "--tactile-res", "100x175",
            "--workers", "0", "--out", str(tmp_path), "--html", "--json"]
    res = run(args)
    assert res.returncode == 0, res.stderr
    s = json.loads(res.stdout)
    assert set(s["per_generator"]) == {"oracle", "antipodal"} and set(s["per_seed"]) == {"0", "1"}
    anti = s["per_generator"]["antipodal"]
    assert anti["proposals"]["trials"] == 4  # 2 levels x 2 seeds
    assert anti["controllers"]["raw"]["n"] == anti["proposals"]["trials_with_admitted"] >= 1
    assert set(s["per_generator"]["oracle"]["per_occlusion"]) == {"0.0", "0.2"}
    rows = [json.loads(l) for l in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 2 * 2 * 2 * 2
    props = {}
    for r in rows:  # one proposal per (generator, trial), shared by both controllers
        props.setdefault((r["generator"], r["run_seed"], r["occlusion"]), set()).add(json.dumps(r.get("proposal")))
    assert all(len(p) == 1 for p in props.values())
    scenes = {(r["run_seed"], r["occlusion"]): set() for r in rows}
    for r in rows:
        scenes[(r["run_seed"], r["occlusion"])].add(r["seed"])
    assert all(len(v) == 1 for v in scenes.values())  # both generators on the same episode seed
    assert "Table I" in (tmp_path / "report.md").read_text() and (tmp_path / "report.html").exists()
    assert "estimated" in res.stderr
    # the report is rebuilt from results.jsonl on resume, even with nothing left to run
    (tmp_path / "report.md").unlink()
    res = run(["eval", "--resume", str(tmp_path), "--json"])
    assert res.returncode == 0 and json.loads(res.stdout)["comparisons"] == s["comparisons"]
    assert (tmp_path / "report.md").exists()


@pytest.mark.slow
def test_ray_local_cluster_gives_the_local_outcomes(tmp_path):
    pytest.importorskip("ray")
    args = ["--generator", "oracle,antipodal", "--classes", "golf_ball,lemon", "--trials", "1", "--noise-mm", "8",
            "--tactile-res", "100x175"]
    assert run(["eval", *args, "--workers", "2", "--out", str(tmp_path / "local")]).returncode == 0
    res = run(["eval", *args, "--ray", "local", "--workers", "2", "--out", str(tmp_path / "ray")])
    assert res.returncode == 0, res.stderr
    a, b = outcomes(tmp_path / "local" / "results.jsonl"), outcomes(tmp_path / "ray" / "results.jsonl")
    assert len(a) == 8 and a == b


@pytest.mark.slow
def test_heldout_smoke_trains_per_fold_and_resumes_without_retraining(tmp_path):
    out = tmp_path / "ho"
    args = ["eval", "--protocol", "heldout", "--preset", "smoke", "--folds", "A,C", "--tactile-res", "100x175",
            "--workers", "2", "--out", str(out), "--json"]
    res = run(args)
    assert res.returncode == 0, res.stderr
    s = json.loads(res.stdout)
    assert set(s["per_fold"]) == {"A", "C"} and s["per_fold"]["A"]["classes"] == ["lemon"]
    assert s["controllers"]["grasptune"]["n"] == s["controllers"]["raw"]["n"] > 0
    assert s["proposals"]["errors"] == 0 and "GraspNet" in " ".join(s["run"]["notes"])
    rows = [json.loads(l) for l in (out / "results.jsonl").read_text().splitlines()]
    assert {r["checkpoint"] for r in rows if r["controller"] == "grasptune"} == {
        str(out.resolve() / "train" / f"fold_{f}" / "seed_0" / "policy.pt") for f in "AC"}
    manifest = json.loads((out / "demos" / "manifest.json").read_text())["collection"]
    assert len(manifest["classes"]) == 20  # one store over every class; the folds exclude theirs in training
    assert manifest["generators"] == ["oracle", "vgn"]  # the shipped policy's recipe (collect.RECIPE_GENERATORS)
    report = (out / "report.md").read_text()
    assert "Table II" in report and (out / "heldout_folds.png").exists()
    res = run(["eval", "--resume", str(out)])
    assert res.returncode == 0 and "training" not in res.stderr and "0 trials" in res.stderr
    assert (out / "results.jsonl").read_text().count("\n") == len(rows)


def test_tactile_option_selects_a_simulated_backend_and_refuses_others(tmp_path):
    args = ["eval", "--generator", "oracle", "--controllers", "scripted", "--classes", "lemon", "--trials", "1",
            "--tactile-res", "100x175", "--world", "ideal", "--workers", "0"]
    res = run(args + ["--tactile", "sim-noisy", "--out", str(tmp_path / "noisy"), "--json"])
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "noisy" / "run.json").read_text())["tactile"] == "sim-noisy"
    res = run(args + ["--tactile", "xense", "--out", str(tmp_path / "x")])
    assert res.returncode == 2 and res.stderr.strip().count("\n") == 0
    assert "tactile: got 'xense'" in res.stderr and "sim-indentation, sim-noisy" in res.stderr


def test_weights_reach_the_generator_and_a_bad_path_is_one_line(tmp_path):
    base = ["eval", "--generator", "vgn", "--controllers", "raw", "--classes", "lemon", "--trials", "1",
            "--tactile-res", "100x175", "--workers", "0"]
    res = run(base + ["--weights", str(tmp_path / "BAD_PATH"), "--out", str(tmp_path / "bad")])
    assert res.returncode == 2 and res.stderr.strip().count("\n") == 0, res.stderr
    assert f"weights: got '{tmp_path / 'BAD_PATH'}'" in res.stderr
    (tmp_path / "wrong.pth").write_bytes(b"not a checkpoint")  # exists, so only the worker's load can refuse it
    res = run(base + ["--weights", str(tmp_path / "wrong.pth"), "--out", str(tmp_path / "wrong")])
    assert res.returncode == 0, res.stderr
    (row,) = [json.loads(l) for l in (tmp_path / "wrong" / "results.jsonl").read_text().splitlines()]
    assert row["error"] and "wrong.pth" in row["reason"]  # the generator was built with these weights
    models = os.environ.get("GRASPTUNE_MODELS")
    if not models:
        pytest.skip("no models folder ($GRASPTUNE_MODELS)")
    res = run(base + ["--weights", os.path.join(models, "vgn", "vgn_conv.pth"), "--out", str(tmp_path / "ok")])
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "ok" / "run.json").read_text())["weights"].endswith("vgn_conv.pth")
