import json
import subprocess
import sys

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError, ResultsDirError
from grasptune_sdk.learn.dataset import EpisodeWriter, load_dataset
from grasptune_sdk.learn.synthetic import synthetic_episode


def _write(path, n_classes, per_class, n_steps=3, manifest=None):
    rng = np.random.default_rng(1)
    w = EpisodeWriter(path, manifest or {"seed": 1})
    for c in range(n_classes):
        for i in range(per_class):
            arrays, meta = synthetic_episode(rng, n_steps)
            w.write_episode(f"k{c}-{i:02d}", f"class{c}", arrays, meta)
    return w


def test_round_trip_targets_and_dtypes(tmp_path):
    rng = np.random.default_rng(0)
    arrays, meta = synthetic_episode(rng, 10)
    w = EpisodeWriter(tmp_path, {"generator": "test"})
    w.write_episode("ep-0", "apple", arrays, meta)
    assert w.completed_ids() == {"ep-0"}
    ds = load_dataset(tmp_path, n_val_per_class=2)
    a = ds.arrays
    assert len(a) == 10 and a.depth.dtype == np.float16 and a.state.dtype == np.float32
    np.testing.assert_allclose(a.tactile_left, arrays["tactile_left"], rtol=1e-3, atol=1e-7)
    np.testing.assert_array_equal(a.state, arrays["state"])
    np.testing.assert_array_equal(a.action_chunk[-1], np.repeat(arrays["action"][-1:], 4, axis=0))
    assert a.reg.shape == (10, 5) and a.ready.shape == (10, 3)
    assert ds.episodes[0].category == "apple" and ds.episodes[0].meta == meta
    assert len(ds.train_idx) == 10 and len(ds.val_idx) == 0  # one episode of a class stays in training
    assert not any("categ" in f for f in a.__dataclass_fields__)  # labels never reach the arrays


def test_resume_rejects_duplicates_and_other_configs(tmp_path):
    _write(tmp_path, 1, 2)
    (tmp_path / "episodes" / "half.h5.tmp").write_bytes(b"partial")
    w2 = EpisodeWriter(tmp_path, {"seed": 1})  # resume: same config
    assert w2.completed_ids() == {"k0-00", "k0-01"}
    assert not (tmp_path / "episodes" / "half.h5.tmp").exists()
    arrays, meta = synthetic_episode(np.random.default_rng(0), 3)
    with pytest.raises(InvalidInputError, match="episode_id"):
        w2.write_episode("k0-00", "class0", arrays, meta)
    with pytest.raises(InvalidInputError, match="episode_id"):
        w2.write_episode("../escape", "class0", arrays, meta)
    with pytest.raises(ResultsDirError):
        EpisodeWriter(tmp_path, {"seed": 2})
    assert json.loads((tmp_path / "manifest.json").read_text())["collection"] == {"seed": 1}


def test_bad_arrays_name_the_field(tmp_path):
    w = EpisodeWriter(tmp_path, {})
    arrays, meta = synthetic_episode(np.random.default_rng(0), 4)
    bad = dict(arrays, state=arrays["state"][:, :10])
    with pytest.raises(InvalidInputError, match="state"):
        w.write_episode("a", "c", bad, meta)
    bad = dict(arrays)
    del bad["peak_left_m"]
    with pytest.raises(InvalidInputError, match="peak_left_m"):
        w.write_episode("a", "c", bad, meta)
    with pytest.raises(InvalidInputError, match="post_close_ready"):
        w.write_episode("a", "c", arrays, {})
    assert w.completed_ids() == set()


def test_class_stratified_split_and_exclusion(tmp_path):
    _write(tmp_path, 3, 20, n_steps=2)
    ds = load_dataset(tmp_path, split_seed=0)
    train, val = ds.split_ids("train"), ds.split_ids("val")
    for c in range(3):
        assert sum(e.startswith(f"k{c}-") for e in val) == 2
        assert sum(e.startswith(f"k{c}-") for e in train) == 18
    assert not set(train) & set(val)
    assert len(ds.train_idx) == 54 * 2 and len(ds.val_idx) == 6 * 2
    assert load_dataset(tmp_path, split_seed=0).split_ids("val") == val  # deterministic
    held = load_dataset(tmp_path, exclude_classes=("class1",))
    assert {e.category for e in held.episodes} == {"class0", "class2"} and len(held.arrays) == 80


def test_collection_side_modules_do_not_import_torch():
    code = ("import sys, grasptune_sdk.learn.dataset, grasptune_sdk.learn.reward, grasptune_sdk.learn.ablations; "
            "sys.exit('torch' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
