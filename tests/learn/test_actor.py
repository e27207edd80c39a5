import math

import torch

from grasptune_sdk.learn.actor import ActorConfig, ActorCritic, distill_loss


def test_shapes_std_and_bounds():
    ac = ActorCritic(ActorConfig(z_dim=16))
    z = torch.randn(5, 16) * 10
    mu, chunk = ac.mean_and_chunk(z)
    assert mu.shape == (5, 4) and chunk.shape == (5, 4, 4) and ac.value(z).shape == (5,)
    assert mu.abs().max() <= 1.0
    torch.testing.assert_close(ac.std(), torch.full((4,), 0.1))
    with torch.no_grad():
        ac.log_std.fill_(5.0)
    torch.testing.assert_close(ac.std(), torch.full((4,), 0.2))
    with torch.no_grad():
        ac.log_std.fill_(-10.0)
    torch.testing.assert_close(ac.std(), torch.full((4,), 0.01))
    d = ac.distribution(z)
    assert d.sample().shape == (5, 4)


def test_distillation_matches_a_teacher():
    torch.manual_seed(0)
    ac = ActorCritic(ActorConfig(z_dim=8, hidden=64))
    z = torch.randn(128, 8)
    teacher = torch.tanh(z[:, :4]).unsqueeze(1).repeat(1, 4, 1) * 0.8
    opt = torch.optim.Adam(ac.parameters(), lr=3e-3)
    first = float(distill_loss(ac, z, teacher).detach())
    for _ in range(200):
        loss = distill_loss(ac, z, teacher)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss.detach()) < 0.2 * first
    assert math.isfinite(float(loss.detach()))
