"""The privileged critic's input: sim truth about the object relative to the hand, at the current state."""

import dataclasses

import numpy as np
import pytest

from grasptune_sdk.controllers import ScriptedController
from grasptune_sdk.geometry import apply_residual
from grasptune_sdk.refiner import Refiner
from grasptune_sdk.sim import EpisodeSpec
from grasptune_sdk.sim.critic_truth import COM_SCALE_M, CRITIC_FEATURES, critic_features


def test_features_locate_the_object_relative_to_an_offset_proposal(small_world):
    scene = small_world.reset(EpisodeSpec("tomato_soup_can", seed=2))
    good = small_world.oracle_proposal()
    shifted = dataclasses.replace(good, pose=apply_residual(good.pose, np.array([0.012, 0.0, 0.0, 0.0])))
    refiner = Refiner(small_world.arm, small_world.tactile, ScriptedController(), small_world.camera,
                      judge=small_world.judge_hold)
    assert refiner.begin(shifted) is not None
    env = refiner.envelope
    f = dict(zip(CRITIC_FEATURES, critic_features(small_world, shifted, env.residual, env.bounds)))
    assert len(f) == len(CRITIC_FEATURES)
    # the can lies 12 mm to the -x side of the shifted TCP, all of it still to be corrected
    assert f["com_x"] * COM_SCALE_M == pytest.approx(-0.012, abs=0.002)
    assert f["left_to_correct_x"] * env.bounds.lateral_m == pytest.approx(-0.012, abs=0.002)
    assert f["friction"] == pytest.approx(scene.friction)
    assert f["contact_left"] == f["contact_right"] == 0.0 and f["rise"] == pytest.approx(0.0, abs=0.02)
    # after the residual moves 8 mm toward the can, 4 mm remain
    moved = np.array([-0.008, 0.0, 0.0, 0.0])
    g = dict(zip(CRITIC_FEATURES, critic_features(small_world, shifted, moved, env.bounds)))
    assert g["left_to_correct_x"] * env.bounds.lateral_m == pytest.approx(-0.004, abs=0.002)
