"""The ``sim-noisy`` tactile backend: the world's indentation maps with white sensor noise and dead taxels.

A second simulated tactile plugin beside ``sim-indentation`` (what ``--tactile sim-noisy`` selects in
``grasptune eval``, ``collect`` and ``train``). It reads the same MuJoCo maps (with the world's own sensor
model, if any) and then, per read, adds zero-mean Gaussian noise of ``noise_std_m`` metres to every taxel and
reports 0 for the taxels of this episode's dead-pixel mask (each taxel dead with probability
``dead_fraction``, drawn per pad from the episode seed, so every controller of a trial sees the same mask).
Negative indentation is clipped to 0, as a real pad reports no pull.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import InvalidInputError
from ..types import TactileFrame
from .tactile import SimTactile

if TYPE_CHECKING:  # pragma: no cover
    from .world import SimWorld

NOISY_STREAM = 0x0D1E


@dataclass(frozen=True)
class NoisyTactileOptions:
    """``noise_std_m``: per-taxel noise, metres, in [0, 1e-3]; ``dead_fraction``: share of dead taxels, [0, 0.5]."""

    noise_std_m: float = 2e-5
    dead_fraction: float = 0.01

    def __post_init__(self) -> None:
        if not 0.0 <= float(self.noise_std_m) <= 1e-3:
            raise InvalidInputError("noise_std_m", self.noise_std_m, "[0, 0.001] metres")
        if not 0.0 <= float(self.dead_fraction) <= 0.5:
            raise InvalidInputError("dead_fraction", self.dead_fraction, "[0, 0.5] (share of taxels)")


class NoisySimTactile(SimTactile):
    """Simulated pads with white noise and a dead-taxel mask (metres, float32, convention of :mod:`..types`)."""

    name: ClassVar[str] = "sim-noisy"
    Options: ClassVar[type] = NoisyTactileOptions

    def __init__(self, world: "SimWorld", noise_std_m: float = 2e-5, dead_fraction: float = 0.01) -> None:
        self.options = NoisyTactileOptions(noise_std_m, dead_fraction)
        self._dead: tuple[np.ndarray, np.ndarray] | None = None
        self._noise = np.random.default_rng(0)
        super().__init__(world)

    def begin_episode(self, seed: int) -> None:
        """The world's sensor model for this episode, then this episode's dead taxels and noise stream."""
        super().begin_episode(seed)
        rng = np.random.default_rng([int(seed), NOISY_STREAM])
        shape = self.grid_shape
        self._dead = (rng.random(shape) < self.options.dead_fraction, rng.random(shape) < self.options.dead_fraction)
        self._noise = rng

    def dead_mask(self, finger: int) -> np.ndarray:
        """(rows, cols) bool: the taxels of ``finger`` (0 left, 1 right) that read 0 this episode."""
        if self._dead is None:
            return np.zeros(self.grid_shape, bool)
        return self._dead[finger]

    def read(self) -> TactileFrame:
        frame = super().read()
        maps = []
        for finger, m in enumerate((frame.left_m, frame.right_m)):
            noisy = m + self._noise.normal(0.0, self.options.noise_std_m, m.shape).astype(np.float32)
            noisy = np.maximum(noisy, 0.0)
            noisy[self.dead_mask(finger)] = 0.0
            maps.append(noisy.astype(np.float32))
        return TactileFrame(maps[0], maps[1], frame.timestamp_s, frame.seq)
