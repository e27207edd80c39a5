"""Contact criteria on hand-made maps (paper, Deployment: "Contact criteria")."""

import numpy as np
import pytest

from grasptune_sdk import contact
from grasptune_sdk.contact import ContactFeatures, features, pixel_scale


def blob(shape=(200, 350), n_px=0, depth_m=3e-4, row0=90, col0=160):
    """A map with exactly ``n_px`` pixels at ``depth_m`` in a compact block starting at (row0, col0)."""
    m = np.zeros(shape, np.float32)
    cols = max(1, int(np.ceil(np.sqrt(n_px))))
    idx = np.arange(n_px)
    m[row0 + idx // cols, col0 + idx % cols] = depth_m
    return m


def test_area_counts_pixels_above_0_1_mm_only():
    m = np.zeros((200, 350), np.float32)
    m[0, :10] = 1.0e-4  # exactly at the threshold: not counted (strictly above)
    m[1, :7] = 1.01e-4
    assert contact.side_features(m).area_px == 7


def test_area_scales_with_pixel_area_at_lower_resolution():
    assert pixel_scale((100, 175)) == pytest.approx(4.0)
    m = blob((100, 175), n_px=15, row0=40, col0=80)
    assert contact.side_features(m).area_px == pytest.approx(60.0)


def test_balance_and_zero_total():
    assert contact.balance(0, 0) == 0.0
    assert contact.balance(100, 0) == 1.0
    assert contact.balance(75, 25) == pytest.approx(0.5)


def test_centroid_sign_follows_rows_and_columns():
    m = blob(n_px=100, row0=150, col0=300)  # +x (high rows), toward fingertip (high cols)
    s = contact.side_features(m)
    assert s.centroid_row > 0.4 and s.centroid_col > 0.6
    assert s.peak_m == pytest.approx(3e-4)


def pair(nl, nr, dl=3e-4, dr=3e-4):
    return features(blob(n_px=nl, depth_m=dl), blob(n_px=nr, depth_m=dr))


def test_strict_needs_two_consecutive_frames():
    f = pair(60, 60)
    assert contact.strict_frame(f)
    assert not contact.strict_ready(f, None)
    assert contact.strict_ready(f, pair(61, 70))
    assert not contact.strict_ready(f, pair(59, 70))  # previous frame one pixel short


def test_strict_balance_limit():
    # 60 vs 1140: B = 0.9 exactly is allowed, above is not
    assert contact.strict_frame(pair(60, 1140))
    assert not contact.strict_frame(pair(60, 1200))


def test_soft_readiness_thresholds():
    assert contact.soft_ready(pair(80, 20, 6e-4, 6e-4), None)  # B = 0.6
    assert not contact.soft_ready(pair(79, 20, 6e-4, 6e-4), None)  # stronger side short
    assert not contact.soft_ready(pair(80, 19, 6e-4, 6e-4), None)  # weaker side short
    assert not contact.soft_ready(pair(80, 20, 4.9e-4, 4.9e-4), None)  # peak below 0.5 mm


def test_soft_readiness_imbalanced_needs_growth():
    cur = pair(600, 20, 6e-4, 6e-4)  # B = 0.935 > 0.92
    assert not contact.soft_ready(cur, None)
    assert not contact.soft_ready(cur, pair(590, 15, 6e-4, 6e-4))  # +15 total, +5 weak
    assert contact.soft_ready(cur, pair(580, 20, 6e-4, 6e-4))  # +20 total
    assert contact.soft_ready(pair(800, 40, 6e-4, 6e-4), pair(830, 20, 6e-4, 6e-4))  # weak +20


def test_post_close_readiness():
    assert contact.post_close_ready(pair(60, 368))  # B = 0.7196 <= 0.72
    assert not contact.post_close_ready(pair(60, 370))  # B = 0.7209 > 0.72
    assert not contact.post_close_ready(pair(59, 59))
    assert not contact.post_close_ready(pair(0, 0))


def test_unilateral_never_ready():
    f = pair(500, 0, 1e-3, 0)
    assert not f.bilateral
    assert not contact.soft_ready(f, pair(100, 0))
    assert not contact.strict_ready(f, f)
    assert contact.post_close_quality(f) == 0.0
    assert isinstance(f, ContactFeatures)
