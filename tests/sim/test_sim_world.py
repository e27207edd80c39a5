"""Episode reset, determinism, validation and the arm backend's servo."""

import math

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import apply_residual, residual_of, translation
from grasptune_sdk.protocols import ArmBackend, DepthCamera, TactileBackend
from grasptune_sdk.sim import CATEGORIES, EpisodeSpec, SimWorld
from grasptune_sdk.types import BUILTIN_GRIPPER, SIM_ACTION_SCALE


def test_categories_are_the_papers_twenty(small_world):
    assert len(CATEGORIES) == 20 and len(set(CATEGORIES)) == 20
    assert small_world.categories == CATEGORIES
    assert all(c == c.lower() and " " not in c for c in CATEGORIES)


def test_reset_is_deterministic_for_a_seed_and_varies_across_seeds(small_world):
    a = small_world.reset(EpisodeSpec("lemon", seed=11, occlusion=0.2))
    small_world.reset(EpisodeSpec("tennis_ball", seed=3))  # another category in between must not matter
    b = small_world.reset(EpisodeSpec("lemon", seed=11, occlusion=0.2))
    c = small_world.reset(EpisodeSpec("lemon", seed=12, occlusion=0.2))
    assert np.array_equal(a.object_pose_base, b.object_pose_base)
    assert (a.friction, a.mass_kg, a.occlusion_achieved) == (b.friction, b.mass_kg, b.occlusion_achieved)
    assert not np.allclose(a.object_pose_base, c.object_pose_base)
    assert a.friction != c.friction and a.mass_kg != c.mass_kg


def test_randomisation_stays_in_plausible_ranges(small_world):
    nominal = 0.349
    for seed in range(8):
        s = small_world.reset(EpisodeSpec("tomato_soup_can", seed=seed))
        assert 0.8 <= s.friction <= 1.0
        assert 0.85 * nominal <= s.mass_kg <= 1.15 * nominal
        assert np.all(np.abs(s.object_pose_base[:2, 3]) <= 0.03 + 1e-3)
        assert abs(s.rest_height_m - 0.051) < 1e-3  # COM of a standing 102 mm can
        assert 0.0056 <= s.pad_solref_tc_s <= 0.0114
        assert not small_world.tactile.read().left_m.any()


@pytest.mark.parametrize("spec,field", [
    (EpisodeSpec("teapot"), "category"),
    (EpisodeSpec("apple", occlusion=0.9), "occlusion"),
    (EpisodeSpec("apple", friction=-1.0), "friction"),
])
def test_bad_episode_specs_name_the_field(small_world, spec, field):
    with pytest.raises(InvalidInputError) as err:
        small_world.reset(spec)
    assert err.value.field == field


def test_backends_satisfy_the_protocols(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    assert isinstance(small_world.arm, ArmBackend) and small_world.arm.name == "mujoco"
    assert isinstance(small_world.tactile, TactileBackend) and small_world.tactile.name == "sim-indentation"
    assert isinstance(small_world.camera, DepthCamera) and small_world.camera.name == "sim-depth"
    assert small_world.arm.action_scale == SIM_ACTION_SCALE
    assert small_world.arm.control_period_s == pytest.approx(0.01)
    assert small_world.arm.gripper_spec == BUILTIN_GRIPPER
    assert small_world.tactile.grid_shape == (100, 175)


def test_servo_tracks_residuals_and_a_world_z_lift(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    arm = small_world.arm
    p = small_world.oracle_proposal().pose @ translation(0, 0, -0.06)  # in free space above the apple
    arm.move_free(p)
    t0 = arm.state().time_s
    assert np.allclose(arm.state().tcp_pose_base, p, atol=1e-6)
    target = apply_residual(p, (0.004, -0.003, 0.002, math.radians(3.0)))
    arm.servo_tcp(target)
    for _ in range(40):
        arm.sync()
    assert arm.state().time_s == pytest.approx(t0 + 0.4)
    res = residual_of(p, arm.state().tcp_pose_base)
    assert np.allclose(res, (0.004, -0.003, 0.002, math.radians(3.0)), atol=(2e-4, 2e-4, 2e-4, math.radians(0.2)))
    lifted = arm.state().tcp_pose_base.copy()
    lifted[2, 3] += 0.10
    arm.servo_tcp(lifted)
    for _ in range(60):
        arm.sync()
    assert np.allclose(arm.state().tcp_pose_base[:3, 3], lifted[:3, 3], atol=5e-4)


def test_fingers_follow_the_commanded_width(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    arm = small_world.arm
    assert arm.state().finger_width_m == pytest.approx(0.116, abs=1e-3)
    arm.command_fingers(0.09, 10.0)
    for _ in range(40):
        arm.sync()
    assert arm.state().finger_width_m == pytest.approx(0.09, abs=1e-3)
    arm.stop()
    for _ in range(10):
        arm.sync()
    assert arm.state().finger_width_m == pytest.approx(0.09, abs=1e-3)


@pytest.mark.parametrize("call,field", [
    (lambda a: a.command_fingers(0.2, 10.0), "width_m"),
    (lambda a: a.command_fingers(0.05, 0.0), "force_n"),
    (lambda a: a.servo_tcp(np.eye(3)), "pose_base"),
    (lambda a: a.servo_tcp(np.full((4, 4), np.nan)), "pose_base"),
    (lambda a: a.move_free(np.diag([1.0, 1.0, -1.0, 1.0])), "pose_base"),  # a reflection
])
def test_arm_rejects_bad_commands(small_world, call, field):
    small_world.reset(EpisodeSpec("apple", seed=0))
    with pytest.raises(InvalidInputError) as err:
        call(small_world.arm)
    assert err.value.field == field


def test_servo_far_from_the_mount_is_rejected(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    far = small_world.arm.state().tcp_pose_base @ translation(0.5, 0, 0)
    with pytest.raises(InvalidInputError, match="move_free"):
        small_world.arm.servo_tcp(far)


def test_close_is_idempotent_and_blocks_use():
    w = SimWorld(tactile_shape=(100, 175))
    with pytest.raises(RuntimeError, match="reset"):
        _ = w.arm.state()
    w.reset(EpisodeSpec("plum", seed=0))
    w.close()
    w.close()
    with pytest.raises(RuntimeError, match="closed"):
        w.reset(EpisodeSpec("plum", seed=0))


def test_grip_force_is_validated():
    with pytest.raises(InvalidInputError, match="grip_force_n"):
        SimWorld(tactile_shape=(100, 175), grip_force_n=-3.0)
