import numpy as np
import pytest
import torch

from grasptune_sdk.learn.actor import ActorConfig, ActorCritic
from grasptune_sdk.learn.checkpoint import load_checkpoint, save_checkpoint
from grasptune_sdk.learn.encoder import ContactSemanticEncoder
from grasptune_sdk.learn.inputs import observation_tensors
from grasptune_sdk.learn.latency import synthetic_observation
from grasptune_sdk.learn.ppo import PPOConfig, PPOTrainer, gae
from grasptune_sdk.learn.reward import RewardInfo, RewardWeights, step_reward

from .conftest import TINY

TARGET = np.array([0.6, -0.6, 0.6, -0.6], dtype=np.float32)


class FakeEnv:
    """Episodes of 8 steps; reward -||a - TARGET||^2 (float) or a RewardInfo; one failed reset per episode."""

    def __init__(self, info=False):
        self.obs = [synthetic_observation(i) for i in range(4)]
        self.info, self.t, self.resets = info, 0, 0

    def reset(self):
        self.resets += 1
        if self.resets % 2:  # every other reset "fails" (no admitted proposal)
            return None
        self.t = 0
        return self.obs[0]

    def step(self, action):
        assert action.shape == (4,) and np.all(np.abs(action) <= 1)
        self.t += 1
        done = self.t >= 8
        r = -float(np.sum((action - TARGET) ** 2))
        info = RewardInfo(100.0, 80.0, terminal=done, stable_hold=done) if self.info else r
        return (None if done else self.obs[self.t % 4]), info, done


@pytest.fixture()
def fresh_ckpt(tmp_path):
    enc = ContactSemanticEncoder(TINY)
    return save_checkpoint(tmp_path / "warm.pt", "actor",
                           {"encoder": enc, "actor": ActorCritic(ActorConfig(z_dim=TINY.z_dim, hidden=64))}, {})


def test_gae_by_hand():
    r, v, d = np.array([1.0, 0.0, 2.0]), np.array([0.5, 0.2, 1.0]), np.array([0, 1, 0])
    adv, ret = gae(r, v, d, last_value=3.0, gamma=0.9, lam=0.5)
    a2 = 2.0 + 0.9 * 3.0 - 1.0
    a1 = 0.0 - 0.2  # terminal: no bootstrap, no carry
    a0 = 1.0 + 0.9 * 0.2 - 0.5 + 0.9 * 0.5 * a1
    np.testing.assert_allclose(adv, [a0, a1, a2])
    np.testing.assert_allclose(ret, adv + v)


def test_reward_terms():
    w = RewardWeights()
    mid = step_reward(RewardInfo(120.0, 30.0, soft_ready=True), np.array([1.0, 0, 0, 0]), w)
    assert mid.bilateral == pytest.approx(0.5) and mid.ready == 0.5 and mid.imbalance == pytest.approx(0.6)
    assert mid.hold == mid.post == mid.drop == mid.timeout == 0 and mid.action == 1.0
    assert mid.total == pytest.approx(w.bilateral * 0.5 + w.ready * 0.5 - w.imbalance * 0.6 - w.action)
    end = step_reward(RewardInfo(0.0, 0.0, terminal=True, stable_hold=True, post_area_left_px=120,
                                 post_area_right_px=120), np.zeros(4), w)
    assert end.hold == 1 and end.post == pytest.approx(1.0) and end.total == pytest.approx(w.hold + w.post)
    drop = step_reward(RewardInfo(50.0, 0.0, terminal=True, dropped=True, timeout=True), np.zeros(4), w)
    assert drop.bilateral == 0 and drop.total == pytest.approx(-w.drop - w.timeout - w.imbalance)
    assert step_reward(RewardInfo(0.0, 0.0, stable_hold=True), np.zeros(4), w).total == 0.0  # not terminal


