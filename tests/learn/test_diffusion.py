import math

import pytest
import torch

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.learn.diffusion import EMA, CosineSchedule, DiffusionConfig, DiffusionPolicy, cosine_betas
from grasptune_sdk.learn.unet import ConditionalUnet1D, UNetConfig


def test_cosine_betas_closed_form():
    b = cosine_betas(100)
    abar = lambda t: math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    assert b[0].item() == pytest.approx(1 - abar(0.01) / abar(0.0), rel=1e-12)
    assert b[-1].item() == pytest.approx(0.999)  # capped
    s = CosineSchedule(100)
    assert torch.all(s.alphas_cumprod[1:] < s.alphas_cumprod[:-1])
    assert s.ddim_timesteps(10) == [90, 80, 70, 60, 50, 40, 30, 20, 10, 0]


@pytest.mark.parametrize("n", [1, 4, 10])
def test_ddim_with_oracle_noise_recovers_the_clean_chunk(n):
    s = CosineSchedule(100)
    x0 = torch.rand(5, 4, 4) * 1.6 - 0.8
    eps = torch.randn_like(x0)
    t0 = s.ddim_timesteps(n)[0]
    x = s.add_noise(x0, eps, torch.full((5,), t0))
    for t in s.ddim_timesteps(n):  # the oracle eps for x_t given x0
        a = s.alphas_cumprod[t]
        oracle = (x - a.sqrt() * x0) / (1 - a).sqrt()
        x = s.ddim_step(oracle, t, x, n)
    torch.testing.assert_close(x, x0, atol=1e-4, rtol=0)


def test_ddpm_with_oracle_noise_recovers_the_clean_chunk():
    s = CosineSchedule(20)
    x0 = torch.rand(3, 4, 4) - 0.5
    x = torch.randn(3, 4, 4)
    for t in reversed(range(20)):
        a = s.alphas_cumprod[t]
        x = s.ddpm_step((x - a.sqrt() * x0) / (1 - a).sqrt(), t, x, torch.randn_like(x))
    torch.testing.assert_close(x, x0, atol=1e-4, rtol=0)


def test_unet_shapes_and_gradients():
    net = ConditionalUnet1D(UNetConfig(cond_dim=64))
    out = net(torch.randn(6, 4, 4), torch.randint(0, 100, (6,)), torch.randn(6, 64))
    assert out.shape == (6, 4, 4)
    out.square().mean().backward()
    for name, p in net.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
    assert ConditionalUnet1D(UNetConfig(cond_dim=8, down_dims=(32, 64, 128)))(
        torch.randn(2, 4, 4), torch.zeros(2, dtype=torch.long), torch.randn(2, 8)).shape == (2, 4, 4)
    with pytest.raises(InvalidInputError, match="horizon"):
        UNetConfig(horizon=3)


def test_diffusion_fits_a_conditional_chunk():
    torch.manual_seed(0)
    pol = DiffusionPolicy(DiffusionConfig(unet=UNetConfig(cond_dim=2)))
    z = torch.tensor([[1.0, 0.0], [0.0, 1.0]]).repeat(24, 1)
    target = torch.where(z[:, :1] > 0, 0.6, -0.6).view(-1, 1, 1).expand(-1, 4, 4).contiguous()
    opt = torch.optim.AdamW(pol.parameters(), lr=3e-3)
    first = None
    for _ in range(250):
        loss = pol.loss(z, target)
        first = first if first is not None else float(loss.detach())
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss.detach()) < 0.5 * first
    sample = pol.sample(z[:2], generator=torch.Generator().manual_seed(0))
    assert sample.shape == (2, 4, 4) and sample.abs().max() <= 1.0
    assert sample[0].mean() > 0.3 and sample[1].mean() < -0.3  # the sign follows the condition


def test_ema_schedule_and_average():
    lin = torch.nn.Linear(1, 1, bias=False)
    torch.nn.init.constant_(lin.weight, 0.0)
    ema = EMA(lin, power=0.75)
    decays = []
    for w in (1.0, 1.0, 1.0):
        with torch.no_grad():
            lin.weight.fill_(w)
        decays.append(ema.decay())
        ema.update(lin)
    assert decays[:2] == [0.0, 0.0]
    assert decays[2] == pytest.approx(1 - 2 ** -0.75)
    assert ema.averaged.weight.item() == pytest.approx(1.0)  # decay 0 then averages of 1.0
    with torch.no_grad():
        lin.weight.fill_(0.0)
    d = ema.decay()
    ema.update(lin)
    assert ema.averaged.weight.item() == pytest.approx(d)
