"""The pad-only tactile read (sim/tactile.py) returns exactly what the full native sensor returns.

The read switches the finger links' collisions off while the sensor runs (the sensor would otherwise evaluate
every taxel against geoms that only touch a link) and skips the taxel loop when no pad is touched. Both are
speed-ups that must never change a bit: checked here on every read of scripted episodes whose proposals are
off by enough to put a finger link on the object or the table.
"""

import dataclasses

import numpy as np
import pytest

from grasptune_sdk.controllers import ScriptedController
from grasptune_sdk.geometry import translation
from grasptune_sdk.refiner import Refiner
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.sim.tactile import SimTactile


@pytest.mark.parametrize("category,offset_mm", [("potted_meat_can", 14.0), ("banana", 10.0), ("apple", 18.0)])
def test_pad_only_read_is_bit_identical_to_the_full_sensor(monkeypatch, category, offset_mm):
    counts = {"reads": 0, "touching": 0, "link_contacts": 0}
    pad_only = SimTactile._exact_maps

    def checked(self):
        world = self._world
        expected = self.full_sensor_maps()
        ids, d = world.ids, world.data
        geoms = d.contact.geom[: d.ncon]
        counts["link_contacts"] += int(np.isin(geoms, ids.finger_link_geoms).any())
        full_contacts = geoms.copy()
        got = pad_only(self)
        for e, g in zip(expected, got):
            assert g.dtype == np.float32 and np.array_equal(e.view(np.uint32), g.view(np.uint32))
        # the second forward restores the full model's contact set
        assert np.array_equal(d.contact.geom[: d.ncon], full_contacts)
        counts["reads"] += 1
        counts["touching"] += int(expected[0].any() or expected[1].any())
        return got

    monkeypatch.setattr(SimTactile, "_exact_maps", checked)
    with SimWorld() as world:
        scene = world.reset(EpisodeSpec(category, seed=11))
        proposal = world.oracle_proposal()
        # push the grasp sideways along the closing axis so one finger's link meets the object first
        shifted = proposal.pose @ translation(0.0, offset_mm / 1000, 0.0)
        proposal = dataclasses.replace(proposal, pose=shifted)
        refiner = Refiner(world.arm, world.tactile, ScriptedController(), world.camera,
                          grip_force_n=scene.grip_force_n, judge=world.judge_hold)
        refiner.execute(proposal)
    # the case this guards: reads with a finger link in contact, and reads where a pad is pressed
    assert counts["reads"] > 10 and counts["touching"] > 0 and counts["link_contacts"] > 0
