"""VGN: strict weight load, forward pass, TSDF fusion of ray-cast depth, post-processing, adapter frames."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import torch

from grasptune_sdk.config import model_file
from grasptune_sdk.errors import CheckpointError, InvalidInputError
from grasptune_sdk.geometry import make_pose, rot_z
from grasptune_sdk.plugins import Registry
from grasptune_sdk.types import BUILTIN_GRIPPER
from grasptune_plugins.proposals import vgn
from grasptune_plugins.proposals.common import VGN_FRAME, native_to_tcp_pose, tcp_to_native_pose
from grasptune_plugins.proposals.vgn.adapter import VGNAdapter, grasp_to_proposal
from grasptune_plugins.proposals.vgn.network import VGNOutput, load_vgn, predict
from grasptune_plugins.proposals.vgn.postprocess import select_grasps
from grasptune_plugins.proposals.vgn.tsdf import VOXEL_SIZE_M, check_views, integrate

torch.set_num_threads(1)

try:
    import open3d as o3d
except ImportError:  # missing, or installed without the system libusb-1.0
    o3d = None
needs_open3d = pytest.mark.skipif(o3d is None, reason="open3d is not importable")

ORIGIN = np.array([0.4, -0.2, 0.7])  # cube corner in the world; the table top is 5 cm above it
TABLE_Z = ORIGIN[2] + 0.05
BOX_SIZE = np.array([0.04, 0.06, 0.08])
BOX_YAW = 0.3
BOX_CENTRE = ORIGIN + [0.15, 0.15, 0.05 + BOX_SIZE[2] / 2]
K = np.array([[540.0, 0, 320], [0, 540.0, 240], [0, 0, 1]])


def look_at(eye, target):
    """T_world_camera with OpenCV axes looking from eye at target, world z up."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return make_pose(np.column_stack([x, np.cross(z, x), z]), eye)


def corl2020_cameras():
    """VGN's evaluation views: 6 on a circle of radius 0.6 m, 30 deg from vertical, at the cube centre."""
    target = ORIGIN + [0.15, 0.15, 0.0]
    eyes = [target + 0.6 * np.array([math.sin(math.pi / 6) * math.cos(p), math.sin(math.pi / 6) * math.sin(p),
                                     math.cos(math.pi / 6)]) for p in np.arange(6) * 2 * math.pi / 6]
    return np.stack([look_at(e, target) for e in eyes])


def box_mesh(size, T):
    mesh = o3d.geometry.TriangleMesh.create_box(*size)
    mesh.translate(-np.asarray(size) / 2)
    mesh.transform(T)
    return o3d.t.geometry.TriangleMesh.from_legacy(mesh)


def render_depth(meshes, T_world_camera, width=640, height=480):
    """(V, H, W) z-depth in metres, 0 where no ray hits."""
    scene = o3d.t.geometry.RaycastingScene()
    for m in meshes:
        scene.add_triangles(m)
    out = []
    for T in T_world_camera:
        rays = scene.create_rays_pinhole(o3d.core.Tensor(K), o3d.core.Tensor(np.linalg.inv(T)), width, height)
        t_hit = scene.cast_rays(rays)["t_hit"].numpy()
        depth = t_hit * (rays.numpy()[..., 3:] @ T[:3, 2])
        out.append(np.where(np.isfinite(depth), depth, 0.0).astype(np.float32))
    return np.stack(out)


def table_mesh():
    return box_mesh((0.6, 0.6, 0.02), make_pose(np.eye(3), ORIGIN + [0.15, 0.15, 0.04]))


def box_distance(points_world):
    """Distance (m) from world points to the yawed box (0 inside)."""
    local = (np.atleast_2d(points_world) - BOX_CENTRE) @ rot_z(BOX_YAW)
    return np.linalg.norm(np.maximum(np.abs(local) - BOX_SIZE / 2, 0.0), axis=1)


@pytest.fixture(scope="module")
def net():
    return load_vgn()


@pytest.fixture(scope="module")
def box_views():
    cams = corl2020_cameras()
    depth = render_depth([table_mesh(), box_mesh(BOX_SIZE, make_pose(rot_z(BOX_YAW), BOX_CENTRE))], cams)
    return depth, cams


