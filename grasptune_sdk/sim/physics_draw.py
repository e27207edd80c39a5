"""The per-trial physical variation of a world (:class:`PhysicsDraw`), drawn from the trial seed.

:func:`~.episode.draw_episode` keeps the ideal world's stream (pose, pad friction, mass) untouched; everything a
realistic world adds comes from a second stream of the same seed, so ``--world ideal`` reproduces earlier runs
exactly and every controller of a trial sees the same draw. The draw is recorded in every results row.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .scene import TABLE_FRICTION
from ..world_config import WorldConfig

GRAVITY_M_S2 = 9.81
IDEAL_TORSION_M = 0.005  # MuJoCo's torsional coefficient: a contact-patch diameter, metres
PHYSICS_STREAM = 0x70E5


@dataclass(frozen=True)
class PhysicsDraw:
    """One trial's physics. Frictions are Coulomb coefficients; torsion in metres (MuJoCo's patch length);
    ``com_offset_m`` in the object body frame; ``holdable``: ``2 mu F >= m g`` (false draws no grasp holds)."""

    pad_friction: float
    table_friction: float
    torsion_m: float
    table_torsion_m: float
    mass_kg: float
    com_offset_m: tuple[float, float, float]
    grip_force_n: float

    @property
    def holdable(self) -> bool:
        return 2.0 * self.pad_friction * self.grip_force_n >= self.mass_kg * GRAVITY_M_S2

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "com_offset_m": list(self.com_offset_m), "holdable": self.holdable}


def draw_physics(cfg: WorldConfig, seed: int, pad_friction: float, mass_kg: float, half_extent_m: np.ndarray,
                 default_force_n: float) -> PhysicsDraw:
    """The realistic part of the draw (``pad_friction`` and ``mass_kg`` come from the episode stream).

    Torsion follows the friction: torque capacity of a pressed patch of diameter ``D`` is about
    ``mu N D / 3``, so MuJoCo's coefficient is ``mu D / 3`` with ``D`` drawn from ``torsion_patch_range_m``.
    The centre-of-mass offset is Gaussian per axis, clipped to ``com_offset_max_frac`` of the half-extent so it
    stays inside the object.
    """
    rng = np.random.default_rng([int(seed), PHYSICS_STREAM])
    table_mu = TABLE_FRICTION if cfg.table_friction_range is None else float(rng.uniform(*cfg.table_friction_range))
    if cfg.torsion_patch_range_m is None:
        torsion, table_torsion = IDEAL_TORSION_M, IDEAL_TORSION_M
    else:
        patch = float(rng.uniform(*cfg.torsion_patch_range_m))
        torsion, table_torsion = pad_friction * patch / 3.0, table_mu * patch / 3.0
    com = np.zeros(3)
    if cfg.com_offset_sd_m > 0:
        limit = cfg.com_offset_max_frac * np.asarray(half_extent_m, dtype=np.float64)
        com = np.clip(rng.normal(0.0, cfg.com_offset_sd_m, 3), -limit, limit)
    force = default_force_n if cfg.grip_force_range_n is None else float(rng.uniform(*cfg.grip_force_range_n))
    return PhysicsDraw(float(pad_friction), table_mu, float(torsion), float(table_torsion), float(mass_kg),
                       (float(com[0]), float(com[1]), float(com[2])), float(force))
