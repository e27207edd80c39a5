"""Proposal screening: admitted oracle grasps, rejected collisions, unreachable poses, too-wide grasps."""

import numpy as np

from grasptune_sdk.geometry import make_pose, rot_x, translation
from grasptune_sdk.sim import EpisodeSpec
from grasptune_sdk.types import GraspProposal


def test_oracle_grasps_are_admitted(small_world):
    for category in ("mustard_bottle", "strawberry", "banana"):
        small_world.reset(EpisodeSpec(category, seed=2))
        res = small_world.screen(small_world.oracle_proposal())
        assert res.admitted, (category, res.reason)


def test_grasp_below_the_table_is_rejected(small_world):
    small_world.reset(EpisodeSpec("golf_ball", seed=0))
    p = small_world.oracle_proposal()
    low = GraspProposal(p.pose @ translation(0, 0, 0.02), p.width_m)  # 2 cm further down
    res = small_world.screen(low)
    assert not res.admitted and "collision at the grasp pose" in res.reason and "table" in res.reason


def test_palm_into_a_tall_object_is_rejected(small_world):
    small_world.reset(EpisodeSpec("cracker_box", seed=0))
    p = small_world.oracle_proposal()
    deep = GraspProposal(p.pose @ translation(0, 0, 0.05), p.width_m)
    res = small_world.screen(deep)
    assert not res.admitted and "object" in res.reason


def test_closing_across_the_wide_side_collides_at_pregrasp_or_grasp(small_world):
    small_world.reset(EpisodeSpec("cracker_box", seed=0))
    p = small_world.oracle_proposal()
    turned = GraspProposal(p.pose @ make_pose(np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]), (0, 0, 0)), 0.1)
    res = small_world.screen(turned)  # the 160 mm side does not fit between the fingers
    assert not res.admitted and "collision" in res.reason


def test_unreachable_poses_are_rejected(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    p = small_world.oracle_proposal()
    far = p.pose.copy()
    far[0, 3] += 1.0
    assert "outside the workspace" in small_world.screen(GraspProposal(far, 0.05)).reason
    upward = p.pose @ make_pose(rot_x(np.pi), (0, 0, 0))  # approach pointing at the sky
    assert "upward" in small_world.screen(GraspProposal(upward, 0.05)).reason


def test_wider_than_the_opening_is_rejected(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    p = small_world.oracle_proposal()
    wide = GraspProposal(p.pose, 0.14, max_opening_m=0.2)
    assert "exceeds" in small_world.screen(wide).reason
