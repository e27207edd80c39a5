"""Canonical conversion helpers: frame relabelling, advance, round trips, validation, selection."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import make_pose
from grasptune_sdk.types import BUILTIN_GRIPPER, GraspProposal
from grasptune_plugins.proposals import common
from grasptune_plugins.proposals.common import (
    CONTACT_GRASPNET_FRAME, GRASPNET_FRAME, VGN_FRAME, native_to_tcp_pose, tcp_to_native_pose,
)

FRAMES = [GRASPNET_FRAME, VGN_FRAME, CONTACT_GRASPNET_FRAME]


def random_poses(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    R = Rotation.random(n, random_state=seed).as_matrix()
    return np.stack([make_pose(r, rng.uniform(-1, 1, 3)) for r in R])


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f.name)
def test_round_trip_native_canonical_native(frame):
    for i, T in enumerate(random_poses(50, seed=3)):
        tip = 0.01 + 0.001 * i
        pad = 0.0195 if i % 2 else 0.0
        T_tcp = native_to_tcp_pose(T, frame, pad, tip_advance_m=tip)
        np.testing.assert_allclose(tcp_to_native_pose(T_tcp, frame, pad, tip_advance_m=tip), T, atol=1e-12)


def test_graspnet_axes_are_approach_x_closing_y():
    for T in random_poses(20, seed=4):
        R = T[:3, :3]
        T_tcp = native_to_tcp_pose(T, GRASPNET_FRAME, 0.0, tip_advance_m=0.0)
        np.testing.assert_allclose(T_tcp[:3, 2], R[:, 0], atol=1e-12)  # approach
        np.testing.assert_allclose(T_tcp[:3, 1], R[:, 1], atol=1e-12)  # closing
        np.testing.assert_allclose(T_tcp[:3, 0], -R[:, 2], atol=1e-12)
        assert np.linalg.det(T_tcp[:3, :3]) == pytest.approx(1.0)


def test_contact_graspnet_axes_are_approach_z_closing_x():
    for T in random_poses(20, seed=5):
        T_tcp = native_to_tcp_pose(T, CONTACT_GRASPNET_FRAME, 0.0088)
        np.testing.assert_allclose(T_tcp[:3, 2], T[:3, 2], atol=1e-12)
        np.testing.assert_allclose(T_tcp[:3, 1], T[:3, 0], atol=1e-12)
        # CGN: pad centres 0.1034 m ahead of the gripper base for the Franka pad (0.1122 - 0.0088).
        np.testing.assert_allclose(T_tcp[:3, 3], T[:3, 3] + 0.1034 * T[:3, 2], atol=1e-12)


def test_pad_offset_zero_puts_tcp_on_fingertip_ends_and_pad_offset_moves_it_back():
    T = random_poses(1, seed=6)[0]
    tips = T[:3, 3] + 0.05 * T[:3, 2]  # VGN: fingertip ends 5 cm ahead of the palm along z
    np.testing.assert_allclose(native_to_tcp_pose(T, VGN_FRAME, 0.0)[:3, 3], tips, atol=1e-12)
    np.testing.assert_allclose(native_to_tcp_pose(T, VGN_FRAME, 0.0195)[:3, 3], tips - 0.0195 * T[:3, 2], atol=1e-12)


def test_per_grasp_frames_need_an_advance():
    with pytest.raises(InvalidInputError, match="tip_advance_m"):
        native_to_tcp_pose(np.eye(4), GRASPNET_FRAME, 0.0)


def test_clip_width_keeps_proposals_valid():
    assert common.clip_width(0.3, BUILTIN_GRIPPER) == BUILTIN_GRIPPER.max_opening_m
    assert common.clip_width(0.0, BUILTIN_GRIPPER) == common.MIN_WIDTH_M
    assert common.clip_width(0.05, BUILTIN_GRIPPER) == 0.05


def test_nearest_rotation_repairs_float32_noise_and_check_rotations_rejects_shear():
    R = Rotation.random(10, random_state=1).as_matrix().astype(np.float32).astype(np.float64)
    fixed = common.check_rotations(R, "rows")
    err = np.abs(np.einsum("nji,njk->nik", fixed, fixed) - np.eye(3)).max()
    assert err < 1e-12 and np.allclose(fixed, R, atol=1e-6)
    sheared = R.copy()
    sheared[3, 0, 1] += 0.05
    with pytest.raises(InvalidInputError, match="row 3"):
        common.check_rotations(sheared, "rows")
    reflected = R.copy()
    reflected[2, :, 0] *= -1
    with pytest.raises(InvalidInputError, match="row 2"):
        common.check_rotations(reflected, "rows")


@pytest.mark.parametrize("bad", [np.eye(3), np.full((4, 4), np.nan), np.diag([1.0, 1.0, 1.0, 2.0]), np.diag([2.0, 1, 1, 1])])
def test_check_pose_rejects(bad):
    with pytest.raises(InvalidInputError, match="camera_pose"):
        common.check_pose(bad, "camera_pose")


def test_check_array_names_shape_and_nan_row():
    with pytest.raises(InvalidInputError, match=r"shape \(N, 3\)"):
        common.check_array(np.zeros((4, 2)), "points_m", (None, 3))
    with pytest.raises(InvalidInputError, match="row 2"):
        common.check_array(np.array([[0, 0, 0], [1, 1, 1], [np.nan, 0, 0]]), "points_m", (None, 3))


def test_select_threshold_keeps_order_and_top_k_sorts_by_score():
    props = [GraspProposal(np.eye(4), 0.05, score=s) for s in (0.2, 0.9, 0.5, 0.7)]
    assert [p.score for p in common.select(props, None, None)] == [0.2, 0.9, 0.5, 0.7]
    assert [p.score for p in common.select(props, 0.5, None)] == [0.9, 0.5, 0.7]
    assert [p.score for p in common.select(props, None, 2)] == [0.9, 0.7]


@pytest.mark.parametrize("value", [-0.01, 0.5, float("nan"), "x"])
def test_resolve_pad_offset_rejects(value):
    with pytest.raises(InvalidInputError, match="pad_offset_m"):
        common.resolve_pad_offset(value, BUILTIN_GRIPPER)


def test_resolve_pad_offset_defaults_to_gripper():
    assert common.resolve_pad_offset(None, BUILTIN_GRIPPER) == BUILTIN_GRIPPER.pad_offset_m
    assert common.resolve_pad_offset(0.0, BUILTIN_GRIPPER) == 0.0


@pytest.mark.parametrize("value", [0, -3, 1.5, True])
def test_check_top_k_rejects(value):
    with pytest.raises(InvalidInputError, match="top_k"):
        common.check_top_k(value)