def test_ppo_moves_the_mean_toward_the_rewarded_action(fresh_ckpt, tmp_path):
    torch.manual_seed(0)  # plain PPO (no anchor to the warm start): its mechanics alone
    cfg = PPOConfig(total_steps=1024, n_steps=256, update_epochs=4, actor_lr=3e-3, critic_warmup_iters=1,
                    target_kl=None, anchor_coef=0.0)
    trainer = PPOTrainer(fresh_ckpt, FakeEnv, cfg)
    z = trainer._z(synthetic_observation(0))
    before = float(np.linalg.norm(trainer.actor.mean(z).detach().numpy()[0] - TARGET))
    result = trainer.train(tmp_path, show_progress=False)
    loaded = load_checkpoint(result.checkpoint, ("actor",))
    with torch.no_grad():
        z = loaded.modules["encoder"].encode(*observation_tensors(synthetic_observation(0)))
        after = float(np.linalg.norm(loaded.modules["actor"].mean(z).numpy()[0] - TARGET))
    assert after < 0.7 * before, (before, after)
    assert len(result.iterations) == 4 and result.iterations[-1]["steps"] == 1024
    assert len(result.episode_returns) == 1024 // 8
    assert np.mean(result.episode_returns[-20:]) > np.mean(result.episode_returns[:20])
    assert result.curves_png.exists() and loaded.meta["stage"] == "3-ppo"


def test_ppo_with_reward_info(fresh_ckpt, tmp_path):
    trainer = PPOTrainer(fresh_ckpt, lambda: FakeEnv(info=True), PPOConfig(total_steps=64, n_steps=32))
    result = trainer.train(tmp_path, show_progress=False)
    assert all(result.episode_success) and len(result.episode_success) == 8
    w = RewardWeights()
    assert result.episode_returns[0] > w.hold  # the hold bonus was paid once per episode


class FlatEnv(FakeEnv):
    """Every action earns the same reward: the only signal PPO gets is noise."""

    def step(self, action):
        obs, _, done = super().step(action)
        return obs, 1.0, done


def _mean_drift(ckpt, tmp_path, anchor_coef: float) -> float:
    torch.manual_seed(0)
    cfg = PPOConfig(total_steps=1536, n_steps=256, update_epochs=4, actor_lr=3e-3, target_kl=None,
                    anchor_coef=anchor_coef, normalize_reward=False)
    trainer = PPOTrainer(ckpt, FlatEnv, cfg)
    zs = torch.cat([trainer._z(synthetic_observation(i)) for i in range(4)])
    with torch.no_grad():
        before = trainer.actor.mean(zs)
    trainer.train(tmp_path / f"a{anchor_coef}", show_progress=False)
    with torch.no_grad():
        return float((trainer.actor.mean(zs) - before).abs().max())


def test_anchor_keeps_the_warm_start_where_the_reward_says_nothing(fresh_ckpt, tmp_path):
    free = _mean_drift(fresh_ckpt, tmp_path, 0.0)
    anchored = _mean_drift(fresh_ckpt, tmp_path, PPOConfig().anchor_coef)
    assert anchored < 0.5 * free, (free, anchored)


def test_teacher_relabelling_pulls_the_mean_to_the_teacher(fresh_ckpt, tmp_path):
    """DAgger relabelling: where the reward says nothing, the teacher's label decides where the mean goes."""
    torch.manual_seed(0)
    label = np.array([-0.5, 0.5, 0.2, 0.4], dtype=np.float32)
    cfg = PPOConfig(total_steps=1024, n_steps=256, update_epochs=4, actor_lr=3e-3, target_kl=None, anchor_coef=0.0,
                    teacher_coef=5.0, normalize_reward=False)
    trainer = PPOTrainer(fresh_ckpt, FlatEnv, cfg, teacher=lambda obs: label)
    zs = torch.cat([trainer._z(synthetic_observation(i)) for i in range(4)])
    with torch.no_grad():
        before = float((trainer.actor.mean(zs) - torch.from_numpy(label)).abs().max())
    result = trainer.train(tmp_path, show_progress=False)
    with torch.no_grad():
        after = float((trainer.actor.mean(zs) - torch.from_numpy(label)).abs().max())
    assert after < 0.3 * before, (before, after)
    assert result.iterations[-1]["teacher_mse"] < result.iterations[1]["teacher_mse"]


