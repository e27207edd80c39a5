"""Scripted centred grasps hold; the oracle's geometry and noise; the hold judge can fail."""

import math

import numpy as np
import pytest

from grasptune_sdk.geometry import invert, residual_of
from grasptune_sdk.sim import CATEGORIES, EpisodeSpec, SimWorld
from grasptune_sdk.sim.scripted import scripted_grasp


def test_scripted_centred_grasp_holds_one_class(small_world):
    small_world.reset(EpisodeSpec("tomato_soup_can", seed=2))
    result = scripted_grasp(small_world, small_world.oracle_proposal())
    assert result.held, result.reason
    ps = small_world.privileged()
    assert ps.between_fingers and ps.height_above_rest_m >= 0.05
    area = [(m > 1e-4).sum() for m in (result.closed_frame.left_m, result.closed_frame.right_m)]
    assert min(area) > 60  # bilateral contact by the paper's strict-readiness count


@pytest.mark.slow
@pytest.mark.parametrize("category", CATEGORIES)
def test_scripted_centred_grasp_holds_every_class(category):
    with SimWorld(tactile_shape=(200, 350), world="ideal") as world:
        world.reset(EpisodeSpec(category, seed=7))
        result = scripted_grasp(world, world.oracle_proposal())
        assert result.held, result.reason


def test_hold_judge_reports_a_drop_with_too_little_grip(small_world):
    small_world.reset(EpisodeSpec("potted_meat_can", seed=0))
    result = scripted_grasp(small_world, small_world.oracle_proposal(), grip_force_n=0.3)
    assert not result.held
    assert "dropped" in result.reason or "too low" in result.reason


def test_oracle_grasp_is_centred_on_the_object_and_fits(small_world):
    for category, width in (("softball", 0.096), ("screwdriver", 0.031), ("cracker_box", 0.060)):
        small_world.reset(EpisodeSpec(category, seed=4))
        p = small_world.oracle_proposal()
        assert p.source == "oracle"
        assert p.width_m == pytest.approx(width, abs=0.002)
        assert p.pose[2, 2] == pytest.approx(-1.0)  # top-down
        com = small_world.privileged().object_com_base
        assert np.linalg.norm(p.pose[:2, 3] - com[:2]) < 0.004
        tip_z = p.pose[2, 3] - 0.0195
        assert tip_z >= 0.004  # fingertips off the table


def test_oracle_noise_has_the_requested_magnitudes(small_world):
    small_world.reset(EpisodeSpec("orange", seed=5))
    nominal = small_world.oracle_proposal()
    rng = np.random.default_rng(0)
    signs = set()
    for _ in range(10):
        noisy = small_world.oracle_proposal(noise_mm=8.0, noise_deg=5.0, rng=rng)
        r = residual_of(nominal.pose, noisy.pose)
        assert math.hypot(r[0], r[1]) == pytest.approx(0.008, abs=1e-9)
        assert abs(r[2]) < 1e-12
        assert abs(math.degrees(r[3])) == pytest.approx(5.0, abs=1e-6)
        signs.add(np.sign(r[3]))
    assert signs == {-1.0, 1.0}
    # with no rng the perturbation is fixed by the episode seed
    a = small_world.oracle_proposal(noise_mm=3.0)
    b = small_world.oracle_proposal(noise_mm=3.0)
    assert np.array_equal(a.pose, b.pose)


def test_privileged_state_tracks_the_object(small_world):
    s = small_world.reset(EpisodeSpec("rubiks_cube", seed=1))
    ps = small_world.privileged()
    assert np.allclose(ps.object_pose_base, s.object_pose_base)
    assert abs(ps.height_above_rest_m) < 1e-6 and not ps.between_fingers
    assert np.linalg.norm(ps.object_linvel_mps) < 1e-3
    assert np.allclose(invert(ps.object_pose_base) @ ps.object_pose_base, np.eye(4))
