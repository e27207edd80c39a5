"""LeRobot export: a store written as a LeRobot dataset and read back by lerobot's own LeRobotDataset."""

import importlib.util

import numpy as np
import pytest

from grasptune_sdk.errors import MissingDependencyError


@pytest.mark.skipif(importlib.util.find_spec("lerobot") is not None, reason="lerobot is installed here")
def test_without_lerobot_the_export_says_what_to_install(tmp_path):
    from grasptune_sdk.learn.lerobot_export import export_lerobot

    with pytest.raises(MissingDependencyError, match=r"grasptune\[lerobot\]"):
        export_lerobot(tmp_path / "store", tmp_path / "out")


@pytest.mark.slow
def test_collect_export_and_read_back_with_lerobot_dataset(tmp_path):
    pytest.importorskip("lerobot")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from grasptune_sdk.collect import CollectConfig, collect
    from grasptune_sdk.learn.dataset import load_dataset
    from grasptune_sdk.learn.lerobot_export import export_lerobot, task_text

    store = tmp_path / "store"
    collect(CollectConfig(classes=("apple", "lemon"), per_class=1, tactile_shape=(100, 175)), store)
    result = export_lerobot(store, tmp_path / "lerobot")
    data = load_dataset(store, n_val_per_class=0)
    ds = LeRobotDataset("grasptune/demonstrations", root=tmp_path / "lerobot")
    assert ds.num_episodes == result.episodes == len(data.episodes) == 2
    assert ds.num_frames == len(ds) == result.frames == len(data.arrays)
    first = data.episodes[1]
    item = ds[first.start + 3]  # episode boundaries line up with the store's
    assert int(item["episode_index"]) == 1 and int(item["frame_index"]) == 3
    np.testing.assert_allclose(item["action"].numpy(), data.arrays.action[first.start + 3])
    np.testing.assert_allclose(item["observation.tactile_left_m"].numpy(),
                               data.arrays.tactile_left[first.start + 3].astype(np.float32))
    assert item["task"] == task_text(first.category) and tuple(item["observation.images.depth"].shape) == (3, 64, 64)
