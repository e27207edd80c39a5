"""Registers one proposal source and one policy with GraspTune's ``grasptune_register`` hook."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from grasptune_sdk import GraspProposal, hookimpl
from grasptune_sdk.geometry import translation
from grasptune_sdk.protocols import PolicyOutput


class JitteredOracle:
    """The simulator's oracle grasp, shifted 5 mm along the closing axis (+y of the TCP frame)."""

    name: ClassVar[str] = "jittered-oracle"

    def propose_sim(self, world, scene, rng: np.random.Generator) -> list[GraspProposal]:
        p = world.oracle_proposal(noise_mm=0.0, noise_deg=0.0, rng=rng)
        return [GraspProposal(p.pose @ translation(0.0, 0.005, 0.0), p.width_m, p.score, self.name)]

    def from_file(self, path, camera_pose=None):
        raise NotImplementedError("jittered-oracle only runs in simulation")


class CentringPolicy:
    """Moves the TCP toward the finger that does not touch yet, until both touch."""

    name: ClassVar[str] = "centring"
    refines: ClassVar[bool] = True

    def reset(self, proposal) -> None:
        pass

    def act(self, obs) -> PolicyOutput:
        f = obs.features
        u = np.zeros(4)
        if f.left.area_px > 0 and f.right.area_px == 0:
            u[1] = -0.3  # left touches alone: shift toward -y so the right finger reaches the object
        elif f.right.area_px > 0 and f.left.area_px == 0:
            u[1] = 0.3
        return PolicyOutput(u)


@hookimpl
def grasptune_register(registry) -> None:
    registry.add("proposal", JitteredOracle)
    registry.add("policy", CentringPolicy)
