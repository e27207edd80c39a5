"""Built-in simulation components: arm ``mujoco``, tactile ``sim-indentation``, camera ``sim-depth``, proposal ``oracle``.

All four are views of one :class:`grasptune_sdk.sim.SimWorld`. Arm, tactile and camera take it as their
``world`` resource; the oracle, like every generator the eval runner drives, receives it per call::

    world = SimWorld()
    arm = registry.make("arm", "mujoco", world=world)          # drives the same hand as world.arm
    oracle = registry.make("proposal", "oracle", {"noise_mm": 5.0})
    [proposal] = oracle.propose_sim(world, world.reset(EpisodeSpec("apple", seed=1)), rng)

The second simulated tactile backend, ``sim-noisy`` (:mod:`grasptune_sdk.sim.noisy_tactile`), adds white
sensor noise and a dead-taxel mask to the same maps: ``grasptune eval --tactile sim-noisy``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from grasptune_sdk import hookimpl
from grasptune_sdk.errors import InvalidInputError, NoGraspError


class OracleProposals:
    """Ground-truth antipodal grasps from the simulator, optionally perturbed (sim only)."""

    name: ClassVar[str] = "oracle"
    requires: ClassVar[tuple[str, ...]] = ("mujoco", "trimesh")
    resources: ClassVar[tuple[str, ...]] = ("world",)  # only for from_scene; propose_sim gets the world per call

    def __init__(self, world=None, noise_mm: float = 0.0, noise_deg: float = 0.0, seed: int | None = None,
                 error: str | None = None) -> None:
        self._world = world
        self.noise_mm, self.noise_deg = float(noise_mm), float(noise_deg)
        self._rng = None if seed is None else np.random.default_rng(seed)
        self.error = self._error_model(error)

    @staticmethod
    def _error_model(name: str | None):
        """The named oracle error model (``realistic`` | ``centred``), or None for the world's own."""
        if name is None:
            return None
        from grasptune_sdk.world_config import ORACLE_ERRORS

        if name not in ORACLE_ERRORS:
            raise InvalidInputError("oracle_error", name, " | ".join(ORACLE_ERRORS))
        return ORACLE_ERRORS[name]

    def propose_sim(self, world, scene, rng: np.random.Generator) -> list:
        """The benchmark hook: one proposal for ``world``'s current episode, perturbed with ``rng``; none when no
        grasp of the object fits the world's gripper."""
        try:
            return [world.oracle_proposal(self.noise_mm, self.noise_deg, rng=rng, error=self.error)]
        except NoGraspError:
            return []

    def from_scene(self, *_args, **_kwargs) -> list:
        """One proposal for the bound world's current episode (base frame, canonical TCP)."""
        if self._world is None:
            raise InvalidInputError("world", None, "a SimWorld: OracleProposals(world=...)")
        return [self._world.oracle_proposal(self.noise_mm, self.noise_deg, rng=self._rng, error=self.error)]

    def from_file(self, path: str, camera_pose: np.ndarray | None = None) -> list:
        raise InvalidInputError("proposal file", path, "none: the oracle reads the simulator, use propose_sim()")


@hookimpl
def grasptune_register(registry):
    # imported when the registry is built, not when the plugin module loads (mujoco takes ~0.2 s to import)
    from grasptune_sdk.sim.arm import SimArm
    from grasptune_sdk.sim.depth import WristDepthCamera
    from grasptune_sdk.sim.noisy_tactile import NoisySimTactile
    from grasptune_sdk.sim.tactile import SimTactile

    registry.add("arm", SimArm)
    registry.add("tactile", SimTactile)
    registry.add("tactile", NoisySimTactile)
    registry.add("camera", WristDepthCamera)
    registry.add("proposal", OracleProposals)
