"""The truth-centred teacher: its lateral target from true geometry, and that it drives the residual there."""

import dataclasses

import numpy as np
import pytest

from grasptune_sdk.envelope import EnvelopeBounds
from grasptune_sdk.geometry import apply_residual, make_pose, rot_z
from grasptune_sdk.refiner import Refiner
from grasptune_sdk.sim import EpisodeSpec
from grasptune_sdk.sim.teacher import TruthCentredTeacher, lateral_target_m
from grasptune_sdk.types import BUILTIN_GRIPPER, GraspProposal


def _sphere(centre_m, radius_m=0.025, n=4000, seed=0):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(centre_m) + radius_m * v / np.linalg.norm(v, axis=1, keepdims=True)


def _proposal(yaw_rad=0.7, at=(0.3, -0.1, 0.2)):
    R = np.diag([1.0, -1.0, -1.0]) @ rot_z(yaw_rad)  # a top-down grasp, turned about the approach
    return GraspProposal(pose=make_pose(R, at), width_m=0.05)


def test_target_is_the_object_centre_in_the_proposal_frame_clipped_to_the_envelope():
    p = _proposal()
    offset_tcp = np.array([0.008, -0.006, 0.0])  # the object's centre, in the proposal's TCP frame
    centre = p.pose[:3, :3] @ offset_tcp + p.pose[:3, 3]
    target = lateral_target_m(_sphere(centre), p, BUILTIN_GRIPPER, EnvelopeBounds())
    assert target == pytest.approx(offset_tcp[:2], abs=1e-3)
    far = p.pose[:3, :3] @ np.array([0.030, -0.022, 0.0]) + p.pose[:3, 3]
    clipped = lateral_target_m(_sphere(far), p, BUILTIN_GRIPPER, EnvelopeBounds())
    assert clipped == pytest.approx([0.015, -0.015])  # never past the +-15 mm envelope


def test_no_target_when_nothing_lies_across_the_pads():
    p = _proposal()
    above = p.pose[:3, :3] @ np.array([0.0, 0.0, -0.2]) + p.pose[:3, 3]  # 20 cm behind the pads
    assert lateral_target_m(_sphere(above, 0.01), p, BUILTIN_GRIPPER, EnvelopeBounds()) is None


def test_teacher_moves_an_offset_proposal_back_over_the_object(small_world):
    small_world.reset(EpisodeSpec("tomato_soup_can", seed=2))
    good = small_world.oracle_proposal()
    shifted = dataclasses.replace(good, pose=apply_residual(good.pose, np.array([0.012, 0.0, 0.0, 0.0])))
    teacher = TruthCentredTeacher(small_world)
    refiner = Refiner(small_world.arm, small_world.tactile, teacher, small_world.camera,
                      judge=small_world.judge_hold)
    obs = refiner.begin(shifted)
    first = teacher.act(obs)
    assert first.action[0] == pytest.approx(-1.0)  # 12 mm to go: the full per-command rate, toward the can
    assert np.asarray(first.cue)[:2] == pytest.approx(first.action[:2])  # p_t carries the teacher's action
    out = first  # each observation is acted on once, the first one included
    while not refiner.done:
        obs = refiner.step(out.action, out.cue).obs
        if not refiner.done:
            out = teacher.act(obs)
    outcome = refiner.finish()
    assert outcome.final_residual[0] == pytest.approx(-0.012, abs=0.003)
    assert outcome.stable_hold, outcome.reason


def test_aimed_scripted_drives_the_residual_to_its_aim_then_acts_as_the_scripted_controller(small_world):
    from grasptune_sdk.controllers import ScriptedController
    from grasptune_sdk.sim.teacher import AimedScripted

    small_world.reset(EpisodeSpec("tomato_soup_can", seed=2))
    proposal = small_world.oracle_proposal()
    aim = AimedScripted(0.030, -0.004, np.radians(3.0), small_world.arm.action_scale)
    assert aim.target_xy_m == pytest.approx([0.015, -0.004])  # clipped to the +-15 mm envelope
    scripted = ScriptedController()
    refiner = Refiner(small_world.arm, small_world.tactile, aim, small_world.camera, judge=small_world.judge_hold)
    aim.reset(proposal)
    obs = refiner.begin(proposal)
    first = aim.act(obs)
    assert first.action[0] == pytest.approx(1.0)  # 15 mm to go: the full per-command rate
    assert first.action[1] == pytest.approx(-1.0)  # 4 mm to go, more than one 1.5 mm command
    assert first.action[3] == pytest.approx(1.0)  # 3 deg to go at 2 deg per command
    assert np.asarray(first.cue)[[0, 1, 3]] == pytest.approx(first.action[[0, 1, 3]])
    touched_and_equal = 0
    out = first
    while not refiner.done:
        obs = refiner.step(out.action, out.cue).obs
        if refiner.done:
            break
        out = aim.act(obs)
        if aim._touched:  # from the first touch on, exactly the scripted controller's command
            assert out.action == pytest.approx(scripted.act(obs).action)
            touched_and_equal += 1
    assert touched_and_equal > 0
    final = refiner.finish().final_residual
    assert final[0] > 0.005  # the aim moved the TCP toward +x before the pads met the can
