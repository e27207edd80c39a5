"""The no-contact tare: offset and noise never trigger readiness; real contacts still do; a clean sensor keeps
the paper's 0.1 mm criteria exactly."""

import numpy as np
import pytest

from grasptune_sdk import contact
from grasptune_sdk.contact import ContactTare, features

SHAPE = (200, 350)


def noisy(rng, offset_m=4e-5, pattern_sd_m=1e-5, noise_sd_m=3e-5, pattern=None):
    """A sensor frame with nothing touching: drift + a fixed pattern + fresh noise, clipped at zero."""
    base = offset_m + (pattern if pattern is not None else 0.0)
    return np.maximum(base + rng.normal(0, noise_sd_m, SHAPE), 0).astype(np.float32)


def with_patch(frame, depth_m=6e-4, rows=slice(80, 110), cols=slice(150, 190)):
    out = frame.copy()
    out[rows, cols] += depth_m
    return out


def test_clean_sensor_tare_is_zero_and_keeps_the_paper_threshold():
    zeros = np.zeros(SHAPE, np.float32)
    tare = ContactTare.from_maps([(zeros, zeros)] * 4)
    assert tare.threshold_m == contact.AREA_THRESHOLD_M and tare.noise_floor_m == 0.0
    m = np.zeros(SHAPE, np.float32)
    m[5, :9] = 1.01e-4
    left, right = tare.apply(m, m)
    assert np.array_equal(left, m) and contact.side_features(left, tare.threshold_m).area_px == 9


def test_untared_noise_counts_thousands_of_pixels_but_tared_noise_counts_none():
    rng = np.random.default_rng(0)
    pattern = [rng.normal(0, 1e-5, SHAPE) for _ in range(2)]
    frames = [(noisy(rng, pattern=pattern[0]), noisy(rng, pattern=pattern[1])) for _ in range(4)]
    tare = ContactTare.from_maps(frames)
    assert 1.5e-4 < tare.threshold_m < 4e-4  # about 2 x the 99.9th percentile of ~3.7e-5 m noise
    for _ in range(20):  # fresh frames, nothing touching
        left, right = noisy(rng, pattern=pattern[0]), noisy(rng, pattern=pattern[1])
        raw = features(left, right)  # the fixed 0.1 mm test without a tare
        tared = features(*tare.apply(left, right), tare.threshold_m)
        assert raw.total_px > 100
        assert tared.total_px <= 2
        assert not contact.strict_frame(tared) and not contact.soft_ready(tared, None)


def test_a_real_bilateral_contact_still_reaches_strict_readiness_after_the_tare():
    rng = np.random.default_rng(1)
    frames = [(noisy(rng), noisy(rng)) for _ in range(4)]
    tare = ContactTare.from_maps(frames)
    prev = None
    for _ in range(2):
        left, right = with_patch(noisy(rng)), with_patch(noisy(rng))
        f = features(*tare.apply(left, right), tare.threshold_m)
        assert f.weak_px >= contact.STRICT_MIN_PX
        ready = contact.strict_ready(f, prev)
        prev = f
    assert ready


def test_gain_and_dead_taxels_do_not_make_noise_look_like_contact():
    rng = np.random.default_rng(2)
    alive = rng.random(SHAPE) >= 0.02
    read = lambda: (noisy(rng) * 1.3 * alive).astype(np.float32)  # noqa: E731
    tare = ContactTare.from_maps([(read(), read()) for _ in range(4)])
    f = features(*tare.apply(read(), read()), tare.threshold_m)
    assert f.total_px <= 2


def test_tare_needs_a_frame():
    with pytest.raises(ValueError):
        ContactTare.from_maps([])


def test_a_contact_present_at_tare_time_is_not_tared_away():
    rng = np.random.default_rng(3)
    pressed = [(with_patch(noisy(rng)), noisy(rng)) for _ in range(4)]
    tare = ContactTare.from_maps(pressed)
    assert float(np.max(tare.left_m)) <= contact.AREA_THRESHOLD_M
    f = features(*tare.apply(with_patch(noisy(rng)), noisy(rng)), tare.threshold_m)
    assert f.left.area_px >= 1000 and f.right.area_px <= 2
