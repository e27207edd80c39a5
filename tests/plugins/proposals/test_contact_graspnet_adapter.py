"""The contact-graspnet adapter end to end: the network on a synthetic box scene, frames, files, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import invert, make_pose, rot_x, rot_z
from grasptune_sdk.types import BUILTIN_GRIPPER
from grasptune_plugins.proposals.common import MIN_WIDTH_M
from grasptune_plugins.proposals.contact_graspnet import ContactGraspNetAdapter
from grasptune_plugins.proposals.contact_graspnet.convert import FINGERTIP_DEPTH_M, PAD_CENTRE_DEPTH_M
from grasptune_plugins.proposals.contact_graspnet.inference import input_rows

BOX_SIZE_M = np.array([0.03, 0.06, 0.08])
SCENE_ORIGIN_M = np.array([0.45, -0.2, 0.1])  # table top centre in the base frame: the adapter must centre


def box_scene(n: int = 20000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A z-up table patch (0.5 m square, half the points) with a 3x6x8 cm box standing on it.

    Returns the cloud in random order (base frame) and the box centre.
    """
    rng = np.random.default_rng(seed)
    n_box = n // 2
    faces = [(2, 1), (0, 1), (0, -1), (1, 1), (1, -1)]  # every face but the bottom
    areas = np.array([np.prod(np.delete(BOX_SIZE_M, axis)) for axis, _ in faces])
    face = rng.choice(len(faces), n_box, p=areas / areas.sum())
    box = rng.uniform(-0.5, 0.5, (n_box, 3)) * BOX_SIZE_M
    for k, (axis, sign) in enumerate(faces):
        box[face == k, axis] = sign * BOX_SIZE_M[axis] / 2
    centre = SCENE_ORIGIN_M + np.array([0.05, -0.03, BOX_SIZE_M[2] / 2])
    box += centre
    table = np.column_stack([rng.uniform(-0.25, 0.25, (2 * n, 2)), np.zeros(2 * n)]) + SCENE_ORIGIN_M
    under = np.all(np.abs(table[:, :2] - centre[:2]) < BOX_SIZE_M[:2] / 2, axis=1)
    table = table[~under][: n - n_box]
    cloud = np.concatenate([box, table])
    return cloud[rng.permutation(len(cloud))], centre


@pytest.fixture(scope="module")
def adapter():
    ad = ContactGraspNetAdapter()
    try:
        ad.network()
    except InvalidInputError:
        pytest.skip("Contact-GraspNet weights not found (set $GRASPTUNE_MODELS)")
    return ad


@pytest.fixture(scope="module")
def scene(adapter):
    cloud, centre = box_scene()
    prediction = adapter.predict_raw(cloud, centre=True)
    return cloud, centre, prediction, adapter.proposals_from_prediction(prediction)


def test_every_candidate_in_generator_order_with_native_scores(scene):
    _, _, pred, props = scene
    assert len(props) == 2048
    np.testing.assert_allclose([p.score for p in props], pred.scores, atol=0)
    assert all(p.source == "contact-graspnet" for p in props)
    np.testing.assert_allclose(pred.centre_m, scene[0].mean(axis=0))


def test_tcp_sits_between_the_fingers_relative_to_the_contact(scene):
    """TCP = contact + (w/2) y + (a - 0.1034) z: the contact is on the left pad (-y), at the pad depth."""
    _, _, pred, props = scene
    contacts = pred.contact_points.astype(np.float64) + pred.centre_m
    a = FINGERTIP_DEPTH_M - BUILTIN_GRIPPER.pad_offset_m
    checked = 0
    for p, c, w in zip(props, contacts, pred.widths_m):
        if 0 < w < BUILTIN_GRIPPER.max_opening_m:
            T = p.pose
            expected = c + (w / 2) * T[:3, 1] + (a - PAD_CENTRE_DEPTH_M) * T[:3, 2]
            np.testing.assert_allclose(T[:3, 3], expected, atol=2e-6)
            assert p.width_m == pytest.approx(max(float(w), MIN_WIDTH_M))  # proposals are never 0 wide
            checked += 1
        elif w <= 0:
            assert p.width_m == BUILTIN_GRIPPER.max_opening_m  # unreliable width: open fully
    assert checked > 100


