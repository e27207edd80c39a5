import time

import numpy as np
import pytest
import torch

from grasptune_sdk.errors import CheckpointError, InvalidInputError
from grasptune_sdk.learn import policy as policy_mod
from grasptune_sdk.learn.checkpoint import save_checkpoint
from grasptune_sdk.learn.diffusion import DiffusionConfig, DiffusionPolicy
from grasptune_sdk.learn.encoder import ContactSemanticEncoder
from grasptune_sdk.learn.latency import measure_latency, synthetic_observation, untrained_checkpoint
from grasptune_sdk.learn.policy import GraspTunePolicy
from grasptune_sdk.learn.unet import UNetConfig
from grasptune_sdk.protocols import Policy

from .conftest import TINY


@pytest.fixture()
def actor_ckpt(tmp_path):
    return untrained_checkpoint(tmp_path / "actor.pt", TINY)


def test_act_contract_and_jit_matches_eager(actor_ckpt):
    eager, traced = GraspTunePolicy(actor_ckpt), GraspTunePolicy(actor_ckpt, jit=True)
    assert isinstance(eager, Policy) and eager.name == "grasptune" and eager.refines
    for seed in range(3):
        obs = synthetic_observation(seed)
        a = eager.act(obs).action
        assert a.shape == (4,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
        np.testing.assert_allclose(traced.act(obs).action, a, atol=1e-5)
        assert eager.act(obs).cue is None
    assert torch.get_num_threads() == 1


def _batch(seeds):
    from grasptune_sdk.learn.inputs import observation_tensors

    per_obs = [observation_tensors(synthetic_observation(s)) for s in seeds]
    return tuple(torch.cat(parts) for parts in zip(*per_obs))


@pytest.mark.parametrize("variant", ["shipped", "tiny", "no-semantic", "no-tactile"])
def test_eager_step_is_bit_identical_to_the_modules(variant, tmp_path):
    """act()'s flat ActorStep against encoder + actor modules, exact equality, batch 1 and 3."""
    from dataclasses import replace

    from grasptune_sdk.learn.fast_step import ActorStep

    if variant == "shipped":
        if not policy_mod.DEFAULT_CHECKPOINT.is_file():
            pytest.skip("no shipped policy")
        pol = GraspTunePolicy()
    else:
        cfg = {"tiny": TINY, "no-semantic": replace(TINY, use_queries=False),
               "no-tactile": replace(TINY, mask_tactile=True)}[variant]
        mods = GraspTunePolicy(untrained_checkpoint(tmp_path / "a.pt", cfg)).checkpoint.modules
        with torch.no_grad():  # untrained heads are near zero: make every layer matter
            for p in mods["encoder"].parameters():
                p.add_(0.05 * torch.randn_like(p))
            mods["actor"].mean_head.weight.mul_(100.0)
        pol = GraspTunePolicy(save_checkpoint(tmp_path / "b.pt", "actor", mods, {}))
    net = pol._net
    step = ActorStep(net.encoder, net.actor)
    with torch.inference_mode():
        for seeds in ([0], [1], [2], [3, 4, 5]):
            inputs = _batch(seeds)
            expected = net(*inputs)
            assert torch.equal(step(*inputs), expected), seeds
            assert expected.abs().max() > 1e-3
    for seed in range(3):  # and through act(), float32 (4,)
        obs = synthetic_observation(seed)
        with torch.inference_mode():
            expected = net(*_batch([seed]))[0].numpy()
        np.testing.assert_array_equal(pol.act(obs).action, expected)


def test_act_follows_the_observation(actor_ckpt):
    pol = GraspTunePolicy(actor_ckpt)
    with torch.no_grad():  # make the untrained mean head large enough to see a difference
        pol.checkpoint.modules["actor"].mean_head.weight.mul_(100.0)
    assert not np.allclose(pol.act(synthetic_observation(0)).action, pol.act(synthetic_observation(1)).action)


def test_diffusion_checkpoint_is_repeatable_per_episode(tmp_path):
    enc = ContactSemanticEncoder(TINY)
    diff = DiffusionPolicy(DiffusionConfig(unet=UNetConfig(cond_dim=TINY.z_dim), inference_steps=4))
    path = save_checkpoint(tmp_path / "d.pt", "diffusion", {"encoder": enc, "diffusion": diff}, {})
    pol = GraspTunePolicy(path)
    obs = synthetic_observation(0)
    pol.reset(None)
    first = [pol.act(obs).action for _ in range(2)]
    pol.reset(None)
    again = [pol.act(obs).action for _ in range(2)]
    np.testing.assert_array_equal(first[0], again[0])
    assert first[0].shape == (4,) and np.all(np.abs(first[0]) <= 1)


def test_missing_default_says_how_to_train(tmp_path, monkeypatch):
    monkeypatch.setattr(policy_mod, "DEFAULT_CHECKPOINT", tmp_path / "nope.pt")
    with pytest.raises(CheckpointError, match="train_stage"):
        GraspTunePolicy()
    with pytest.raises(CheckpointError, match="no such"):
        GraspTunePolicy(tmp_path / "other.pt")


def test_latency_is_measured_through_act(actor_ckpt):
    pol = GraspTunePolicy(actor_ckpt)
    calls = {"n": 0}
    act = pol.act

    def counting(obs):
        calls["n"] += 1
        return act(obs)

    pol.act = counting
    r = measure_latency(pol, n=300, warmup=20)
    assert calls["n"] == 320 and r.n == 300 and r.threads == 1
    assert 0 < r.p50_ms <= r.p99_ms <= r.max_ms < 1000
    with pytest.raises(InvalidInputError, match="n: got 10"):
        measure_latency(pol, n=10)


def test_paced_latency_starts_one_step_per_period(actor_ckpt):
    """``period_s`` > 0 runs the steps on a fixed schedule, as the control loop does: the k-th timed step starts
    no earlier than k + 1 periods after the warm-up, and a period outside [0, 1] s is refused by name."""
    pol = GraspTunePolicy(actor_ckpt)
    starts = []
    act = pol.act

    def stamped(obs):
        starts.append(time.perf_counter())
        return act(obs)

    pol.act = stamped
    r = measure_latency(pol, n=100, warmup=5, period_s=0.004)
    before, timed = starts[4], starts[5:]  # the last warm-up step starts before the schedule does
    assert r.n == 100 and len(timed) == 100
    assert all(t - before >= (k + 1) * 0.004 * 0.999 for k, t in enumerate(timed))
    assert 0 < r.p50_ms <= r.p99_ms <= r.max_ms < 1000
    with pytest.raises(InvalidInputError, match="period_s"):
        measure_latency(pol, n=100, period_s=2.0)
