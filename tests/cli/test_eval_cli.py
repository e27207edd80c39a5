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


def run(args, **kw):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(CMD + args, capture_output=True, text=True, env=env, timeout=600, **kw)


def outcomes(path):
    rows = [json.loads(l) for l in open(path)]
    return {(r["category"], r["occlusion"], r["seed"], r["controller"]): (r["stable_hold"], r.get("refinement_steps"))
            for r in rows}


def test_json_is_one_document_and_files_written(tmp_path):
    (tmp_path / "unrelated.txt").write_text("keep me")
    res = run(SMALL + ["--out", str(tmp_path), "--json"])
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)  # stdout holds exactly one JSON document
    assert summary["controllers"]["raw"]["n"] == 4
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