def test_teacher_coefficient_needs_a_teacher(fresh_ckpt):
    from grasptune_sdk.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="teacher"):
        PPOTrainer(fresh_ckpt, FakeEnv, PPOConfig(teacher_coef=1.0))


def test_schedules_are_linear_over_the_actor_iterations(fresh_ckpt):
    cfg = PPOConfig(critic_warmup_iters=2, anchor_coef=3.0, anchor_final_coef=0.3, teacher_coef=1.0,
                    teacher_final_coef=0.0)
    trainer = PPOTrainer(fresh_ckpt, FakeEnv, cfg, teacher=lambda obs: np.zeros(4))
    assert trainer.coefficients(0, 11) == (3.0, 1.0) and trainer.coefficients(2, 11) == (3.0, 1.0)
    assert trainer.coefficients(10, 11) == pytest.approx((0.3, 0.0))
    assert trainer.coefficients(6, 11) == pytest.approx((1.65, 0.5))  # halfway from iteration 2 to 10
    fixed = PPOTrainer(fresh_ckpt, FakeEnv, PPOConfig())
    assert fixed.coefficients(7, 10) == (PPOConfig().anchor_coef, 0.0)


def test_learning_record_csv_and_png(fresh_ckpt, tmp_path):
    import csv

    result = PPOTrainer(fresh_ckpt, lambda: FakeEnv(info=True), PPOConfig(total_steps=64, n_steps=32)).train(
        tmp_path, show_progress=False)
    rows = list(csv.DictReader(open(tmp_path / "stage3_ppo.csv")))
    assert [int(r["iteration"]) for r in rows] == [0, 1] and rows[0]["held"] == "4" and rows[0]["episodes"] == "4"
    assert float(rows[0]["success_low"]) < 1.0 == float(rows[0]["success_high"])
    assert result.curves_png.stat().st_size > 10_000


class HiddenCoinEnv(FakeEnv):
    """Each episode's terminal reward is +1 or -1 by a coin the observation never shows; critic_features()
    shows it (the sim truth a privileged critic reads)."""

    def __init__(self):
        super().__init__()
        self.rng, self.coin = np.random.default_rng(0), 0.0

    def reset(self):
        obs = super().reset()
        if obs is not None:
            self.coin = float(self.rng.choice([-1.0, 1.0]))
        return obs

    def step(self, action):
        obs, _, done = super().step(action)
        return obs, (self.coin if done else 0.0), done

    def critic_features(self):
        return np.array([self.coin, 0.5], dtype=np.float32)


def _final_value_loss(ckpt, tmp_path, privileged: bool) -> float:
    torch.manual_seed(0)
    cfg = PPOConfig(total_steps=1536, n_steps=256, update_epochs=4, normalize_reward=False,
                    privileged_critic=privileged)
    trainer = PPOTrainer(ckpt, HiddenCoinEnv, cfg)
    result = trainer.train(tmp_path / f"p{privileged}", show_progress=False)
    loaded = load_checkpoint(result.checkpoint, ("actor",))
    assert set(loaded.modules) == {"encoder", "actor"}  # the privileged critic never enters the checkpoint
    return float(np.mean([it["v_loss"] for it in result.iterations[-2:]]))


def test_privileged_critic_predicts_what_the_observation_hides(fresh_ckpt, tmp_path):
    plain = _final_value_loss(fresh_ckpt, tmp_path, privileged=False)
    privileged = _final_value_loss(fresh_ckpt, tmp_path, privileged=True)
    assert plain > 0.2  # V(Z) cannot see the coin: it predicts about the mean, 0, against returns of +-0.93..1
    assert privileged < 0.3 * plain, (plain, privileged)


def test_privileged_critic_needs_critic_features(fresh_ckpt):
    from grasptune_sdk.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="critic_features"):
        PPOTrainer(fresh_ckpt, FakeEnv, PPOConfig(privileged_critic=True))
