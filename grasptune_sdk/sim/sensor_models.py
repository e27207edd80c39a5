"""Sensor imperfections of a realistic world: depth-camera noise and a tactile sensor's drift, noise and dead
taxels. Pure functions of an image and a generator, so a trial's seed fixes every noisy pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..world_config import DepthNoise, TactileImperfection


def apply_depth_noise(depth_m: np.ndarray, noise: DepthNoise, rng: np.random.Generator) -> np.ndarray:
    """A noisy copy of a (H, W) metric depth image (0 = no return stays 0), Dex-Net's "dex" model."""
    out = np.asarray(depth_m, dtype=np.float32).copy()
    valid = out > 0
    out *= np.float32(rng.gamma(noise.gamma_shape, noise.gamma_scale))
    if rng.random() < noise.gp_prob:
        h, w = out.shape
        small = rng.normal(0.0, noise.gp_sigma_m, (max(1, h // noise.gp_rescale), max(1, w // noise.gp_rescale)))
        field = cv2.resize(small.astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
        out[valid] += field[valid]
    if noise.dropout > 0:
        out[rng.random(out.shape) < noise.dropout] = 0.0
    out[~valid] = 0.0
    np.maximum(out, 0.0, out=out)
    return out


@dataclass(frozen=True)
class TactileCorruption:
    """One trial's draw of a :class:`TactileImperfection` for both pads (index 0 left, 1 right)."""

    model: TactileImperfection
    gain: tuple[float, float]
    offset_m: tuple[np.ndarray, np.ndarray]  # per-taxel: the side's drift plus its fixed pattern
    alive: tuple[np.ndarray, np.ndarray]  # False where a taxel is dead (reads 0)

    @classmethod
    def draw(cls, model: TactileImperfection, shape: tuple[int, int], rng: np.random.Generator) -> "TactileCorruption":
        gains, offsets, alive = [], [], []
        for _ in range(2):
            gains.append(float(rng.uniform(*model.gain_range)))
            drift = float(rng.uniform(*model.offset_range_m))
            offsets.append((drift + rng.normal(0.0, model.fixed_pattern_sd_m, shape)).astype(np.float32))
            alive.append(rng.random(shape) >= model.dead_fraction)
        return cls(model, (gains[0], gains[1]), (offsets[0], offsets[1]), (alive[0], alive[1]))

    def apply(self, side: int, map_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """What the sensor reports for a clean indentation map: gain, offset, noise, dead taxels, never < 0."""
        # in place, in the same order of operations as ``map * gain + offset + noise * sd``: the same bits
        noise = rng.standard_normal(map_m.shape, dtype=np.float32)
        noise *= np.float32(self.model.noise_sd_m)
        out = map_m * np.float32(self.gain[side])
        out += self.offset_m[side]
        out += noise
        np.maximum(out, 0.0, out=out)
        out *= self.alive[side]
        return out
