"""Built-in antipodal generator on synthetic clouds: through the object, collision-free, deterministic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import make_pose, rot_z
from grasptune_sdk.plugins import Registry
from grasptune_sdk.types import BUILTIN_GRIPPER as G
from grasptune_plugins.proposals import antipodal
from grasptune_plugins.proposals.antipodal import AntipodalAdapter

TABLE_Z = 0.02
CYL_CENTRE = np.array([0.5, 0.1, TABLE_Z])  # centre of the cylinder's base
CYL_R, CYL_H = 0.025, 0.10


def cylinder_cloud(radius=CYL_R, height=CYL_H, seed=1):
    rng = np.random.default_rng(seed)
    th, z = rng.uniform(0, 2 * np.pi, 3000), rng.uniform(0, height, 3000)
    side = np.column_stack([radius * np.cos(th), radius * np.sin(th), z])
    r, t = radius * np.sqrt(rng.uniform(0, 1, 600)), rng.uniform(0, 2 * np.pi, 600)
    top = np.column_stack([r * np.cos(t), r * np.sin(t), np.full(600, height)])
    return np.vstack([side, top]) + CYL_CENTRE


def table_cloud(hole_radius, seed=2):
    xy = np.random.default_rng(seed).uniform(-0.15, 0.15, (3000, 2)) + CYL_CENTRE[:2]
    xy = xy[np.linalg.norm(xy - CYL_CENTRE[:2], axis=1) > hole_radius]
    return np.column_stack([xy, np.full(len(xy), TABLE_Z)])


def box_cloud(size, yaw, centre, n_per_face=700, seed=3):
    """Points on the five visible faces (no bottom) of a yawed box, world frame."""
    rng = np.random.default_rng(seed)
    half = np.asarray(size) / 2
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            if axis == 2 and sign == -1:
                continue
            p = rng.uniform(-half, half, (n_per_face, 3))
            p[:, axis] = sign * half[axis]
            faces.append(p)
    return np.vstack(faces) @ rot_z(yaw).T + centre


def points_in_gripper(T, width_m, points):
    """Independent check: cloud points inside the finger or palm boxes of the built-in gripper."""
    local = (points - T[:3, 3]) @ T[:3, :3]
    x, y, z = local.T
    finger = (np.abs(x) <= G.pad_width_m / 2) & (np.abs(y) >= width_m / 2) & (np.abs(y) <= width_m / 2 + G.finger_thickness_m)
    finger &= (z >= -G.palm_to_pad_centre_m) & (z <= G.pad_offset_m)
    palm = (z < -G.palm_to_pad_centre_m) & (z >= -G.palm_to_pad_centre_m - 0.03) & (np.abs(x) <= 0.02)
    palm &= np.abs(y) <= G.max_opening_m / 2 + G.finger_thickness_m
    return int(np.count_nonzero(finger | palm))


def closing_line_to_axis(T, max_standoff_m=0.015):
    """Distance (m) from the cylinder's vertical axis to the closing line (TCP + t * y), minimised over
    the line moved forward by up to ``max_standoff_m`` along the approach (the generator may back off)."""
    normal = np.cross(T[:3, 1], [0.0, 0.0, 1.0])
    forward = T[:3, 3] + np.outer(np.linspace(0.0, max_standoff_m, 31), T[:3, 2])
    return float(np.min(np.abs((forward - CYL_CENTRE) @ normal)) / np.linalg.norm(normal))


def lowest_gripper_z(T, width_m):
    """World z of the lowest finger or palm box corner (same boxes as points_in_gripper)."""
    outer = width_m / 2 + G.finger_thickness_m
    fingers = [(sx * G.pad_width_m / 2, sy * y, z) for sx in (-1, 1) for sy in (-1, 1)
               for y in (width_m / 2, outer) for z in (-G.palm_to_pad_centre_m, G.pad_offset_m)]
    palm_y = G.max_opening_m / 2 + G.finger_thickness_m
    palm = [(sx * 0.02, sy * palm_y, z) for sx in (-1, 1) for sy in (-1, 1)
            for z in (-G.palm_to_pad_centre_m, -G.palm_to_pad_centre_m - 0.03)]
    corners = np.array(fingers + palm)
    return float((corners @ T[:3, :3].T + T[:3, 3])[:, 2].min())


@pytest.fixture(scope="module")
def cylinder_scene():
    cloud = np.vstack([cylinder_cloud(), table_cloud(CYL_R)])
    return cloud, AntipodalAdapter().from_points(cloud, rng_seed=0, table_height_m=TABLE_Z)


def test_cylinder_grasps_go_through_the_object_collision_free(cylinder_scene):
    cloud, props = cylinder_scene
    assert 5 <= len(props) <= 20
    assert [p.score for p in props] == sorted((p.score for p in props), reverse=True)
    for p in props:
        T = p.pose
        assert closing_line_to_axis(T) < 0.005  # the jaws close across the cylinder, through its axis
        assert np.linalg.norm(T[:2, 3] - CYL_CENTRE[:2]) < CYL_R  # TCP inside (a standoff may shift it)
        assert TABLE_Z < T[2, 3] < TABLE_Z + CYL_H
        assert abs(T[2, 1]) < 0.1  # closing axis horizontal, across the cylinder
        assert 2 * CYL_R < p.width_m <= G.max_opening_m
        for side in (-1, 1):  # each pad face is outside the cylinder, on opposite sides
            pad = T[:3, 3] + side * p.width_m / 2 * T[:3, 1]
            assert np.linalg.norm(pad[:2] - CYL_CENTRE[:2]) > CYL_R
        assert points_in_gripper(T, p.width_m, cloud) == 0
        assert lowest_gripper_z(T, p.width_m) > TABLE_Z
        assert 0.0 < p.score <= 1.0 and p.source == "antipodal"


def test_top_down_preferred_when_free(cylinder_scene):
    _, props = cylinder_scene
    high = [p for p in props if p.pose[2, 3] > TABLE_Z + CYL_H - G.palm_to_pad_centre_m + 0.005]
    assert high and all(p.pose[2, 2] < -0.99 for p in high)  # palm clears the top: approach straight down


def test_deterministic_for_a_seed(cylinder_scene):
    cloud, props = cylinder_scene
    again = AntipodalAdapter().from_points(cloud, rng_seed=0, table_height_m=TABLE_Z)
    assert len(again) == len(props) and all(np.array_equal(a.pose, b.pose) for a, b in zip(again, props))
    other = AntipodalAdapter().from_points(cloud, rng_seed=1, table_height_m=TABLE_Z)
    assert not all(np.array_equal(a.pose, b.pose) for a, b in zip(other, props))


def test_box_grasps_close_across_faces():
    size, yaw, centre = np.array([0.04, 0.06, 0.08]), 0.3, np.array([0.3, -0.2, 0.04])
    cloud = box_cloud(size, yaw, centre)
    props = AntipodalAdapter(top_k=10).from_points(cloud, rng_seed=0)
    assert len(props) >= 3
    box_axes = rot_z(yaw)
    cone = math.cos(math.atan(0.5))
    for p in props:
        local = box_axes.T @ (p.pose[:3, 3] - centre)
        assert np.all(np.abs(local) <= size / 2 + 1e-9)  # TCP inside the box
        alignment = np.abs(box_axes.T @ p.pose[:3, 1])
        axis = int(np.argmax(alignment))
        assert alignment[axis] >= cone and size[axis] < G.max_opening_m  # across two opposite faces
        assert p.width_m >= size[axis] * alignment[axis]
        assert points_in_gripper(p.pose, p.width_m, cloud) == 0


def test_object_wider_than_the_gripper_gives_nothing():
    cloud = cylinder_cloud(radius=0.07, height=0.05)
    assert AntipodalAdapter().from_points(cloud, rng_seed=0) == []


def test_table_points_are_obstacles_without_a_table_height():
    # A flat patch alone: every pair lies in the plane, so no friction-cone pair exists.
    assert AntipodalAdapter().from_points(table_cloud(0.0), rng_seed=0) == []


def test_threshold_top_k_and_pad_offset():
    cloud = np.vstack([cylinder_cloud(), table_cloud(CYL_R)])
    assert len(AntipodalAdapter(top_k=3).from_points(cloud, table_height_m=TABLE_Z)) == 3
    assert all(p.score >= 0.95 for p in AntipodalAdapter(threshold=0.95).from_points(cloud, table_height_m=TABLE_Z))
    # A shorter fingertip reach (pad offset 0) never makes a collision-free grasp collide.
    assert AntipodalAdapter(pad_offset_m=0.0).from_points(cloud, table_height_m=TABLE_Z)


def test_from_file_with_camera_pose(tmp_path, cylinder_scene):
    cloud, props = cylinder_scene
    T_base_cloud = make_pose(rot_z(0.7), [0.2, -0.1, 0.0])
    T_cloud_base = np.linalg.inv(T_base_cloud)
    np.savez(tmp_path / "cloud.npz", points=cloud @ T_cloud_base[:3, :3].T + T_cloud_base[:3, 3], table_height_m=TABLE_Z)
    loaded = AntipodalAdapter().from_file(str(tmp_path / "cloud.npz"), camera_pose=T_base_cloud)
    assert len(loaded) >= 5
    assert all(closing_line_to_axis(p.pose) < 0.005 for p in loaded)
    np.save(tmp_path / "cloud.npy", cloud)
    assert AntipodalAdapter().from_file(str(tmp_path / "cloud.npy"))


@pytest.mark.parametrize(
    "points, match",
    [(np.zeros((50, 2)), r"shape \(N, 3\)"), (np.zeros((5, 3)), "points"),
     (np.vstack([np.zeros((40, 3)), [[np.nan, 0, 0]]]), "row 40")],
)
def test_malformed_points(points, match):
    with pytest.raises(InvalidInputError, match=match):
        AntipodalAdapter().from_points(points)


@pytest.mark.parametrize("table", [float("nan"), "high"])
def test_malformed_table_height(table):
    with pytest.raises(InvalidInputError, match="table_height_m"):
        AntipodalAdapter().from_points(cylinder_cloud(), table_height_m=table)


def test_malformed_file(tmp_path):
    np.savez(tmp_path / "x.npz", cloud=np.zeros((30, 3)))
    with pytest.raises(InvalidInputError, match="points"):
        AntipodalAdapter().from_file(str(tmp_path / "x.npz"))


def test_register():
    registry = Registry()
    antipodal.register(registry)
    assert registry.get("proposal", "antipodal") is AntipodalAdapter
