"""Episode definition (:class:`EpisodeSpec`), its random draw, and the record of what was simulated
(:class:`SceneInfo`). Everything random in an episode derives from ``EpisodeSpec.seed`` through
:func:`draw_episode`, in a fixed order, so a seed always gives the same scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInputError
from .occlusion import OccluderPlacement
from .physics_draw import PhysicsDraw

SPAWN_JITTER_M = 0.03  # object x, y uniform in +-3 cm around the workspace centre
FRICTION_RANGE = (0.8, 1.0)  # the ideal world's pad-object range; each world names its own (world_config)
MASS_SCALE_RANGE = (0.88, 1.12)  # +-12 % around the YCB mass
MAX_OCCLUSION = 0.6


@dataclass(frozen=True)
class EpisodeSpec:
    """What to simulate. Everything random (pose, friction, mass, occluder) derives from ``seed``.

    ``occlusion`` is the nominal fraction of the object's silhouette in proposal view 0 to hide (paper: 0, 0.2,
    0.4); ``friction`` / ``mass_scale`` override the random draws when given.
    """

    category: str
    seed: int = 0
    occlusion: float = 0.0
    friction: float | None = None
    mass_scale: float | None = None


@dataclass(frozen=True)
class SceneInfo:
    """What was simulated (ground truth: for logs and the judge, never for a policy). Base frame, SI units.

    ``rest_height_m`` is the object's centre-of-mass height after settling; ``occlusion_achieved`` the measured
    fraction of the object's silhouette in proposal view 0 that the occluder hides.
    """

    category: str
    seed: int
    object_pose_base: np.ndarray
    rest_height_m: float
    mass_kg: float
    friction: float
    grip_force_n: float
    pad_solref_tc_s: float
    occlusion_nominal: float
    occlusion_achieved: float
    occluder: OccluderPlacement
    object_source: str
    table_height_m: float = 0.0
    workspace_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    physics: PhysicsDraw | None = None
    world: str = "ideal"


@dataclass(frozen=True)
class EpisodeDraw:
    """The random part of one episode; ``rng`` continues the same stream (the occluder draws from it)."""

    xy_m: np.ndarray
    yaw_rad: float
    friction: float
    mass_scale: float
    rng: np.random.Generator


def draw_episode(spec: EpisodeSpec, categories: tuple[str, ...],
                 friction_range: tuple[float, float] = FRICTION_RANGE) -> EpisodeDraw:
    """Validate ``spec`` and draw its randomisation from its seed (pad-object friction from ``friction_range``)."""
    if spec.category not in categories:
        raise InvalidInputError("category", spec.category, ", ".join(categories))
    if not (0.0 <= float(spec.occlusion) <= MAX_OCCLUSION):
        raise InvalidInputError("occlusion", spec.occlusion, f"[0, {MAX_OCCLUSION}] (fraction of the silhouette)")
    rng = np.random.default_rng([int(spec.seed), 0x5EED])
    xy = rng.uniform(-SPAWN_JITTER_M, SPAWN_JITTER_M, size=2)
    yaw = float(rng.uniform(-math.pi, math.pi))
    friction = float(rng.uniform(*friction_range)) if spec.friction is None else float(spec.friction)
    mass_scale = float(rng.uniform(*MASS_SCALE_RANGE)) if spec.mass_scale is None else float(spec.mass_scale)
    if not (math.isfinite(friction) and 0.05 <= friction <= 2.0):
        raise InvalidInputError("friction", spec.friction, "[0.05, 2.0]")
    if not (math.isfinite(mass_scale) and 0.2 <= mass_scale <= 5.0):
        raise InvalidInputError("mass_scale", spec.mass_scale, "[0.2, 5.0]")
    return EpisodeDraw(xy, yaw, friction, mass_scale, rng)
