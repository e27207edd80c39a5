"""The pure-PyTorch Contact-GraspNet port: primitives against brute force, strict load, reference fixture.

The fixture (``shared/fixtures/contact_graspnet/002330_reference.npz``) is documented as made by cgn-pytorch
0.4.3 itself. FPS indices, contact points and the selection must match exactly; scores and widths (all 2048
candidates) and the selected grasps' poses and logits within 1e-5.

Raw logits, all-candidate poses and the head input are float32 results whose last bits depend on the BLAS
kernel, not on the formulation: the wheel's own ``CGN.forward`` run on this machine (PyG 2.8.1, spec section 7
kernels; ``test_contact_graspnet_wheel.py``) is bit-identical to this port on every array, and both differ
from the fixture by the same 2.4e-4 on the head input; changing only MKL's sgemm code path
(``MKL_CBWR=AVX2``) moves the head input by 2.0e-4. So those arrays are checked against a float64 evaluation
of the same network instead: the fixture must lie within float32 noise of it (any formulation slip moves
scores by ~1e-1) and this port must be no less accurate than the fixture.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from grasptune_sdk.config import models_dir
from grasptune_sdk.errors import InvalidInputError
from grasptune_plugins.proposals.contact_graspnet import pointnet2
from grasptune_plugins.proposals.contact_graspnet.inference import load_network, predict
from grasptune_plugins.proposals.contact_graspnet.network import HeadOutputs, assemble_grasps


def _fixture_path():
    try:
        path = models_dir().parent / "fixtures" / "contact_graspnet" / "002330_reference.npz"
    except InvalidInputError:
        pytest.skip("shared/models not found (set $GRASPTUNE_MODELS)")
    if not path.is_file():
        pytest.skip(f"{path} not found")
    return path


@pytest.fixture(scope="module")
def model():
    try:
        return load_network()
    except InvalidInputError:
        pytest.skip("Contact-GraspNet weights not found (set $GRASPTUNE_MODELS)")


@pytest.fixture(scope="module")
def reference():
    with np.load(_fixture_path()) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def prediction(model, reference):
    return predict(model, reference["input_points"], centre=False)


@pytest.fixture(scope="module")
def float64_outputs(model, reference) -> dict[str, np.ndarray]:
    """The same network, weights, neighbour sets and pose assembly, evaluated in float64 (about 9 s)."""
    points = torch.from_numpy(reference["input_points"])
    model64 = copy.deepcopy(model).double()
    with torch.inference_mode():
        heads = model64(points.double(), pointnet2.farthest_point_sample(points, 2048))
        poses, widths = assemble_grasps(heads)
    return {"point_features": heads.point_features.numpy(), "logits": heads.logits.numpy(),
            "scores": torch.sigmoid(heads.logits).numpy(), "poses": poses.numpy(), "widths": widths.numpy()}


# -- primitives ------------------------------------------------------------------------------------

def brute_fps(points: np.ndarray, count: int) -> list[int]:
    p = points.astype(np.float64)
    picks, nearest = [0], np.full(len(p), np.inf)
    for _ in range(count - 1):
        nearest = np.minimum(nearest, ((p - p[picks[-1]]) ** 2).sum(axis=1))
        picks.append(int(np.flatnonzero(nearest == nearest.max())[0]))
    return picks


def test_fps_matches_brute_force_and_breaks_ties_low():
    pts = np.random.default_rng(0).uniform(-0.3, 0.3, (700, 3)).astype(np.float32)
    assert pointnet2.farthest_point_sample(torch.from_numpy(pts), 64).tolist() == brute_fps(pts, 64)
    # A unit square: from corner 0 the diagonal corner 2 is farthest; corners 1 and 3 then tie (distance 1 to
    # both picks) and the lower index wins.
    square = torch.tensor([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=torch.float32)
    assert pointnet2.farthest_point_sample(square, 4).tolist() == [0, 2, 1, 3]


@pytest.mark.parametrize("dense_pairs", [pointnet2._DENSE_PAIRS, 0], ids=["dense", "binned"])
def test_ball_query_keeps_the_64_lowest_indices_inside_the_radius(dense_pairs, monkeypatch):
    monkeypatch.setattr(pointnet2, "_DENSE_PAIRS", dense_pairs)  # 0: every centre bin compared on its own
    rng = np.random.default_rng(1)
    src = np.concatenate([rng.normal(0, 0.01, (400, 3)), rng.uniform(-0.3, 0.3, (1600, 3))]).astype(np.float32)
    rng.shuffle(src)
    centres_idx = pointnet2.farthest_point_sample(torch.from_numpy(src), 200)
    ctr = src[centres_idx.numpy()]
    radii = (0.02, 0.05, 0.1)
    edges = pointnet2.ball_query(torch.from_numpy(src), torch.from_numpy(ctr), radii)
    d2 = ((src[None].astype(np.float64) - ctr[:, None].astype(np.float64)) ** 2).sum(-1)
    saw_cap = False
    for r, e in zip(radii, edges):
        for i in range(len(ctr)):
            inside = np.flatnonzero(d2[i] <= r * r)
            saw_cap |= len(inside) > 64
            assert e.source[e.centre == i].tolist() == inside[:64].tolist()
    assert saw_cap, "the scene must exercise the 64-neighbour cap"
    looped = pointnet2.add_self_loops(edges[0], len(ctr))
    assert looped.source[-len(ctr):].tolist() == list(range(len(ctr)))  # source row i joins centre i


def _edgewise_point_conv(conv, features, sources, centres, edges):
    """The plain formulation: the whole MLP on every edge, then the max (what PyG's PointNetConv does)."""
    message = sources[edges.source] - centres[edges.centre]
    if features is not None:
        message = torch.cat([features[edges.source], message], dim=1)
    out = conv.local_nn(message)
    pooled = torch.empty((centres.shape[0], out.shape[1]), dtype=out.dtype)
    return pooled.scatter_reduce_(0, edges.centre[:, None].expand_as(out), out, reduce="amax", include_self=False)


@pytest.mark.parametrize("n_features", [0, 13])
def test_point_conv_blocks_and_late_relu_bn_equal_the_edgewise_formulation(n_features):
    """Blocked edges with ReLU + BN after the max give the edge-wise result bit for bit, including BN
    channels with a negative scale (where the max becomes a min)."""
    torch.manual_seed(3)
    conv = pointnet2.PointConv([n_features + 3, 16, 24, 32])
    with torch.no_grad():
        for _, _, bn in conv.local_nn:
            bn.weight.copy_(torch.randn(bn.num_features))  # about half negative
            bn.bias.copy_(torch.randn(bn.num_features))
            bn.running_mean.copy_(torch.randn(bn.num_features) * 0.1)
            bn.running_var.copy_(torch.rand(bn.num_features) + 0.5)
    conv.eval()
    assert (conv.local_nn[-1][2].weight < 0).any() and (conv.local_nn[-1][2].weight > 0).any()
    src = torch.from_numpy(np.random.default_rng(4).uniform(-0.2, 0.2, (3000, 3)).astype(np.float32))
    centres_idx = pointnet2.farthest_point_sample(src, 400)
    ctr = src[centres_idx]
    features = torch.randn(3000, n_features) if n_features else None
    edges = pointnet2.add_self_loops(pointnet2.ball_query(src, ctr, (0.08,))[0], len(ctr))
    assert len(edges.centre) > 4 * pointnet2.CHUNK_EDGES  # several blocks
    with torch.inference_mode():
        fast = conv(features, src, ctr, edges)
        plain = _edgewise_point_conv(conv, features, src, ctr, edges)
    assert torch.equal(fast, plain)


def test_knn_interpolate_weights_and_coincident_points():
    rng = np.random.default_rng(2)
    coarse = torch.from_numpy(rng.uniform(0, 1, (50, 3)).astype(np.float32))
    feats = torch.from_numpy(rng.normal(size=(50, 8)).astype(np.float32))
    targets = torch.cat([coarse[:5], torch.from_numpy(rng.uniform(0, 1, (20, 3)).astype(np.float32))])
    out = pointnet2.knn_interpolate(feats, coarse, targets).numpy()
    np.testing.assert_allclose(out[:5], feats[:5].numpy(), rtol=1e-6)  # a coincident point takes its feature
    c, f, t = coarse.numpy().astype(np.float64), feats.numpy().astype(np.float64), targets.numpy().astype(np.float64)
    for k in range(5, len(t)):
        d2 = ((c - t[k]) ** 2).sum(axis=1)
        nn = np.argsort(d2)[:3]
        w = 1.0 / d2[nn]
        np.testing.assert_allclose(out[k], (w[:, None] * f[nn]).sum(0) / w.sum(), rtol=1e-4, atol=1e-5)


# -- checkpoint and fixture --------------------------------------------------------------------------

def test_checkpoint_loads_strictly(model):
    assert sum(p.numel() for p in model.parameters()) == 2_217_800
    assert len(model.state_dict()) == 295
    assert not model.training


def test_fixture_reproduction(prediction, reference):
    ref, out = reference, prediction
    for level in (0, 1, 2):
        np.testing.assert_array_equal(getattr(out, f"fps_idx_level{level}"), ref[f"fps_idx_level{level}"])
    diffs = {
        "contact_points": np.abs(out.contact_points - ref["contact_points"]).max(),
        "scores": np.abs(out.scores - ref["scores"]).max(),
        "widths": np.abs(out.widths_m - ref["widths"]).max(),
        "logits": np.abs(out.logits - ref["logits"]).max(),
        "logits_rel": (np.abs(out.logits - ref["logits"]) / np.maximum(1.0, np.abs(ref["logits"]))).max(),
        "poses": np.abs(out.poses - ref["poses"]).max(),
        "point_features": np.abs(out.point_features - ref["point_features"]).max(),
    }
    selected = np.flatnonzero(out.scores > 0.5)
    sel = ref["inference_selected_idx"]
    np.testing.assert_array_equal(selected, sel)
    diffs["poses_selected"] = np.abs(out.poses[sel] - ref["poses"][sel]).max()
    diffs["logits_selected"] = np.abs(out.logits[sel] - ref["logits"][sel]).max()
    print("\nmax abs diff vs fixture: " + ", ".join(f"{k} {v:.3g}" for k, v in diffs.items()))
    assert diffs["contact_points"] == 0.0
    for key in ("scores", "widths", "poses_selected", "logits_selected"):
        assert diffs[key] <= 1e-5, key
    # Float32 kernel noise (see the module docstring); measured here: logits 1.1e-5 relative, poses 1.2e-4
    # (rotation columns of low-score candidates, whose raw head vectors differ by ~1e-3).
    assert diffs["logits_rel"] <= 1e-4
    assert diffs["poses"] <= 1e-3
    assert np.median(np.abs(out.poses - ref["poses"])) <= 1e-6


# Max abs error of a float32 run against float64 that still counts as float32 noise, per array. Measured on
# this machine (fixture / this port): point_features 1.1e-3 / 8.8e-4 (values up to 53), logits 5.3e-3 /
# 4.0e-3, poses 8.7e-4 / 8.7e-4, scores 5.2e-6 / 5.0e-6, widths 1.2e-6 / 1.4e-6.
FLOAT32_NOISE = {"point_features": 3e-3, "logits": 1.5e-2, "poses": 3e-3, "scores": 2e-5, "widths": 5e-6}


def test_float32_error_is_no_larger_than_the_fixtures(prediction, reference, float64_outputs):
    """All 2048 candidates: fixture and port are two float32 roundings of the same float64 computation."""
    ours = {"point_features": prediction.point_features, "logits": prediction.logits,
            "scores": prediction.scores, "poses": prediction.poses, "widths": prediction.widths_m}
    report = []
    for key, exact in float64_outputs.items():
        fixture_err = np.abs(reference[key].astype(np.float64) - exact).max()
        our_err = np.abs(ours[key].astype(np.float64) - exact).max()
        report.append(f"{key} fixture {fixture_err:.3g} ours {our_err:.3g}")
        assert fixture_err <= FLOAT32_NOISE[key], f"{key}: the fixture is not this network ({fixture_err:.3g})"
        assert our_err <= max(1.5 * fixture_err, 1e-7), f"{key}: {our_err:.3g} vs the fixture's {fixture_err:.3g}"
    print("\nmax abs error vs float64: " + ", ".join(report))


def test_adapter_on_the_fixture_cloud_gives_the_fixture_grasps(reference):
    """Through the public API (which centres the cloud): the selected grasps, converted, within 1e-5."""
    from grasptune_plugins.proposals.contact_graspnet import ContactGraspNetAdapter
    from grasptune_plugins.proposals.contact_graspnet.convert import cgn_to_tcp

    adapter = ContactGraspNetAdapter(threshold=0.5 + 1e-7)  # the port keeps score > 0.5
    props = adapter.from_points(reference["input_points"])
    sel = reference["inference_selected_idx"]
    assert len(props) == len(sel)
    expected = cgn_to_tcp(reference["poses"][sel].astype(np.float64), adapter.pad_offset_m)
    d_pose = np.abs(np.stack([p.pose for p in props]) - expected).max()
    d_score = np.abs(np.array([p.score for p in props]) - reference["scores"][sel]).max()
    print(f"\nadapter vs fixture on the {len(sel)} selected grasps: poses {d_pose:.3g}, scores {d_score:.3g}")
    assert d_pose <= 1e-5 and d_score <= 1e-5


def test_heads_and_pose_assembly_reproduce_the_fixture_from_its_features(model, reference):
    """The heads and the port's pose assembly, fed the fixture's own head input H, give its outputs."""
    h = torch.from_numpy(reference["point_features"])
    threads = torch.get_num_threads()
    torch.set_num_threads(2)  # the fixture's thread count: the kernel choice of the head conv depends on it
    try:
        with torch.inference_mode():
            outs = [head(h.T[None])[0].T for head in model.multihead]
    finally:
        torch.set_num_threads(threads)
    heads = HeadOutputs(torch.from_numpy(reference["contact_points"]), outs[0][:, 0], outs[1], outs[2],
                        outs[3][:, 0], h, torch.empty(0), torch.empty(0))
    poses, widths = assemble_grasps(heads)
    d_pose = np.abs(poses.numpy() - reference["poses"]).max()
    d_logit = np.abs(heads.logits.numpy() - reference["logits"]).max()
    d_width = np.abs(widths.numpy() - reference["widths"]).max()
    print(f"\nfrom fixture features: poses {d_pose:.3g}, logits {d_logit:.3g}, widths {d_width:.3g}")
    assert d_pose <= 1e-5 and d_width <= 1e-5 and d_logit <= 1e-4
    R = poses[:, :3, :3].double()
    assert (R.transpose(1, 2) @ R - torch.eye(3, dtype=torch.float64)).abs().max() < 1e-6
    assert torch.allclose(torch.linalg.det(R), torch.ones(1, dtype=torch.float64), atol=1e-6)


def test_port_pose_rules(prediction):
    """t = c - 0.1034 z + (w_c / 2) x, with w_c = width wherever the ReLU'd width is positive."""
    P, c, w = prediction.poses.astype(np.float64), prediction.contact_points, prediction.widths_m
    pos = w > 0
    t = c - 0.1034 * P[:, :3, 2] + (w / 2)[:, None] * P[:, :3, 0]
    np.testing.assert_allclose(P[pos, :3, 3], t[pos], atol=1e-6)
    assert w.min() >= 0.0 and w.max() <= 0.04 + 1e-7  # clamp [-W, W/2] with W = 0.08, then ReLU
    assert np.all(prediction.input_rows == np.arange(20000))  # <= 20000 points: all, in the given order
