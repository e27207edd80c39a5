"""Tactile map orientation and the native sensor's place in the control loop."""

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import invert, translation
from grasptune_sdk.sim import EpisodeSpec, SimWorld


def _close_on(world, pose, ticks=50):
    arm = world.arm
    arm.command_fingers(0.116, world.grip_force_n)
    arm.move_free(pose @ translation(0, 0, -0.03))
    for i in range(1, 21):
        arm.servo_tcp(pose @ translation(0, 0, -0.03 * (1 - i / 20)))
        arm.sync()
    for _ in range(20):
        arm.sync()
    arm.command_fingers(0.0, world.grip_force_n)
    for _ in range(ticks):
        arm.sync()


def _centroid(m):
    w = np.clip(m, 0, None).astype(np.float64)
    r, c = np.indices(m.shape)
    return (r * w).sum() / w.sum(), (c * w).sum() / w.sum()


@pytest.mark.parametrize("shape", [(200, 350), (100, 175)])
@pytest.mark.parametrize("offset_mm", [(6.0, 7.0), (-5.0, -4.0)])
def test_contact_at_known_tcp_x_z_lands_on_documented_row_col(shape, offset_mm):
    """A ball whose centre sits at TCP (+x, +z) presses both pads at the same [row, col] predicted by x, z."""
    with SimWorld(tactile_shape=shape, world="ideal") as world:
        world.reset(EpisodeSpec("golf_ball", seed=3, friction=1.0, mass_scale=1.0))
        nominal = world.oracle_proposal().pose
        ball_centre = world.privileged().object_com_base
        dx, dz = offset_mm[0] / 1000, offset_mm[1] / 1000
        # put the TCP so that the ball centre is at (dx, 0, dz) in the TCP frame
        pose = nominal.copy()
        pose[:3, 3] = ball_centre - nominal[:3, :3] @ np.array([dx, 0.0, dz])
        _close_on(world, pose)
        frame = world.tactile.read()
        # where the ball actually is in the TCP frame now (the fingers may have nudged it)
        c_tcp = (invert(world.arm.state().tcp_pose_base) @ np.append(world.privileged().object_com_base, 1))[:3]
        left, right = world.taxel_layouts
        exp_row = np.interp(c_tcp[0], left.x_m, np.arange(shape[0]))
        exp_col = np.interp(c_tcp[2], left.z_m, np.arange(shape[1]))
        pitch_px = 1.0 / (shape[0] / 200)  # 1 px at 0.1 mm pitch, 0.5 px at 0.2 mm
        for m in (frame.left_m, frame.right_m):
            assert m.shape == shape and m.dtype == np.float32
            assert m.max() > 1e-4, "no contact registered"
            r, c = _centroid(m)
            assert abs(r - exp_row) < 3 * pitch_px + 1, (r, exp_row)
            assert abs(c - exp_col) < 3 * pitch_px + 1, (c, exp_col)
        # the signs of the offsets decide the half of the map, independent of the interpolation above
        r, c = _centroid(frame.left_m)
        assert (r > shape[0] / 2) == (dx > 0) and (c > shape[1] / 2) == (dz > 0)
        assert np.allclose(_centroid(frame.left_m), _centroid(frame.right_m), atol=2.0)


def test_taxel_layout_is_on_the_pad_face_at_the_documented_pitch(world):
    world.reset(EpisodeSpec("apple", seed=0))
    for layout in world.taxel_layouts:
        assert abs(layout.face_y_m) < 1e-7  # on the pad's contact face
        assert np.all(np.diff(layout.x_m) > 0) and np.all(np.diff(layout.z_m) > 0)
        assert np.allclose(np.diff(layout.x_m), 1e-4, atol=1e-7)
        assert np.allclose(np.diff(layout.z_m), 1e-4, atol=1e-7)
        assert np.isclose(layout.x_m[0], -0.01 + 5e-5) and np.isclose(layout.z_m[-1], 0.0175 - 5e-5)
        assert len(np.unique(layout.source)) == 200 * 350


def test_reading_tactile_does_not_change_the_trajectory(small_world):
    """read() runs mj_forward with sensors on; physics must come out identical with or without it."""
    finals = []
    for read in (False, True):
        small_world.reset(EpisodeSpec("baseball", seed=1))
        p = small_world.oracle_proposal()
        arm = small_world.arm
        arm.move_free(p.pose @ translation(0, 0, -0.01))
        arm.servo_tcp(p.pose)
        arm.command_fingers(0.0, 10.0)
        for _ in range(60):
            arm.sync()
            if read:
                small_world.tactile.read()
                small_world.privileged()
        finals.append(small_world.data.qpos.copy())
    assert np.array_equal(finals[0], finals[1])


def test_free_pads_read_zero_and_bad_shape_is_rejected(small_world):
    small_world.reset(EpisodeSpec("apple", seed=0))
    frame = small_world.tactile.read()
    assert frame.left_m.shape == (100, 175) and not frame.left_m.any() and not frame.right_m.any()
    with pytest.raises(InvalidInputError, match="tactile_shape"):
        SimWorld(tactile_shape=(64, 64))
