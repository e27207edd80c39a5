"""GraspNet / graspnetAPI GraspGroup rows -> canonical TCP proposals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import make_pose, rot_x
from grasptune_sdk.plugins import Registry
from grasptune_sdk.types import BUILTIN_GRIPPER
from grasptune_plugins.proposals import graspnet
from grasptune_plugins.proposals.common import MIN_WIDTH_M
from grasptune_plugins.proposals.graspnet import GraspNetAdapter, proposals_to_rows

PAD = BUILTIN_GRIPPER.pad_offset_m


def make_row(score, width, depth, R, t, height=0.02, obj=-1.0):
    return np.concatenate([[score, width, height, depth], np.asarray(R).reshape(9), t, [obj]])


def random_rows(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    R = Rotation.random(n, random_state=seed).as_matrix()
    return np.stack([
        make_row(rng.uniform(0, 1.2), rng.uniform(0.01, 0.1), rng.choice([0.01, 0.02, 0.03, 0.04]), r,
                 rng.uniform([-0.3, -0.3, 0.3], [0.3, 0.3, 1.0]))
        for r in R
    ])


# A 4 x 8 x 6 cm box 0.6 m in front of a camera that looks straight at its 4 x 8 face (camera z = depth).
BOX_CENTRE_CAM = np.array([0.05, -0.02, 0.6])
BOX_HALF = np.array([0.02, 0.04, 0.03])


def box_top_down_row(depth: float, width: float = 0.06) -> np.ndarray:
    """Approach along camera +z (into the box), closing along camera x, centre on the visible face."""
    approach, closing = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    R = np.column_stack([approach, closing, np.cross(approach, closing)])
    surface_point = BOX_CENTRE_CAM - np.array([0.0, 0.0, BOX_HALF[2]])
    return make_row(0.8, width, depth, R, surface_point)


def test_round_trip_rows_to_proposals_to_rows():
    rows = random_rows(40, seed=7)
    T_base_cam = make_pose(Rotation.random(random_state=2).as_matrix(), [0.4, -0.1, 0.9])
    props = GraspNetAdapter().from_array(rows, camera_pose=T_base_cam)
    back = proposals_to_rows(props, depth_m=rows[:, 3], camera_pose=T_base_cam, height_m=0.02)
    np.testing.assert_allclose(back, rows, atol=1e-9)


def test_known_box_tcp_at_box_centre_fingers_either_side():
    # depth = half the box + the pad offset puts the executing pad centres at the box centre.
    row = box_top_down_row(depth=BOX_HALF[2] + PAD)
    (prop,) = GraspNetAdapter().from_array(row[None])
    T = prop.pose
    np.testing.assert_allclose(T[:3, 3], BOX_CENTRE_CAM, atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0, 0, 1], atol=1e-12)  # approach into the box
    np.testing.assert_allclose(abs(T[:3, 1] @ [1, 0, 0]), 1.0, atol=1e-12)  # closing across the 4 cm side
    for side in (-1, 1):
        pad_centre = T[:3, 3] + side * prop.width_m / 2 * T[:3, 1]
        local = np.abs(pad_centre - BOX_CENTRE_CAM)
        assert local[0] > BOX_HALF[0]  # outside the box, one finger each side along x
        assert np.all(local[1:] <= BOX_HALF[1:])
    # fingertip ends land where GraspNet's do: depth ahead of the grasp centre
    tips = T[:3, 3] + PAD * T[:3, 2]
    np.testing.assert_allclose(tips, row[13:16] + row[3] * np.array([0, 0, 1]), atol=1e-12)


def test_depth_is_honoured_per_row_and_pad_offset_zero_is_fingertips():
    rows = np.stack([box_top_down_row(0.01), box_top_down_row(0.04)])
    a, b = GraspNetAdapter(pad_offset_m=0.0).from_array(rows)
    assert b.pose[2, 3] - a.pose[2, 3] == pytest.approx(0.03)
    assert a.pose[2, 3] == pytest.approx(BOX_CENTRE_CAM[2] - BOX_HALF[2] + 0.01)


def test_camera_pose_maps_into_base_frame():
    # camera 1 m above the table looking down: camera z = base -z
    T_base_cam = make_pose(rot_x(math.pi), [0.5, 0.0, 1.0])
    (prop,) = GraspNetAdapter().from_array(box_top_down_row(BOX_HALF[2] + PAD)[None], camera_pose=T_base_cam)
    np.testing.assert_allclose(prop.pose[:3, 3], T_base_cam[:3, :3] @ BOX_CENTRE_CAM + T_base_cam[:3, 3], atol=1e-12)
    np.testing.assert_allclose(prop.pose[:3, 2], [0, 0, -1], atol=1e-12)  # top-down in the base frame


def test_widths_clipped_to_gripper_and_scores_native_in_file_order():
    rows = np.stack([box_top_down_row(0.02, width=0.15), box_top_down_row(0.02, width=0.001)])
    rows[:, 0] = [1.7, 0.3]  # baseline scores may exceed 1
    props = GraspNetAdapter().from_array(rows)
    assert [p.width_m for p in props] == [BUILTIN_GRIPPER.max_opening_m, MIN_WIDTH_M]
    assert [p.score for p in props] == [1.7, 0.3]
    assert all(p.source == "graspnet" for p in props)


def test_threshold_and_top_k_only_when_asked():
    rows = random_rows(10, seed=1)
    assert len(GraspNetAdapter().from_array(rows)) == 10
    kept = GraspNetAdapter(threshold=0.5).from_array(rows)
    assert [p.score for p in kept] == [s for s in rows[:, 0] if s >= 0.5]
    top = GraspNetAdapter(top_k=3).from_array(rows)
    assert [p.score for p in top] == sorted(rows[:, 0], reverse=True)[:3]


def test_from_file_npy_and_npz(tmp_path):
    rows = random_rows(5, seed=2)
    np.save(tmp_path / "gg.npy", rows)
    np.savez(tmp_path / "gg.npz", grasp_group_array=rows)
    a = GraspNetAdapter().from_file(str(tmp_path / "gg.npy"))
    b = GraspNetAdapter().from_file(str(tmp_path / "gg.npz"))
    assert len(a) == 5 and all(np.array_equal(p.pose, q.pose) for p, q in zip(a, b))
    np.savez(tmp_path / "other.npz", foo=rows)
    with pytest.raises(InvalidInputError, match="grasp_group_array"):
        GraspNetAdapter().from_file(str(tmp_path / "other.npz"))
    with pytest.raises(InvalidInputError, match="path"):
        GraspNetAdapter().from_file(str(tmp_path / "missing.npy"))


def test_duck_typed_grasp_group_and_float32_rows():
    class FakeGraspGroup:
        grasp_group_array = random_rows(3, seed=3).astype(np.float32)

    props = GraspNetAdapter().from_array(FakeGraspGroup())
    assert len(props) == 3


def test_real_graspnetapi_grasp_group_if_installed():
    api = pytest.importorskip("graspnetAPI")
    rows = random_rows(4, seed=4)
    props = GraspNetAdapter().from_array(api.GraspGroup(rows))
    np.testing.assert_allclose([p.score for p in props], rows[:, 0])


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda r: r[:, :16], r"shape \(N, 17\)"),
        (lambda r: r[0], r"shape \(N, 17\)"),
        (lambda r: np.where(np.arange(17) == 5, np.nan, r), "non-finite value at row 0"),
        (lambda r: r + np.where(np.arange(17) == 4, 0.1, 0.0), "orthonormal"),
        (lambda r: r * np.where(np.arange(17) == 3, -1.0, 1.0), "depth"),
        (lambda r: r * np.where(np.arange(17) == 1, -1.0, 1.0), "width"),
        (lambda r: r * np.where(np.arange(17) == 1, 0.0, 1.0), r"rows\[0\]\.width"),  # zero width
        (lambda r: np.where(np.arange(17) == 1, 5.0, r), r"rows\[0\]\.width.*\(0, 0.5\] m"),  # 5 m: not a gripper
    ],
)
def test_malformed_rows_raise_one_line_error(mutate, match):
    rows = random_rows(3, seed=5)
    with pytest.raises(InvalidInputError, match=match) as info:
        GraspNetAdapter().from_array(mutate(rows))
    assert "\n" not in str(info.value)


def test_bad_camera_pose_and_options():
    rows = random_rows(2, seed=6)
    with pytest.raises(InvalidInputError, match="camera_pose"):
        GraspNetAdapter().from_array(rows, camera_pose=np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(InvalidInputError, match="threshold"):
        GraspNetAdapter(threshold=float("nan"))


def test_register_adds_proposal_kind():
    registry = Registry()
    graspnet.register(registry)
    assert registry.get("proposal", "graspnet") is GraspNetAdapter
