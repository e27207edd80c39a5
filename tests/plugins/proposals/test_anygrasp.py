"""AnyGrasp SDK output (a GraspGroup, camera frame) -> canonical proposals, lims, and the lazy SDK call."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from grasptune_sdk.errors import InvalidInputError, PluginError
from grasptune_sdk.plugins import Registry
from grasptune_sdk.types import BUILTIN_GRIPPER
from grasptune_plugins.proposals import anygrasp
from grasptune_plugins.proposals.anygrasp import AnyGraspAdapter
from grasptune_plugins.proposals.graspnet import proposals_to_rows

PAD = BUILTIN_GRIPPER.pad_offset_m
LIMS = [-0.19, 0.12, 0.02, 0.15, 0.0, 1.0]  # the SDK demo's workspace


def rows_at(translations: np.ndarray, seed: int = 0) -> np.ndarray:
    n = len(translations)
    R = Rotation.random(n, random_state=seed).as_matrix().reshape(n, 9)
    head = np.column_stack([np.linspace(0.9, 0.1, n), np.full(n, 0.05), np.full(n, 0.03), np.full(n, 0.02)])
    return np.column_stack([head, R, translations, np.full(n, -1.0)])


INSIDE = np.array([[0.0, 0.05, 0.5], [-0.19, 0.15, 1.0], [0.1, 0.1, 0.3]])  # second is on the boundary
OUTSIDE = np.array([[0.2, 0.05, 0.5], [0.0, 0.0, 0.5], [0.0, 0.05, 1.2]])


def test_round_trip():
    rows = rows_at(np.vstack([INSIDE, OUTSIDE]), seed=3)
    props = AnyGraspAdapter().from_array(rows)
    np.testing.assert_allclose(proposals_to_rows(props, rows[:, 3], height_m=0.03), rows, atol=1e-9)


def test_known_box_grasp_tcp_at_centre():
    # Camera looks at a 6 cm deep box centred 0.6 m ahead; a grasp on its visible face approaching along +z.
    centre = np.array([0.0, 0.08, 0.6])
    R = np.column_stack([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])  # approach z_cam, closing x_cam
    row = np.concatenate([[0.7, 0.06, 0.03, 0.03 + PAD], R.reshape(9), centre - [0, 0, 0.03], [-1]])
    (prop,) = AnyGraspAdapter().from_array(row[None])
    np.testing.assert_allclose(prop.pose[:3, 3], centre, atol=1e-12)
    np.testing.assert_allclose(prop.pose[:3, 1], [1, 0, 0], atol=1e-12)
    assert prop.source == "anygrasp"


def test_lims_filter_camera_frame_grasp_centres_in_order():
    rows = rows_at(np.vstack([OUTSIDE[:1], INSIDE, OUTSIDE[1:]]))
    kept = AnyGraspAdapter(lims=LIMS).from_array(rows)
    assert [p.score for p in kept] == list(rows[1:4, 0])
    assert len(AnyGraspAdapter().from_array(rows)) == 6  # no lims: every grasp
    # a call-level lims overrides the adapter's
    assert len(AnyGraspAdapter(lims=LIMS).from_array(rows, lims=[-1, 1, -1, 1, 0, 2])) == 6


def test_lims_apply_before_the_base_transform():
    rows = rows_at(INSIDE)
    T_base_cam = np.eye(4)
    T_base_cam[:3, 3] = (5.0, 5.0, 5.0)  # far away in the base frame; lims are camera-frame
    assert len(AnyGraspAdapter(lims=LIMS).from_array(rows, camera_pose=T_base_cam)) == 3


@pytest.mark.parametrize("bad", [[0, 1, 0, 1, 0], [0.1, 0.0, 0, 1, 0, 1], [0, 1, 0, np.nan, 0, 1]])
def test_malformed_lims(bad):
    with pytest.raises(InvalidInputError, match="lims"):
        AnyGraspAdapter(lims=bad)


def test_from_file(tmp_path):
    rows = rows_at(np.vstack([INSIDE, OUTSIDE]))
    np.save(tmp_path / "anygrasp.npy", rows)
    assert len(AnyGraspAdapter(lims=LIMS).from_file(str(tmp_path / "anygrasp.npy"))) == 3
    with pytest.raises(InvalidInputError, match=r"shape \(N, 17\)"):
        np.save(tmp_path / "bad.npy", rows[:, :10])
        AnyGraspAdapter().from_file(str(tmp_path / "bad.npy"))


class _FakeGraspGroup:
    def __init__(self, rows):
        self.grasp_group_array = rows

    def __len__(self):
        return len(self.grasp_group_array)


def install_fake_sdk(monkeypatch, rows):
    calls = {}

    class FakeAnyGrasp:
        def __init__(self, cfgs):
            calls["cfgs"] = cfgs

        def load_net(self):
            calls["loaded"] = True

        def get_grasp(self, points, colors, lims=None, **flags):
            calls.update(points=points, colors=colors, lims=lims, flags=flags)
            return _FakeGraspGroup(rows), object()

    monkeypatch.setitem(sys.modules, "gsnet", types.SimpleNamespace(AnyGrasp=FakeAnyGrasp))
    return calls


def test_live_sdk_call_is_lazy_and_converts(monkeypatch):
    rows = rows_at(np.vstack([INSIDE, OUTSIDE]))
    calls = install_fake_sdk(monkeypatch, rows)
    adapter = AnyGraspAdapter(weights="/licensed/checkpoint_detection.tar", lims=LIMS)
    points = np.random.default_rng(0).uniform(-0.1, 0.1, (100, 3)) + [0, 0, 0.5]
    props = adapter.from_points(points)
    assert calls["cfgs"].checkpoint_path == "/licensed/checkpoint_detection.tar"
    assert calls["cfgs"].max_gripper_width == pytest.approx(0.1)  # the SDK's cap, below the 0.116 opening
    assert calls["loaded"] and calls["lims"] == LIMS
    assert calls["points"].dtype == np.float32 and calls["colors"].shape == (100, 3)
    assert calls["flags"] == {"apply_object_mask": True, "dense_grasp": False, "collision_detection": True}
    assert len(props) == 3  # lims applied to the returned grasps as well


def test_live_sdk_missing_or_unlicensed(monkeypatch):
    monkeypatch.setitem(sys.modules, "gsnet", None)  # import gsnet -> ImportError
    with pytest.raises(PluginError, match="AnyGrasp SDK"):
        AnyGraspAdapter(weights="x.tar").from_points(np.zeros((10, 3)))
    install_fake_sdk(monkeypatch, rows_at(INSIDE))
    with pytest.raises(InvalidInputError, match="weights"):
        AnyGraspAdapter().from_points(np.zeros((10, 3)))


def test_register():
    registry = Registry()
    anygrasp.register(registry)
    assert registry.get("proposal", "anygrasp") is AnyGraspAdapter
