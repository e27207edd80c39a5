import dataclasses

import pytest
import torch

from grasptune_sdk.errors import CheckpointError
from grasptune_sdk.learn import checkpoint as ck
from grasptune_sdk.learn.actor import ActorConfig, ActorCritic
from grasptune_sdk.learn.encoder import ContactSemanticEncoder
from grasptune_sdk.observation import LEGACY_STATE_DIM, STATE_DIM

from .conftest import TINY


def _modules(cfg=TINY):
    enc = ContactSemanticEncoder(cfg)
    with torch.no_grad():
        enc.normalizer.tactile_scale.fill_(2e-3)
    return {"encoder": enc, "actor": ActorCritic(ActorConfig(z_dim=TINY.z_dim, hidden=32))}


def _x():
    return (torch.rand(2, 64, 64),) * 3 + (torch.rand(2, STATE_DIM), torch.rand(2, 3, 12))


def test_round_trip_reproduces_outputs(tmp_path):
    mods = _modules()
    path = ck.save_checkpoint(tmp_path / "a.pt", "actor", mods, {"note": "x", "hist": [0.5, float("nan")]})
    loaded = ck.load_checkpoint(path, ("actor",))
    assert loaded.kind == "actor" and loaded.meta["note"] == "x"
    enc = loaded.modules["encoder"]
    assert enc.config == TINY and float(enc.normalizer.tactile_scale) == pytest.approx(2e-3)
    x = _x()
    with torch.no_grad():
        expected = mods["actor"].mean(mods["encoder"].eval().encode(*x))
        torch.testing.assert_close(loaded.modules["actor"].mean(enc.encode(*x)), expected)
    assert expected.shape == (2, 4)


def test_a_checkpoint_without_state_dim_is_the_legacy_layout_and_reads_the_state_prefix(tmp_path):
    """Checkpoints written before the depth-target entries have no ``state_dim`` in their encoder config; they
    load as the 24-entry layout and give the same actions whatever follows the prefix."""
    legacy = dataclasses.replace(TINY, state_dim=LEGACY_STATE_DIM)
    path = ck.save_checkpoint(tmp_path / "a.pt", "actor", _modules(legacy), {})
    blob = torch.load(path, weights_only=True)
    enc_cfg = {k: v for k, v in blob["configs"]["encoder"].items() if k != "state_dim"}
    torch.save(dict(blob, configs=dict(blob["configs"], encoder=enc_cfg)), tmp_path / "old.pt")
    loaded = ck.load_checkpoint(tmp_path / "old.pt", ("actor",))
    enc, actor = loaded.modules["encoder"], loaded.modules["actor"]
    assert enc.config.state_dim == LEGACY_STATE_DIM
    x = _x()
    tail_changed = x[3].clone()
    tail_changed[:, LEGACY_STATE_DIM:] += 5.0
    with torch.no_grad():
        a = actor.mean(enc.encode(*x))
        b = actor.mean(enc.encode(*x[:3], tail_changed, x[4]))
    assert torch.equal(a, b)
    # a current checkpoint reads every entry: the same change moves its action
    cur = _modules()
    with torch.no_grad():
        assert not torch.equal(cur["actor"].mean(cur["encoder"].encode(*x)),
                               cur["actor"].mean(cur["encoder"].encode(*x[:3], tail_changed, x[4])))


def test_wrong_version_kind_architecture_and_garbage(tmp_path):
    path = ck.save_checkpoint(tmp_path / "a.pt", "actor", _modules(), {})
    blob = torch.load(path, weights_only=True)
    torch.save(dict(blob, format_version=ck.FORMAT_VERSION + 1), tmp_path / "v.pt")
    with pytest.raises(CheckpointError, match="version"):
        ck.load_checkpoint(tmp_path / "v.pt")
    with pytest.raises(CheckpointError, match="kind"):
        ck.load_checkpoint(path, ("diffusion",))
    torch.save(dict(blob, signature="0" * 16), tmp_path / "s.pt")
    with pytest.raises(CheckpointError, match="architecture"):
        ck.load_checkpoint(tmp_path / "s.pt")
    cfgs = dict(blob["configs"], encoder=dict(blob["configs"]["encoder"], d_model=16))
    torch.save(dict(blob, configs=cfgs), tmp_path / "c.pt")
    with pytest.raises(CheckpointError, match="architecture"):
        ck.load_checkpoint(tmp_path / "c.pt")
    (tmp_path / "g.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="readable"):
        ck.load_checkpoint(tmp_path / "g.pt")
    with pytest.raises(CheckpointError, match="no such"):
        ck.load_checkpoint(tmp_path / "missing.pt")
    with pytest.raises(CheckpointError):
        ck.save_checkpoint(tmp_path / "x.pt", "diffusion", _modules(), {})