def test_strict_load_and_parameter_count(net):
    assert sum(p.numel() for p in net.parameters()) == 313_238
    state = torch.load(model_file("vgn/vgn_conv.pth"), map_location="cpu", weights_only=True)
    assert set(state) == set(net.state_dict())


def test_wrong_checkpoint_is_rejected(tmp_path, net):
    state = dict(net.state_dict())
    state.pop("conv_width.bias")
    torch.save(state, tmp_path / "broken.pth")
    with pytest.raises(CheckpointError, match="conv_width.bias"):
        load_vgn(tmp_path / "broken.pth")


def test_forward_shapes_and_ranges(net):
    grid = np.random.default_rng(0).uniform(0, 1, (40, 40, 40))
    out = predict(net, grid)
    assert out.quality.shape == out.width_vox.shape == (40, 40, 40) and out.quat_xyzw.shape == (40, 40, 40, 4)
    assert 0.0 <= out.quality.min() and out.quality.max() <= 1.0
    np.testing.assert_allclose(np.linalg.norm(out.quat_xyzw, axis=-1), 1.0, atol=1e-5)
    t0 = time.perf_counter()
    predict(net, grid)
    assert time.perf_counter() - t0 < 5.0  # ~0.13 s on one core; generous for a loaded CI machine
    with pytest.raises(InvalidInputError, match="tsdf"):
        predict(net, grid[:39])


def synthetic_output(peaks, width_vox=6.0):
    quality = np.zeros((40, 40, 40))
    for idx, q in peaks:
        quality[idx] = q
    quat = np.zeros((40, 40, 40, 4))
    quat[..., 3] = 1.0  # identity (x, y, z, w)
    return VGNOutput(quality, quat, np.full((40, 40, 40), width_vox))


def test_postprocess_mask_nms_width_and_positions():
    tsdf = np.zeros((40, 40, 40))
    tsdf[:, :, 10:] = 0.8  # observed free space above k = 10
    tsdf[:, :, 9] = 0.5  # the surface
    # Sharp spikes are smoothed (sigma 1 voxel) to ~0.06 of their height, so use blobs.
    out = synthetic_output([])
    out.quality[18:23, 18:23, 10:15] = 0.99  # a plateau above the surface: one grasp survives NMS
    out.quality[5:8, 5:8, 0:3] = 0.99  # unobserved (tsdf 0) and far from free space: masked
    grasps = select_grasps(out, tsdf)
    assert len(grasps) >= 1
    assert all(18 <= g.index[0] <= 22 and 18 <= g.index[1] <= 22 and 10 <= g.index[2] <= 14 for g in grasps)
    g = grasps[0]
    np.testing.assert_allclose(g.position_task_m, np.array(g.index) * VOXEL_SIZE_M)  # no +0.5
    assert g.width_m == pytest.approx(6.0 * VOXEL_SIZE_M)
    np.testing.assert_allclose(g.rotation, np.eye(3), atol=1e-12)
    narrow = synthetic_output([])
    narrow.quality[18:23, 18:23, 10:15] = 0.99
    narrow.width_vox[:] = 1.0  # below the 1.33-voxel minimum
    assert select_grasps(narrow, tsdf) == []
    assert select_grasps(out, tsdf, threshold=0.995) == []


def test_vgn_native_round_trip_and_palm_convention():
    T = make_pose(rot_z(0.4), [0.1, 0.2, 0.05])
    T_tcp = native_to_tcp_pose(T, VGN_FRAME, BUILTIN_GRIPPER.pad_offset_m)
    np.testing.assert_allclose(tcp_to_native_pose(T_tcp, VGN_FRAME, BUILTIN_GRIPPER.pad_offset_m), T, atol=1e-12)
    np.testing.assert_allclose(T_tcp[:3, 3] - T[:3, 3], [0, 0, 0.05 - BUILTIN_GRIPPER.pad_offset_m], atol=1e-12)


@needs_open3d
def test_tsdf_values_follow_vgn_mapping(box_views):
    depth, cams = box_views
    grid = integrate(check_views(depth, K, cams, ORIGIN)).values
    assert grid.shape == (40, 40, 40) and grid.dtype == np.float32
    assert grid.min() >= 0.0 and grid.max() < 1.0
    # A column through the table away from the box: below 0.5 just under the top, above 0.5 just over it.
    i, j = 5, 35
    k_table = int((TABLE_Z - ORIGIN[2]) / VOXEL_SIZE_M)  # the voxel holding the table top (k = 6)
    assert grid[i, j, k_table - 1] < 0.5 < grid[i, j, k_table + 1]
    assert grid[i, j, 30] == 0.0  # free space beyond the truncation band


