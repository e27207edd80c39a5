"""What a GraspTune Gymnasium episode is drawn from, and the one function that builds its world.

Kept free of gymnasium so options can be validated (and worlds built) without the ``gym`` extra.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InvalidInputError
from ..world_config import DEFAULT_WORLD, world_config

TACTILE_SHAPES = ((200, 350), (100, 175))
MAX_OCCLUSION = 0.6


@dataclass(frozen=True)
class RefineEnvOptions:
    """Options of ``GraspTune/Refine-v0`` (all ``gym.make`` keywords).

    ``classes``: object categories drawn uniformly per episode (empty: every catalogue class);
    ``generator``: proposal source (``oracle``, or a registered generator with ``propose_sim``, e.g. ``vgn``;
    a scene where it admits nothing falls back to the perturbed oracle); ``world``: a world name as
    ``grasptune eval --world`` takes it (``realistic``, ``ideal``, ``ideal+friction``...); ``occlusion``: nominal fraction of the object's silhouette hidden in proposal view 0;
    ``tactile_shape``: taxels per pad; ``noise_mm_max`` / ``noise_deg_max``: the oracle's lateral (mm) and
    yaw (deg) error, each uniform from 0, on top of the world's oracle error model; ``grip_force_n``: force
    limit (N) in a world that does not draw one per trial; ``objects_dir``: mesh folder replacing the catalogue.
    """

    classes: tuple[str, ...] = ()
    generator: str = "oracle"
    world: str = DEFAULT_WORLD
    occlusion: float = 0.0
    tactile_shape: tuple[int, int] = (200, 350)
    noise_mm_max: float = 30.0
    noise_deg_max: float = 15.0
    grip_force_n: float = 10.0
    objects_dir: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "classes", tuple(self.classes))
        object.__setattr__(self, "tactile_shape", tuple(int(v) for v in self.tactile_shape))
        world_config(self.world)  # raises InvalidInputError naming the world and the accepted names
        if self.tactile_shape not in TACTILE_SHAPES:
            raise InvalidInputError("tactile_shape", self.tactile_shape, "(200, 350) or (100, 175)")
        if not (math.isfinite(self.occlusion) and 0.0 <= self.occlusion <= MAX_OCCLUSION):
            raise InvalidInputError("occlusion", self.occlusion, f"[0, {MAX_OCCLUSION}] (fraction of the silhouette)")
        if not (0.0 <= self.noise_mm_max <= 50.0):
            raise InvalidInputError("noise_mm_max", self.noise_mm_max, "[0, 50] millimetres")
        if not (0.0 <= self.noise_deg_max <= 45.0):
            raise InvalidInputError("noise_deg_max", self.noise_deg_max, "[0, 45] degrees")
        if not (0.0 < self.grip_force_n <= 200.0):
            raise InvalidInputError("grip_force_n", self.grip_force_n, "(0, 200] newtons")
        if not isinstance(self.generator, str) or not self.generator:
            raise InvalidInputError("generator", self.generator, "a registered proposal generator, e.g. oracle or vgn")

    def resolved_classes(self) -> tuple[str, ...]:
        """``classes``, checked against the catalogue (all of it when empty)."""
        from ..bench.categories import available_categories

        available = available_categories(self.objects_dir)
        if not self.classes:
            return tuple(available)
        unknown = [c for c in self.classes if c not in available]
        if unknown:
            raise InvalidInputError("classes", ",".join(unknown), f"names from: {', '.join(available)}")
        return self.classes


def build_world(options: RefineEnvOptions):
    """The environment's :class:`~grasptune_sdk.sim.SimWorld`, built from its options (the one place)."""
    from ..sim import SimWorld

    return SimWorld(tactile_shape=options.tactile_shape, objects_dir=options.objects_dir,
                    grip_force_n=options.grip_force_n, world=options.world)
