"""The evaluation plan: which trials a run consists of, and their episode seeds.

A trial is one (generator, category, occlusion, index) cell entry; every controller of the run executes
the same admitted proposal on the same episode seed. Seeds derive from the run's base seed and the cell
through a hash of the category *name*, so adding or reordering classes never changes other trials' seeds.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import InvalidInputError


@dataclass(frozen=True)
class EvalConfig:
    """Everything that defines an evaluation run (stored as ``run.json`` for ``--resume``)."""

    generator: str = "oracle"
    controllers: tuple[str, ...] = ("raw", "scripted")
    classes: tuple[str, ...] = ()
    occlusions: tuple[float, ...] = (0.0,)
    trials: int = 5
    seed: int = 0
    noise_mm: float = 0.0
    noise_deg: float = 0.0
    tactile_shape: tuple[int, int] = (200, 350)
    grip_force_n: float = 10.0
    objects_dir: str | None = None
    weights: str | None = None
    checkpoint: str | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.trials < 1:
            raise InvalidInputError("trials", self.trials, "an integer >= 1")
        if not self.controllers:
            raise InvalidInputError("controllers", "", "a comma-separated list of policy names")
        if len(set(self.controllers)) != len(self.controllers):
            raise InvalidInputError("controllers", ",".join(self.controllers), "distinct names")
        for occ in self.occlusions:
            if not 0.0 <= occ < 1.0:
                raise InvalidInputError("occlusion", occ, "fractions in [0, 1), e.g. 0,0.2,0.4")
        if self.noise_mm < 0 or self.noise_mm > 50:
            raise InvalidInputError("noise_mm", self.noise_mm, "[0, 50] millimetres")
        if self.noise_deg < 0 or self.noise_deg > 90:
            raise InvalidInputError("noise_deg", self.noise_deg, "[0, 90] degrees")
        if tuple(self.tactile_shape) not in ((200, 350), (100, 175)):
            raise InvalidInputError("tactile_shape", self.tactile_shape, "(200, 350) or (100, 175)")

    def to_json(self) -> dict:
        d = asdict(self)
        d["controllers"] = list(self.controllers)
        d["classes"] = list(self.classes)
        d["occlusions"] = list(self.occlusions)
        d["tactile_shape"] = list(self.tactile_shape)
        return d

    @classmethod
    def from_json(cls, d: dict) -> "EvalConfig":
        d = dict(d)
        for key in ("controllers", "classes", "occlusions", "tactile_shape"):
            d[key] = tuple(d[key])
        return cls(**d)


@dataclass(frozen=True)
class Trial:
    """One proposal-and-seed cell entry, executed by every controller."""

    generator: str
    category: str
    occlusion: float
    index: int
    seed: int

    @property
    def key(self) -> tuple:
        return (self.generator, self.category, self.occlusion, self.seed)


def episode_seed(base_seed: int, category: str, occlusion: float, index: int) -> int:
    """A 31-bit seed that depends only on the run seed and this cell entry."""
    ss = np.random.SeedSequence([base_seed, zlib.crc32(category.encode()), int(round(occlusion * 1000)), index])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)


def plan(config: EvalConfig) -> list[Trial]:
    """All trials of a run, class-major then occlusion then index."""
    return [
        Trial(config.generator, cat, occ, i, episode_seed(config.seed, cat, occ, i))
        for cat in config.classes
        for occ in config.occlusions
        for i in range(config.trials)
    ]
