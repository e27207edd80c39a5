import math

import pytest
import torch

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.learn.encoder import ContactSemanticEncoder, EncoderConfig, contact_gate, film
from grasptune_sdk.learn.heads import HeadConfig, StageIHeads, stage1_loss
from grasptune_sdk.observation import STATE_DIM

from .conftest import TINY


def _inputs(b=3, area_px=(200.0, 150.0)):
    state = torch.rand(b, STATE_DIM)
    state[:, 0], state[:, 1] = area_px[0] / 1000, area_px[1] / 1000
    return (torch.rand(b, 64, 64) * 0.3, torch.rand(b, 64, 64) * 1e-3, torch.rand(b, 64, 64) * 1e-3, state,
            torch.rand(b, 3, 12))


@pytest.mark.parametrize("cfg", [EncoderConfig(), EncoderConfig(patch=8), TINY])
def test_encoder_shapes(cfg):
    z, c = ContactSemanticEncoder(cfg)(*_inputs())
    assert z.shape == (3, cfg.z_dim) and c.shape == (3, 7, cfg.d_model)
    assert torch.isfinite(z).all()


def test_gradients_reach_every_parameter():
    enc, heads = ContactSemanticEncoder(TINY), StageIHeads(HeadConfig(d_model=32, z_dim=64))
    z, c = enc(*_inputs())
    pred = heads(z, c, torch.rand(3, 4, 4) * 2 - 1)
    loss = stage1_loss(pred, torch.rand(3, 4, 4), torch.rand(3, 5), torch.ones(3, 3), torch.rand(3, 8))
    loss.total.backward()
    for name, p in list(enc.named_parameters()) + list(heads.named_parameters()):
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name


def test_contact_gate_formula():
    s = torch.tensor([0.0, 10.0, 5.0, 1000.0, -5.0])
    zero = torch.zeros(5)
    expected = torch.tensor([0.0, 1 - math.exp(-1), 1 - math.exp(-0.5), 1.0, 0.0])
    torch.testing.assert_close(contact_gate(s, zero), expected)
    torch.testing.assert_close(contact_gate(s / 2, s / 2)[:4], torch.tensor([0.0, 1 - math.exp(-1),
                                                                              1 - math.exp(-0.5), 1.0]))


def test_film_formula():
    u, g, b = torch.tensor([2.0, -1.0]), torch.tensor([0.0, 100.0]), torch.tensor([1.0, -3.0])
    torch.testing.assert_close(film(u, g, b), torch.tensor([2.0 + 0.1, -1.0 * 1.1 - 0.3]))


def test_no_contact_closes_the_semantic_stream():
    enc = ContactSemanticEncoder(TINY).eval()
    x = _inputs(area_px=(0.0, 0.0))
    z0 = enc.encode(*x)
    with torch.no_grad():
        enc.queries.add_(torch.randn_like(enc.queries))  # the query path only reaches Z through alpha
        enc.tactile_block.ffn[0].weight.mul_(3.0)
    torch.testing.assert_close(enc.encode(*x), z0)
    x = _inputs(area_px=(300.0, 0.0))
    z1 = enc.encode(*x)
    with torch.no_grad():
        enc.queries.add_(torch.randn_like(enc.queries))
    assert not torch.allclose(enc.encode(*x), z1)


def test_mask_tactile_ignores_tactile_inputs():
    enc = ContactSemanticEncoder(EncoderConfig(d_model=32, z_dim=64, heads=2, mask_tactile=True)).eval()
    d, tl, tr, s, h = _inputs()
    z = enc.encode(d, tl, tr, s, h)
    s2, h2 = s.clone(), h.clone()
    s2[:, [0, 1, 6, 19]] += 5.0  # areas, peak, contact flag: tactile-derived
    h2[:, :, 0] += 1.0
    torch.testing.assert_close(enc.encode(d, tl * 7 + 1e-3, tr.flip(1), s2, h2), z)
    s3 = s.clone()
    s3[:, 9] += 1.0  # residual pose: retained
    assert not torch.allclose(enc.encode(d, tl, tr, s3, h), z)


def test_no_semantic_variant():
    enc = ContactSemanticEncoder(EncoderConfig(d_model=32, z_dim=64, heads=2, use_queries=False))
    z, c = enc(*_inputs())
    assert c.shape == (3, 0, 32)
    pred = StageIHeads(HeadConfig(d_model=32, z_dim=64, use_semantic=False))(z, c, torch.zeros(3, 4, 4))
    assert pred.reg is None and pred.ready_logits is None and pred.action_chunk.shape == (3, 4, 4)


def test_action_conditioning_changes_the_contact_predictions():
    enc, heads = ContactSemanticEncoder(TINY).eval(), StageIHeads(HeadConfig(d_model=32, z_dim=64)).eval()
    z, c = enc(*_inputs())
    a, b = heads(z, c, torch.zeros(3, 4, 4)), heads(z, c, torch.ones(3, 4, 4))
    assert not torch.allclose(a.reg, b.reg)
    torch.testing.assert_close(a.action_chunk, b.action_chunk)  # the action head reads Z only
    off = StageIHeads(HeadConfig(d_model=32, z_dim=64, action_conditioning=False)).eval()
    torch.testing.assert_close(off(z, c, torch.zeros(3, 4, 4)).reg, off(z, c, torch.ones(3, 4, 4)).reg)


def test_bad_patch_size():
    with pytest.raises(InvalidInputError, match="patch"):
        EncoderConfig(patch=7)
