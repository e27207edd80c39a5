"""Contact-GraspNet conversion: canonical frame, round trips, widths, saved NVlabs results, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import make_pose, rot_x, rot_z
from grasptune_sdk.types import BUILTIN_GRIPPER, GripperSpec
from grasptune_plugins.proposals.contact_graspnet import ContactGraspNetAdapter
from grasptune_plugins.proposals.contact_graspnet.convert import (
    FINGERTIP_DEPTH_M, PAD_CENTRE_DEPTH_M, cgn_to_tcp, executable_widths, load_saved_result, tcp_to_cgn,
)


def random_native(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([make_pose(R, rng.uniform(-0.5, 0.5, 3)) for R in Rotation.random(n, random_state=seed).as_matrix()])


def native_grasp(contact: np.ndarray, closing: np.ndarray, approach: np.ndarray, width_m: float) -> np.ndarray:
    """A CGN-convention pose built the way the network does: t = c - 0.1034 z + (w/2) x."""
    x = closing / np.linalg.norm(closing)
    z = approach - x * (approach @ x)
    z /= np.linalg.norm(z)
    return make_pose(np.column_stack([x, np.cross(z, x), z]), contact - PAD_CENTRE_DEPTH_M * z + width_m / 2 * x)


@pytest.mark.parametrize("pad_offset_m", [0.0, 0.0088, BUILTIN_GRIPPER.pad_offset_m])
def test_round_trip_native_canonical_native(pad_offset_m):
    native = random_native(40, seed=1)
    back = tcp_to_cgn(cgn_to_tcp(native, pad_offset_m), pad_offset_m)
    np.testing.assert_allclose(back, native, atol=1e-12)


def test_canonical_axes_and_origin():
    native = random_native(20, seed=2)
    for pad in (0.0, 0.0088, 0.0195):
        tcp = cgn_to_tcp(native, pad)
        R_n, R_t = native[:, :3, :3], tcp[:, :3, :3]
        np.testing.assert_allclose(R_t[:, :, 2], R_n[:, :, 2], atol=1e-12)  # approach = native z
        np.testing.assert_allclose(R_t[:, :, 1], R_n[:, :, 0], atol=1e-12)  # closing = native x (base_dir)
        np.testing.assert_allclose(R_t[:, :, 0], -R_n[:, :, 1], atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R_t), 1.0, atol=1e-12)
        advance = FINGERTIP_DEPTH_M - pad
        np.testing.assert_allclose(tcp[:, :3, 3], native[:, :3, 3] + advance * native[:, :3, 2], atol=1e-12)
    # Franka pad (0.0088 m) puts the TCP exactly where CGN puts the contact: 0.1034 m ahead.
    np.testing.assert_allclose(cgn_to_tcp(native, 0.0088)[:, :3, 3],
                               native[:, :3, 3] + PAD_CENTRE_DEPTH_M * native[:, :3, 2], atol=1e-12)


def test_synthetic_box_fingertips_straddle_the_object():
    """Top-down grasps across a 4 cm box, built as CGN builds them, land with fingers on both sides."""
    box_centre, half_width = np.array([0.3, -0.1, 0.04]), 0.02
    width = 2 * half_width
    adapter = ContactGraspNetAdapter(pad_offset_m=0.0088)
    for yaw in np.linspace(0, np.pi, 7):
        across = rot_z(yaw) @ np.array([1.0, 0.0, 0.0])
        contact = box_centre - half_width * across + np.array([0, 0, 0.01])  # on the near face, 3 cm up
        T = native_grasp(contact, across, np.array([0.0, 0.0, -1.0]), width)
        [g] = adapter._select(_to_props(adapter, T[None], [width]))
        tcp, y, z = g.pose[:3, 3], g.pose[:3, 1], g.pose[:3, 2]
        left, right = tcp - g.width_m / 2 * y, tcp + g.width_m / 2 * y
        assert (left - box_centre) @ across == pytest.approx(-half_width, abs=1e-9)  # left pad on the near face
        assert (right - box_centre) @ across == pytest.approx(half_width, abs=1e-9)
        assert z @ (box_centre - (tcp - 0.05 * z)) > 0  # the approach points into the object
        np.testing.assert_allclose(tcp, contact + half_width * across, atol=1e-9)


def _to_props(adapter, poses, widths):
    from grasptune_plugins.proposals.contact_graspnet.convert import to_proposals

    return to_proposals(poses, np.ones(len(poses)), np.asarray(widths), adapter.gripper, adapter.pad_offset_m)


def test_width_rule_full_opening_for_nonpositive_and_clip_above():
    w = executable_widths(np.array([0.0, -0.01, 0.02, 0.5]), 4, 0.116)
    np.testing.assert_allclose(w, [0.116, 0.116, 0.02, 0.116])
    np.testing.assert_allclose(executable_widths(None, 3, 0.08), [0.08] * 3)
    small = GripperSpec(max_opening_m=0.05)
    props = ContactGraspNetAdapter(gripper=small)
    out = _to_props(props, random_native(3, 4), [0.0, 0.03, 0.07])
    assert [p.width_m for p in out] == pytest.approx([0.05, 0.03, 0.05])
    assert all(p.max_opening_m == 0.05 for p in out)


# -- saved NVlabs results ------------------------------------------------------------------------------

def _nvlabs_dicts(seed: int = 7):
    poses = {-1: random_native(5, seed), 3: random_native(2, seed + 1).astype(np.float32)}
    scores = {k: np.linspace(0.9, 0.2, len(v)) for k, v in poses.items()}
    contacts = {k: v[:, :3, 3] + PAD_CENTRE_DEPTH_M * v[:, :3, 2] for k, v in poses.items()}
    return poses, scores, contacts


def _save_pickled(path, with_openings=False):
    poses, scores, contacts = _nvlabs_dicts()
    extra = {"gripper_openings": {k: np.full(len(v), 0.05) for k, v in poses.items()}} if with_openings else {}
    # np.savez of a dict makes a 0-d object array: exactly what NVlabs' inference.py writes.
    np.savez(path, pred_grasps_cam=poses, scores=scores, contact_pts=contacts, **extra)
    return poses, scores


def test_saved_result_needs_the_pickle_opt_in(tmp_path):
    path = tmp_path / "predictions_scene.npz"
    _save_pickled(path)
    with pytest.raises(InvalidInputError) as err:
        ContactGraspNetAdapter().from_file(str(path))
    assert err.value.field == "allow_pickle" and "allow_pickle=True" in str(err.value)
    with pytest.raises(InvalidInputError):
        load_saved_result(path)


def test_saved_result_with_opt_in_converts_every_segment_in_order(tmp_path):
    path = tmp_path / "predictions_scene.npz"
    poses, scores = _save_pickled(path)
    T_base_cam = make_pose(rot_x(np.pi) @ rot_z(0.4), [0.4, 0.1, 0.8])
    props = ContactGraspNetAdapter(allow_pickle=True, pad_offset_m=0.0).from_file(str(path), camera_pose=T_base_cam)
    native = np.concatenate([poses[-1], poses[3].astype(np.float64)])
    assert len(props) == 7
    assert [p.score for p in props] == pytest.approx(np.concatenate([scores[-1], scores[3]]))
    expected = cgn_to_tcp(T_base_cam @ native, 0.0)
    np.testing.assert_allclose(np.stack([p.pose for p in props]), expected, atol=2e-6)  # float32 segment
    assert all(p.width_m == BUILTIN_GRIPPER.max_opening_m for p in props)  # no openings saved
    assert all(p.source == "contact-graspnet" for p in props)


def test_saved_openings_are_used_and_threshold_top_k_apply(tmp_path):
    path = tmp_path / "with_openings.npz"
    _save_pickled(path, with_openings=True)
    props = ContactGraspNetAdapter(allow_pickle=True).from_file(str(path))
    assert all(p.width_m == pytest.approx(0.05) for p in props)
    kept = ContactGraspNetAdapter(allow_pickle=True, threshold=0.5).from_file(str(path))
    assert [p.score for p in kept] == [p.score for p in props if p.score >= 0.5]
    best = ContactGraspNetAdapter(allow_pickle=True, top_k=3).from_file(str(path))
    assert [p.score for p in best] == sorted((p.score for p in props), reverse=True)[:3]


def test_plain_numeric_result_loads_without_pickle(tmp_path):
    path = tmp_path / "plain.npz"
    native = random_native(4, 9)
    np.savez(path, pred_grasps_cam=native, scores=np.full(4, 0.7), contact_pts=native[:, :3, 3])
    [seg] = load_saved_result(path)
    assert seg.segment_id == -1 and seg.openings_m is None
    assert len(ContactGraspNetAdapter().from_file(str(path))) == 4


@pytest.mark.parametrize("broken, field", [
    ({"drop": "contact_pts"}, "contact_pts"),
    ({"scores": np.full(3, 0.5)}, "scores[-1]"),
    ({"scores": np.array([0.5, np.nan, 0.5, 0.5])}, "scores[-1]"),
    ({"pred_grasps_cam": np.ones((4, 4, 4))}, "pred_grasps_cam[-1]"),
    ({"pred_grasps_cam": np.ones((4, 3, 4))}, "pred_grasps_cam[-1]"),
])
def test_malformed_saved_results_name_the_key(tmp_path, broken, field):
    native = random_native(4, 10)
    arrays = {"pred_grasps_cam": native, "scores": np.full(4, 0.7), "contact_pts": native[:, :3, 3]}
    arrays.pop(broken.pop("drop", None), None)
    arrays.update(broken)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(InvalidInputError) as err:
        ContactGraspNetAdapter().from_file(str(path))
    assert err.value.field == field


@pytest.mark.parametrize("kwargs, field", [
    ({"pad_offset_m": -0.01}, "pad_offset_m"),
    ({"pad_offset_m": "x"}, "pad_offset_m"),
    ({"threshold": float("nan")}, "threshold"),
    ({"top_k": 0}, "top_k"),
    ({"gripper": "franka"}, "gripper"),
])
def test_bad_adapter_options(kwargs, field):
    with pytest.raises(InvalidInputError) as err:
        ContactGraspNetAdapter(**kwargs)
    assert err.value.field == field


def test_bad_paths_and_camera_pose(tmp_path):
    adapter = ContactGraspNetAdapter()
    with pytest.raises(InvalidInputError) as err:
        adapter.from_file(str(tmp_path / "missing.npz"))
    assert err.value.field == "path"
    (tmp_path / "cloud.ply").write_text("ply")
    with pytest.raises(InvalidInputError):
        adapter.from_file(str(tmp_path / "cloud.ply"))
    native = random_native(2, 11)
    path = tmp_path / "ok.npz"
    np.savez(path, pred_grasps_cam=native, scores=np.ones(2), contact_pts=native[:, :3, 3])
    for bad in (np.eye(3), np.full((4, 4), np.nan), np.diag([1.0, 1.0, -1.0, 1.0])):
        with pytest.raises(InvalidInputError) as err:
            adapter.from_file(str(path), camera_pose=bad)
        assert err.value.field == "camera_pose"


def test_registration():
    from grasptune_sdk.plugins import Registry
    from grasptune_plugins.proposals.contact_graspnet import register

    registry = Registry()
    register(registry)
    assert registry.get("proposal", "contact-graspnet") is ContactGraspNetAdapter
    assert ContactGraspNetAdapter.requires == ("torch",)
