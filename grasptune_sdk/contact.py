"""Contact features from the two fingertip indentation maps: the paper's "Contact criteria".

All pixel thresholds are stated for the paper's 200 x 350 sensing maps (0.1 mm pitch on a 20 x 35 mm pad).
At another resolution every pixel count scales with the pixel area (at 100 x 175 a threshold is a quarter),
so features report areas in **reference pixels** (200 x 350 equivalents): ``area_ref_px = count * scale``.

* area ``S``: pixels with indentation above 0.1 mm (or a backend's own ``area_threshold_m`` on hardware);
* balance ``B = |S_L - S_R| / (S_L + S_R)``, zero at zero total area;
* strict readiness: both areas >= 60 px and ``B <= 0.90`` for two consecutive frames;
* soft readiness: stronger side >= 80 px, weaker side >= 20 px, peak indentation >= 0.5 mm, and either
  ``B <= 0.92`` or a 20 px increase in total or weaker-side area relative to the preceding history entry;
* post-close readiness: ``min(S_L, S_R) >= 60`` px and ``B <= 0.72``.
Positive bilateral area is required for every readiness test.

A real sensor reads neither zero nor the same everywhere when nothing touches it (offset drift, fixed-pattern
and per-frame noise). :class:`ContactTare` is the no-contact baseline taken at the start of each episode: maps
are compared against it, and the area threshold rises above the 0.1 mm floor to clear the measured noise
(``TARE_FACTOR`` times its 99.9th percentile, as the Xense calibration does). On a clean sensor the baseline is
zero and the threshold stays 0.1 mm, so the paper's criteria keep their meaning.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

REF_SHAPE = (200, 350)
AREA_THRESHOLD_M = 1e-4
STRICT_MIN_PX = 60.0
STRICT_MAX_BALANCE = 0.90
SOFT_STRONG_MIN_PX = 80.0
SOFT_WEAK_MIN_PX = 20.0
SOFT_MIN_PEAK_M = 5e-4
SOFT_MAX_BALANCE = 0.92
SOFT_INCREASE_PX = 20.0
POST_MIN_PX = 60.0
POST_MAX_BALANCE = 0.72
TARE_FACTOR = 2.0
TARE_QUANTILE = 0.999


def pixel_scale(shape: tuple[int, int]) -> float:
    """Reference pixels per native pixel: (200 * 350) / (rows * cols)."""
    return (REF_SHAPE[0] * REF_SHAPE[1]) / float(shape[0] * shape[1])


@dataclass(frozen=True)
class SideFeatures:
    """One finger: area in reference pixels, centroid in [-1, 1] (row ~ TCP +x, col ~ TCP +z), peak in metres."""

    area_px: float
    centroid_row: float
    centroid_col: float
    peak_m: float


@dataclass(frozen=True)
class ContactFeatures:
    """Bilateral contact state at one tick (see the module docstring for the definitions)."""

    left: SideFeatures
    right: SideFeatures
    balance: float

    @property
    def total_px(self) -> float:
        return self.left.area_px + self.right.area_px

    @property
    def weak_px(self) -> float:
        return min(self.left.area_px, self.right.area_px)

    @property
    def strong_px(self) -> float:
        return max(self.left.area_px, self.right.area_px)

    @property
    def peak_m(self) -> float:
        return max(self.left.peak_m, self.right.peak_m)

    @property
    def bilateral(self) -> bool:
        return self.left.area_px > 0 and self.right.area_px > 0


def side_features(map_m: np.ndarray, threshold_m: float = AREA_THRESHOLD_M) -> SideFeatures:
    """Area (reference px), centroid and peak of one finger's indentation map."""
    m = np.asarray(map_m, dtype=np.float32)
    mask = m > threshold_m
    count = int(mask.sum())
    peak = float(m.max()) if m.size else 0.0
    if count == 0:
        return SideFeatures(0.0, 0.0, 0.0, max(peak, 0.0))
    rows, cols = np.nonzero(mask)
    w = m[rows, cols]
    r = float((rows * w).sum() / w.sum())
    c = float((cols * w).sum() / w.sum())
    # centroid normalised so the pad centre is 0 and the pad edges are -1 / +1
    r_n = 2.0 * (r + 0.5) / m.shape[0] - 1.0
    c_n = 2.0 * (c + 0.5) / m.shape[1] - 1.0
    return SideFeatures(count * pixel_scale(m.shape), r_n, c_n, peak)


def balance(area_left_px: float, area_right_px: float) -> float:
    """``|S_L - S_R| / (S_L + S_R)``, zero when there is no contact at all."""
    total = area_left_px + area_right_px
    return 0.0 if total <= 0 else abs(area_left_px - area_right_px) / total


