"""A complete third-party plugin: one proposal source, one policy (``grasptune_register``) and an observer.

The observer implements the episode hooks as plain module functions and, when ``$GRASPTUNE_EXAMPLE_LOG``
names a file, appends one JSON line per event to it: ``start``, one ``tick`` per control period, one ``step``
per refinement tick, ``end``. It only reads what it is handed, as every observer must.
"""

from __future__ import annotations

import json
import os
from typing import ClassVar

import numpy as np

from grasptune_sdk import GraspProposal, hookimpl
from grasptune_sdk.geometry import translation
from grasptune_sdk.protocols import PolicyOutput


LOG_ENV = "GRASPTUNE_EXAMPLE_LOG"


class JitteredOracle:
    """The simulator's oracle grasp, shifted 5 mm along the closing axis (+y of the TCP frame)."""

    name: ClassVar[str] = "jittered-oracle"

    def propose_sim(self, world, scene, rng: np.random.Generator) -> list[GraspProposal]:
        p = world.oracle_proposal(noise_mm=0.0, noise_deg=0.0, rng=rng)
        return [GraspProposal(p.pose @ translation(0.0, 0.005, 0.0), p.width_m, p.score, self.name)]

    def from_file(self, path, camera_pose=None):
        from grasptune_sdk.errors import InvalidInputError

        raise InvalidInputError("proposal file", path, "none: jittered-oracle only runs in simulation (propose_sim)")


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


def _log(event: str, **fields) -> None:
    path = os.environ.get(LOG_ENV)
    if path:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps({"event": event, **fields}) + "\n")


@hookimpl
def grasptune_episode_start(proposal, run) -> None:
    _log("start", policy=run.policy, tactile=run.tactile, width_m=proposal.width_m)


@hookimpl
def grasptune_tick(tick) -> None:
    _log("tick", tick=tick.tick, phase=tick.phase.value)


@hookimpl
def grasptune_step(record) -> None:
    _log("step", step=record.step)


@hookimpl
def grasptune_episode_end(outcome) -> None:
    _log("end", stable_hold=outcome.stable_hold, refinement_steps=outcome.refinement_steps)
