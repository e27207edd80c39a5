"""Replays: a benchmark trial re-simulated through the bench's own runner with a recorder on the Refiner."""

import json
import os
import shutil

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from grasptune_sdk.bench import protocol  # noqa: E402
from grasptune_sdk.bench.config import EvalConfig  # noqa: E402
from grasptune_sdk.bench.evaluate import Execution  # noqa: E402
from grasptune_sdk.bench.results import ResultsStore  # noqa: E402
from grasptune_sdk.errors import InvalidInputError  # noqa: E402
from grasptune_sdk.replay.trial import RunRows, replay_trial, trial_key  # noqa: E402

# 40 mm / 20 deg oracle error: the raw controller drops this strawberry (seeded, so every run does)
CONFIG = EvalConfig(classes=("strawberry",), trials=1, controllers=("raw", "scripted"), noise_mm=40.0, noise_deg=20.0,
                    tactile_shape=(100, 175))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    store = ResultsStore(d)
    store.open_run(CONFIG.to_json(), resume=False)
    protocol.run(CONFIG, store, Execution(workers=0), log=lambda m: None)
    return d


def test_keys_name_trials_and_bad_keys_say_what_exists(run_dir):
    run = RunRows.load(run_dir)
    assert trial_key(run.rows[0]) == "oracle/strawberry/0/0"
    assert run.find("strawberry/0/0", "raw")["controller"] == "raw"
    assert run.find("oracle/strawberry/0/0")["controller"] == "raw"  # default: the first failing controller
    with pytest.raises(InvalidInputError, match="oracle/strawberry/0/0"):
        run.find("apple/0/0")
    with pytest.raises(InvalidInputError, match="controller"):
        run.find("strawberry/0/0", "grasptune")


def test_recording_every_tick_leaves_the_physics_unchanged(run_dir, tmp_path):
    # every tick captured (tactile read, depth, poses): the refining episode still ends exactly as recorded
    result = replay_trial(run_dir, "strawberry/0/0", tmp_path / "x.mp4", "scripted", every=1, video=False,
                          rerun=False)
    assert result.matches, result.mismatches
    assert result.replayed["final_residual"] == result.recorded["final_residual"]
    assert result.frames >= result.replayed["refinement_steps"] > 0 and not result.files


def test_replay_writes_an_mp4_and_an_rrd_with_every_frame(run_dir, tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    pytest.importorskip("rerun")
    result = replay_trial(run_dir, "strawberry/0/0", tmp_path / "fail.mp4", "raw", every=25, scene_size=(160, 120))
    assert result.matches and result.recorded["stable_hold"] is False
    reader = imageio.get_reader(result.files["mp4"])
    assert reader.count_frames() == result.frames and reader.get_data(0).shape == (560, 960, 3)
    from rerun import dataframe

    table = dataframe.load_recording(str(result.files["rrd"])).view(index="tick", contents="/**").select().read_all()
    assert table.num_rows == result.frames and "/residual/dx_mm:Scalars:scalars" in table.column_names


def test_cli_says_so_when_the_replay_does_not_match(run_dir, tmp_path):
    from grasptune_cli.main import app

    forged = tmp_path / "forged"
    shutil.copytree(run_dir, forged)
    rows = [json.loads(line) for line in (forged / "results.jsonl").read_text().splitlines()]
    for r in rows:
        if r["controller"] == "raw":
            r["stable_hold"], r["reason"] = True, "held (edited by hand)"
    (forged / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    res = CliRunner().invoke(app, ["replay", str(forged), "--trial", "strawberry/0/0", "--controller", "raw",
                                   "--out", str(tmp_path / "r.mp4"), "--no-video", "--no-rerun"])
    assert res.exit_code == 3 and "does NOT match" in res.output and "stable_hold" in res.output
    listed = CliRunner().invoke(app, ["replay", str(run_dir), "--list"])
    assert listed.exit_code == 0 and "oracle/strawberry/0/0  raw" in listed.output