def features(left_m: np.ndarray, right_m: np.ndarray, threshold_m: float = AREA_THRESHOLD_M) -> ContactFeatures:
    """Contact features of both fingers at one tick."""
    lf, rf = side_features(left_m, threshold_m), side_features(right_m, threshold_m)
    return ContactFeatures(lf, rf, balance(lf.area_px, rf.area_px))


def strict_frame(f: ContactFeatures) -> bool:
    """One frame of strict readiness (the paper requires two consecutive ones)."""
    return f.bilateral and f.weak_px >= STRICT_MIN_PX and f.balance <= STRICT_MAX_BALANCE


def strict_ready(current: ContactFeatures, previous: ContactFeatures | None) -> bool:
    """Strict readiness: both areas >= 60 px and B <= 0.90 on this frame and the one before."""
    return previous is not None and strict_frame(current) and strict_frame(previous)


def soft_ready(current: ContactFeatures, previous: ContactFeatures | None) -> bool:
    """Soft readiness (see module docstring); ``previous`` is the preceding history entry."""
    if not current.bilateral:
        return False
    if current.strong_px < SOFT_STRONG_MIN_PX or current.weak_px < SOFT_WEAK_MIN_PX:
        return False
    if current.peak_m < SOFT_MIN_PEAK_M:
        return False
    if current.balance <= SOFT_MAX_BALANCE:
        return True
    if previous is None:
        return False
    return (current.total_px - previous.total_px >= SOFT_INCREASE_PX
            or current.weak_px - previous.weak_px >= SOFT_INCREASE_PX)


def post_close_ready(f: ContactFeatures) -> bool:
    """Post-close readiness: ``min(S_L, S_R) >= 60`` px and ``B <= 0.72``, with bilateral contact."""
    return f.bilateral and f.weak_px >= POST_MIN_PX and f.balance <= POST_MAX_BALANCE


def post_close_quality(f: ContactFeatures) -> float:
    """A [0, 1] score of post-close contact from weaker-side area and balance (reward shaping)."""
    if not f.bilateral:
        return 0.0
    return float(min(f.weak_px / (2 * POST_MIN_PX), 1.0) * (1.0 - f.balance))


@dataclass(frozen=True)
class ContactTare:
    """Per-taxel no-contact baseline of both maps (metres) and the area threshold that clears their noise.

    ``noise_floor_m`` is the 99.9th percentile of ``|frame - baseline|`` over the frames not used for the
    baseline; ``threshold_m = max(floor_threshold_m, TARE_FACTOR * noise_floor_m)``. The baseline is capped at
    ``floor_threshold_m`` per taxel: a tare removes drift, never a contact that was already there when it was
    taken (a pad still pressed at the pre-grasp keeps reading as contact).
    """

    left_m: np.ndarray | float
    right_m: np.ndarray | float
    threshold_m: float
    noise_floor_m: float

    @classmethod
    def untared(cls, threshold_m: float = AREA_THRESHOLD_M) -> "ContactTare":
        """No baseline (zero) and ``threshold_m``: maps are taken as they come."""
        return cls(0.0, 0.0, float(threshold_m), 0.0)

    @classmethod
    def from_maps(cls, maps: Sequence[tuple[np.ndarray, np.ndarray]],
                  floor_threshold_m: float = AREA_THRESHOLD_M) -> "ContactTare":
        """A tare from (left, right) map pairs read with nothing touching; the first half builds the baseline,
        the second half measures the noise (a single pair gives a baseline with an unmeasured floor)."""
        if not maps:
            raise ValueError("a tare needs at least one frame")
        half = max(1, len(maps) // 2)
        mean = [np.mean([np.asarray(p[s], dtype=np.float32) for p in maps[:half]], axis=0) for s in (0, 1)]
        rest = maps[half:]
        floor = 0.0
        if rest:  # the noise: how far later reads stray from the mean (a steady press does not stray)
            dev = np.concatenate([np.abs(np.asarray(p[s], dtype=np.float32) - mean[s]).ravel()
                                  for p in rest for s in (0, 1)])
            floor = float(np.quantile(dev, TARE_QUANTILE))
        threshold = max(float(floor_threshold_m), TARE_FACTOR * floor)
        cap = np.float32(floor_threshold_m)
        return cls(np.minimum(mean[0], cap), np.minimum(mean[1], cap), threshold, floor)

    def apply(self, left_m: np.ndarray, right_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both maps against the baseline, never below zero (metres of indentation above the no-contact read)."""
        return (np.maximum(np.asarray(left_m, dtype=np.float32) - self.left_m, 0.0),
                np.maximum(np.asarray(right_m, dtype=np.float32) - self.right_m, 0.0))
