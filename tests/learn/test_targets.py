import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.learn.targets import TargetConfig, action_chunks, stage1_targets


def _episode():
    # N = 5, hand-picked areas (reference px) and peaks (m)
    return dict(
        area_left_px=np.array([0.0, 64.0, 128.0, 640.0, 640.0]),
        area_right_px=np.array([0.0, 0.0, 64.0, 64.0, 320.0]),
        peak_left_m=np.array([0.0, 1e-3, 2e-3, 1e-3, 0.0]),
        peak_right_m=np.array([0.0, 0.0, 5e-4, 6e-3, 1e-3]),
        soft_ready=np.array([0, 0, 1, 0, 1]),
        strict_ready=np.array([0, 0, 0, 1, 1]),
        action=np.arange(20, dtype=np.float32).reshape(5, 4) / 20.0,
    )


def test_targets_match_hand_computed_values():
    ep = _episode()
    t = stage1_targets(**ep, post_close_ready=True, config=TargetConfig(horizon=2, risk_scale_m=4e-3))
    # t' = [2, 3, 4, 4, 4]
    np.testing.assert_allclose(t.reg[:, 0], [2.0, 4.0, 4.0, 0.0, 0.0])  # 576/64 and 512/64 clip to 4
    np.testing.assert_allclose(t.reg[:, 1], [1.0, 1.0, 4.0, 4.0, 0.0])
    np.testing.assert_allclose(t.reg[:, 2], [1.0, 1.0, 4.0, 4.0, 0.0])  # weak = [0, 0, 64, 64, 320]
    # balance = [0, 1, 1/3, 576/704, 1/3]
    b = np.array([0.0, 1.0, 1 / 3, 576 / 704, 1 / 3])
    np.testing.assert_allclose(t.reg[:, 3], [b[2] - b[0], b[3] - b[1], b[4] - b[2], b[4] - b[3], 0.0], rtol=1e-6)
    # risk: max peak over [t, t'] / 4 mm, clipped to 1 (6 mm at step 3)
    np.testing.assert_allclose(t.reg[:, 4], [0.5, 1.0, 1.0, 1.0, 0.25])
    np.testing.assert_array_equal(t.ready[:, 0], [1, 0, 1, 1, 1])  # soft at t'
    np.testing.assert_array_equal(t.ready[:, 1], [0, 1, 1, 1, 1])  # strict at t'
    np.testing.assert_array_equal(t.ready[:, 2], [1, 1, 1, 1, 1])  # episode-level post-close


def test_action_chunk_repeats_last_action():
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    c = action_chunks(a, 4)
    assert c.shape == (3, 4, 4)
    np.testing.assert_array_equal(c[0], a[[0, 1, 2, 2]])
    np.testing.assert_array_equal(c[2], a[[2, 2, 2, 2]])


def test_post_close_false_and_single_step_episode():
    ep = {k: v[:1] for k, v in _episode().items()}
    t = stage1_targets(**ep, post_close_ready=False)
    assert t.reg.shape == (1, 5) and t.ready.shape == (1, 3) and t.action_chunk.shape == (1, 4, 4)
    np.testing.assert_array_equal(t.reg[0, :4], 0.0)  # t' = t
    assert t.ready[0, 2] == 0.0


def test_bad_lengths_are_rejected():
    ep = _episode()
    ep["peak_left_m"] = ep["peak_left_m"][:3]
    with pytest.raises(InvalidInputError, match="peak_left_m"):
        stage1_targets(**ep, post_close_ready=True)