def test_good_grasps_on_the_box_put_the_fingers_around_it(scene):
    _, centre, pred, props = scene
    contacts = pred.contact_points.astype(np.float64) + pred.centre_m
    on_box = np.all(np.abs(contacts - centre) <= BOX_SIZE_M / 2 + 1e-6, axis=1)
    good = pred.scores >= 0.5
    # The network itself: a good share of its confident grasps are on the object, not the table.
    assert on_box[good].sum() >= 40 and on_box[good].mean() >= 0.4
    straddle, toward, predicted, predicted_straddle = 0, 0, 0, 0
    for i in np.flatnonzero(good & on_box):
        p = props[i]
        tcp, y, z = p.pose[:3, 3], p.pose[:3, 1], p.pose[:3, 2]
        left, right = tcp - p.width_m / 2 * y, tcp + p.width_m / 2 * y
        between = (left - centre) @ y < 0 < (right - centre) @ y  # the box centre lies between the fingertips
        palm = tcp - 0.06 * z
        straddle += between
        toward += z @ (centre - palm) / np.linalg.norm(centre - palm) > 0.5  # the approach aims at the box
        if p.width_m < BUILTIN_GRIPPER.max_opening_m:  # the port's own width, not the full opening
            predicted += 1
            predicted_straddle += between
    n = int((good & on_box).sum())
    print(f"\n{int(good.sum())} grasps >= 0.5, {n} on the box: straddle {straddle}, toward {toward}, "
          f"with a predicted width {predicted} (straddle {predicted_straddle})")
    assert straddle >= 0.9 * n and toward >= 0.9 * n
    assert predicted >= 20 and predicted_straddle >= 0.85 * predicted


def test_threshold_and_top_k(adapter, scene):
    _, _, pred, props = scene
    kept = ContactGraspNetAdapter(threshold=0.5).proposals_from_prediction(pred)
    assert [p.score for p in kept] == [p.score for p in props if p.score >= 0.5]
    best = ContactGraspNetAdapter(top_k=5).proposals_from_prediction(pred)
    assert [p.score for p in best] == sorted((p.score for p in props), reverse=True)[:5]


def test_camera_pose_maps_a_camera_frame_cloud_to_base(adapter, scene, monkeypatch):
    """The network sees the cloud in the base frame (z up), and the proposals come back in that frame."""
    cloud, _, pred, props = scene
    T_base_cam = make_pose(rot_z(0.7) @ rot_x(2.6), [0.4, 0.3, 0.9])
    T_cam_base = invert(T_base_cam)
    cloud_cam = cloud @ T_cam_base[:3, :3].T + T_cam_base[:3, 3]
    fed = []

    def fake_predict(points_m, centre=False):
        fed.append((np.array(points_m), centre))
        return pred  # the base-frame prediction of the same scene

    monkeypatch.setattr(adapter, "predict_raw", fake_predict)
    out = adapter.from_points(cloud_cam, camera_pose=T_base_cam)
    [(points, centred)] = fed
    assert centred
    np.testing.assert_allclose(points, cloud, atol=1e-12)
    np.testing.assert_array_equal(np.stack([p.pose for p in out]), np.stack([p.pose for p in props]))


def test_from_file_npy_runs_the_network_on_the_saved_cloud(adapter, tmp_path, monkeypatch):
    cloud, _ = box_scene(n=3000, seed=4)
    np.save(tmp_path / "cloud.npy", cloud)
    seen = []
    monkeypatch.setattr(adapter, "from_points", lambda pts, camera_pose=None: seen.append((pts, camera_pose)) or [])
    T = make_pose(rot_z(0.3), [0.1, 0.0, 0.5])
    adapter.from_file(str(tmp_path / "cloud.npy"), camera_pose=T)
    [(pts, pose)] = seen
    np.testing.assert_array_equal(pts, cloud)
    assert pose is T


def test_large_clouds_are_subsampled_deterministically():
    rows = input_rows(50000)
    assert len(rows) == 20000 and len(np.unique(rows)) == 20000 and rows.max() < 50000
    np.testing.assert_array_equal(rows, input_rows(50000))
    assert not np.all(np.diff(rows) > 0)  # draw order, not sorted: the network expects random order
    np.testing.assert_array_equal(input_rows(20000), np.arange(20000))


@pytest.mark.parametrize("points", [
    np.zeros((3000, 4)), np.zeros(3000), np.zeros((100, 3)), "cloud",
    np.where(np.arange(9000).reshape(3000, 3) == 7, np.nan, 0.0),
])
def test_malformed_clouds_are_rejected_before_the_network(points, tmp_path):
    unloadable = tmp_path / "not_a_checkpoint.pth"  # exists, so only loading it could fail: it is never loaded
    unloadable.write_bytes(b"x")
    with pytest.raises(InvalidInputError) as err:
        ContactGraspNetAdapter(weights=str(unloadable)).from_points(points)
    assert err.value.field == "points_m"


def test_missing_weights_are_reported_when_the_adapter_is_built():
    with pytest.raises(InvalidInputError) as err:
        ContactGraspNetAdapter(weights="/nonexistent/dir")
    assert err.value.field == "weights" and "/nonexistent/dir" in str(err.value)


def test_propose_sim_on_a_simulated_scene(adapter):
    from grasptune_sdk.sim import EpisodeSpec, SimWorld

    with SimWorld() as world:
        scene = world.reset(EpisodeSpec(category="banana", seed=1, occlusion=0.0))
        props = adapter.propose_sim(world, scene, np.random.default_rng(1))
        scores = [p.score for p in props]
        assert scores == sorted(scores, reverse=True) and len(props) == 2048
        assert any(world.screen(p).admitted for p in props[:50])
