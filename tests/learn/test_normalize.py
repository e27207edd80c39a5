import numpy as np
import pytest
import torch

from grasptune_sdk.learn.normalize import InputNormalizer
from grasptune_sdk.observation import STATE_DIM


def test_fit_and_apply():
    rng = np.random.default_rng(0)
    tl = np.zeros((50, 64, 64), np.float16)
    tl[:, 10:20, 10:20] = 2e-3
    state = rng.normal(3.0, 2.0, (500, STATE_DIM)).astype(np.float32)
    state[:, 17] = 0.0  # a flag never set in training
    history = rng.normal(0.0, 0.5, (500, 3, 12)).astype(np.float32)
    depth = rng.normal(0.25, 0.01, (50, 64, 64)).astype(np.float32)
    n = InputNormalizer().fit(depth, tl, np.zeros_like(tl), state, history)
    assert float(n.tactile_scale) == pytest.approx(2e-3, rel=1e-3)
    assert float(n.depth_mean) == pytest.approx(0.25, abs=1e-3)
    assert float(n.state_std[17]) == 1.0 and float(n.state_std[0]) == pytest.approx(2.0, rel=0.1)
    t = torch.zeros(1, 64, 64)
    t[0, 0, 0] = 1.0  # 500x the training scale: clipped
    out = n.tactile(t)
    assert out[0, 0, 1] == 0.0 and out[0, 0, 0] == 10.0  # no contact stays exactly 0
    x = n.state(torch.from_numpy(state))
    assert abs(float(x[:, 0].mean())) < 0.05 and abs(float(x[:, 0].std()) - 1) < 0.05
    assert n.history(torch.from_numpy(history)).shape == (500, 3, 12)
