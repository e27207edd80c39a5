"""Shared fixtures: one thread, tiny model sizes, a small synthetic demonstration store."""

from __future__ import annotations

import pytest
import torch

from grasptune_sdk.learn.encoder import EncoderConfig
from grasptune_sdk.learn.synthetic import synthetic_store

TINY = EncoderConfig(d_model=32, z_dim=64, patch=16, heads=2)


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)
    torch.manual_seed(0)


@pytest.fixture(scope="session")
def tiny_store(tmp_path_factory):
    """3 classes x 4 episodes x 24 steps; the split holds out 2 episodes per class."""
    path = tmp_path_factory.mktemp("store")
    synthetic_store(path, n_classes=3, per_class=4, n_steps=24, seed=0)
    return path