@needs_open3d
def test_box_scene_gives_top_down_grasp_on_the_box(net, box_views):
    depth, cams = box_views
    adapter = VGNAdapter()
    adapter._net = net
    props = adapter.from_views(depth, K, cams, ORIGIN)
    assert len(props) >= 1
    assert [p.score for p in props] == sorted((p.score for p in props), reverse=True)
    distances = box_distance(np.array([p.pose[:3, 3] for p in props]))
    assert np.all(distances < 0.03)
    best = props[0]
    assert best.score > 0.9 and best.pose[2, 2] < -0.9  # top-down approach
    # fingers either side: the box centre lies between the pads along the closing axis, the pads outside
    offset = BOX_CENTRE - best.pose[:3, 3]
    assert abs(offset @ best.pose[:3, 1]) < best.width_m / 2
    pads = best.pose[:3, 3] + np.outer([-0.5, 0.5], best.width_m * best.pose[:3, 1])
    assert np.all(box_distance(pads) > 0.0)


@needs_open3d
def test_table_only_gives_no_grasp(net):
    cams = corl2020_cameras()
    adapter = VGNAdapter()
    adapter._net = net
    assert adapter.from_views(render_depth([table_mesh()], cams), K, cams, ORIGIN) == []


@needs_open3d
def test_from_file_and_base_frame(tmp_path, net, box_views):
    depth, cams = box_views
    path = tmp_path / "views.npz"
    np.savez(path, depth=depth, K=K, T_world_camera=cams, workspace_origin=ORIGIN)
    adapter = VGNAdapter(top_k=1)
    adapter._net = net
    (world,) = adapter.from_file(str(path))
    T_base_world = make_pose(rot_z(math.pi / 2), [1.0, 0.0, 0.0])
    (base,) = adapter.from_file(str(path), camera_pose=T_base_world)
    np.testing.assert_allclose(base.pose, T_base_world @ world.pose, atol=1e-9)


def test_grasp_to_proposal_clips_width():
    class G:
        width_m, quality = 0.2, 0.95

        def pose_task(self):
            return np.eye(4)

    prop = grasp_to_proposal(G(), np.eye(4), 0.0, BUILTIN_GRIPPER)
    assert prop.width_m == BUILTIN_GRIPPER.max_opening_m
    np.testing.assert_allclose(prop.pose[:3, 3], [0, 0, 0.05])  # pad offset 0: TCP at VGN's fingertip ends


def test_malformed_inputs(tmp_path):
    cams = np.stack([np.eye(4)] * 2)
    depth = np.ones((2, 4, 5))
    with pytest.raises(InvalidInputError, match="depth"):
        check_views(np.ones((4, 5)), K, cams, ORIGIN)
    with pytest.raises(InvalidInputError, match="depth"):
        check_views(-depth, K, cams, ORIGIN)
    with pytest.raises(InvalidInputError, match="K"):
        check_views(depth, np.eye(4), cams, ORIGIN)
    with pytest.raises(InvalidInputError, match="T_world_camera"):
        check_views(depth, K, cams[:1], ORIGIN)
    skewed = cams.copy()
    skewed[1, 0, 1] = 0.3
    with pytest.raises(InvalidInputError, match=r"T_world_camera\[1\]"):
        check_views(depth, K, skewed, ORIGIN)
    with pytest.raises(InvalidInputError, match="workspace_origin"):
        check_views(depth, K, cams, ORIGIN[:2])
    np.savez(tmp_path / "partial.npz", depth=depth, K=K)
    with pytest.raises(InvalidInputError, match="T_world_camera"):
        VGNAdapter().from_file(str(tmp_path / "partial.npz"))
    nan_depth = depth.copy()
    nan_depth[0, 0, 0] = np.nan  # NaN depth means no return, not an error
    assert check_views(nan_depth, K, cams, ORIGIN).depth_m[0, 0, 0] == 0.0


def test_register():
    registry = Registry()
    vgn.register(registry)
    assert registry.names("proposal") == ["vgn"]
