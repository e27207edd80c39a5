"""Stage III PPO on the deployed loop: clipped objective, GAE, clipped value loss, on the frozen Z.

The environment contract (the lead's wrapper around the Refiner)::

    env = env_factory()
    obs = env.reset()                        # Observation, or None when no episode could start
    obs, info, done = env.step(action)       # action (4,) in [-1, 1]; info a RewardInfo (or a float reward)

``next_obs`` is None once the episode is over. Reward terms are in :mod:`.reward`. Recipe (CleanRL's
continuous PPO, tuned after DPPO for a distilled actor; specs/learning.md 1.2-1.3): per-minibatch advantage
normalisation, value clipping, grad-norm clip 0.5, running return-std reward scaling, a critic warm-up
iteration before actor updates, a 10x smaller actor LR than critic LR, KL early stop. The encoder is frozen,
so rollouts store Z and the update epochs never re-run the encoder.

Anchor to the warm start (``anchor_coef``): the loss adds ``anchor_coef * KL(pi_theta || pi_warm)`` on the
rollout states, pi_warm being the frozen distilled actor. Without it, in states where every episode succeeds the
normalised advantages are pure noise and the mean random-walks; because actions integrate into the residual,
a small bias saturates the envelope (measured on the v3 policy, trained without it: final yaw residual at +5 deg
in 47 % of antipodal episodes after PPO, 3 % after the warm start; oracle 25 mm / 15 deg reduced sample 255/264
held after PPO, 264/264 after the warm start). This is the KL-to-reference penalty of RL fine-tuning of pretrained
policies; PPO can still move the mean where the reward gives a consistent signal. Defaults (anchor 3.0, KL stop
0.02) against (1.0, 0.05) on the same warm start: 264/264 vs 263/264 on that sample, 241 vs 242 of 246 after VGN,
final yaw residual at +5 deg in 24 % of those oracle episodes for (1.0, 0.05), 8 % for the defaults.

Two schedules for fine-tuning where episodes fail (issue 11), both linear over the actor iterations and off by
default: ``anchor_final_coef`` anneals the anchor from ``anchor_coef`` (a tight start while the critic is
still poor, freedom later); ``teacher_coef`` -> ``teacher_final_coef`` weighs DAgger-style relabelling: a
``teacher(obs) -> action`` (the scripted controller) labels every state the policy itself visits, and the
actor's mean is pulled toward that label by a squared error. It corrects the distilled policy on states the
demonstrations never reached, which is where it falls below its teacher.

``privileged_critic`` (off by default) replaces the critic ``V(Z)`` by ``V(Z, p)``
(:class:`~.actor.PrivilegedCritic`), ``p`` being the environment's ``critic_features()``: sim truth about the
object relative to the hand. The actor still reads Z alone and is what the checkpoint keeps.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch.distributions import Normal, kl_divergence

from ..errors import InvalidInputError
from .actor import PrivilegedCritic
from .checkpoint import load_checkpoint, save_checkpoint
from .inputs import observation_tensors
from .reward import RewardInfo, RewardWeights, step_reward
from .ppo_log import save_learning_curve, write_iterations_csv
from .trainutil import progress

__all__ = ["PPOConfig", "PPOTrainer", "PPOResult", "RewardInfo", "RewardWeights", "gae", "step_reward"]


@dataclass(frozen=True)
class PPOConfig:
    total_steps: int = 20_000
    n_steps: int = 2048  # environment steps per rollout
    update_epochs: int = 10
    minibatch_size: int = 64
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_coef: float = 0.2
    vf_coef: float = 0.5
    ent_coef: float = 0.0
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    max_grad_norm: float = 0.5
    target_kl: float | None = 0.02
    anchor_coef: float = 3.0  # weight of KL(pi || pi_warm); 0 = plain PPO
    anchor_final_coef: float | None = None  # anneal the anchor linearly to this (None: fixed)
    teacher_coef: float = 0.0  # weight of the DAgger relabelling loss (needs a teacher)
    teacher_final_coef: float | None = None  # anneal it linearly to this (None: fixed)
    critic_warmup_iters: int = 1
    privileged_critic: bool = False  # V(Z, p) on the env's critic_features() instead of V(Z)
    normalize_reward: bool = True
    max_reset_tries: int = 20
    seed: int = 0
    weights: RewardWeights = field(default_factory=RewardWeights)

    @property
    def uses_teacher(self) -> bool:
        """Whether any iteration weighs the DAgger relabelling loss (then a teacher is required)."""
        return self.teacher_coef > 0 or (self.teacher_final_coef or 0.0) > 0


@dataclass
class PPOResult:
    checkpoint: Path
    curves_png: Path
    iterations: list[dict]  # per-iteration statistics
    episode_returns: list[float]
    episode_success: list[bool]
    wall_s: float


def gae(rewards: np.ndarray, values: np.ndarray, dones: np.ndarray, last_value: float, gamma: float,
        lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation over one rollout; returns (advantages, returns).

    ``dones[t]`` means the episode ended with step ``t`` (no bootstrap past it); ``last_value`` is V of the
    observation after the rollout's last step (used only when that step did not end an episode).
    """
    n = len(rewards)
    adv = np.zeros(n, dtype=np.float64)
    last = 0.0
    for t in reversed(range(n)):
        next_v = last_value if t == n - 1 else values[t + 1]
        nonterminal = 1.0 - float(dones[t])
        delta = rewards[t] + gamma * next_v * nonterminal - values[t]
        last = delta + gamma * lam * nonterminal * last
        adv[t] = last
    return adv, adv + np.asarray(values, dtype=np.float64)


class RunningStd:
    """Running variance of the discounted return, for reward scaling (CleanRL's NormalizeReward)."""

    def __init__(self, gamma: float) -> None:
        self.gamma, self.ret, self.count, self.mean, self.m2 = gamma, 0.0, 0, 0.0, 0.0

    def scale(self, reward: float, done: bool) -> float:
        self.ret = self.ret * self.gamma + reward
        self.count += 1
        delta = self.ret - self.mean
        self.mean += delta / self.count
        self.m2 += delta * (self.ret - self.mean)
        if done:
            self.ret = 0.0
        std = math.sqrt(self.m2 / self.count) if self.count > 1 else 1.0
        return reward / (std + 1e-8) if std > 1e-8 else reward


class PPOTrainer:
    """PPO fine-tuning of an ``actor`` checkpoint (the Stage III warm start) against ``env_factory()``."""

    def __init__(self, policy_ckpt: str | os.PathLike[str], env_factory: Callable[[], object],
                 config: PPOConfig | None = None, teacher: Callable[[object], np.ndarray] | None = None) -> None:
        self.config = cfg = config or PPOConfig()
        if cfg.total_steps < 1 or cfg.n_steps < 1 or cfg.minibatch_size < 1:
            raise InvalidInputError("config", cfg, "total_steps, n_steps, minibatch_size >= 1")
        if cfg.uses_teacher and teacher is None:
            raise InvalidInputError("teacher", None, "a teacher(obs) -> action callable when teacher_coef > 0")
        self.teacher = teacher if cfg.uses_teacher else None
        ckpt = load_checkpoint(policy_ckpt, ("actor",))
        self.source_meta = ckpt.meta
        self.encoder = ckpt.modules["encoder"].requires_grad_(False).eval()
        self.actor = ckpt.modules["actor"].train()
        self.env = env_factory()
        torch.manual_seed(cfg.seed)
        a = self.actor
        self.actor_opt = torch.optim.Adam(list(a.actor.parameters()) + list(a.mean_head.parameters()) + [a.log_std],
                                          lr=cfg.actor_lr, eps=1e-5)
        self.critic_opt = torch.optim.Adam(a.critic.parameters(), lr=cfg.critic_lr, eps=1e-5)
        self.anchor = copy.deepcopy(a).requires_grad_(False).eval()  # pi_warm, frozen
        self.reward_scale = RunningStd(cfg.gamma)
        self.privileged_critic: PrivilegedCritic | None = None
        self._first_obs = None  # an episode already begun (sizing the privileged critic needs one)
        if cfg.privileged_critic:
            if not callable(getattr(self.env, "critic_features", None)):
                raise InvalidInputError("env", type(self.env).__name__,
                                        "an environment with critic_features() when privileged_critic is on")
            # the feature count is the env's, read on its first episode, which training then continues
            self._first_obs = self._reset()
            n_priv = len(self.env.critic_features())
            self.privileged_critic = PrivilegedCritic(self.encoder.config.z_dim, n_priv, a.config.hidden).train()
            self.critic_opt = torch.optim.Adam(self.privileged_critic.parameters(), lr=cfg.critic_lr, eps=1e-5)

    def _critic_input(self) -> torch.Tensor:
        """The privileged features of the env's current state (1, P), or (1, 0) without a privileged critic."""
        if self.privileged_critic is None:
            return torch.zeros(1, 0)
        return torch.from_numpy(np.asarray(self.env.critic_features(), dtype=np.float32)).unsqueeze(0)

    def _value(self, z: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
        return self.actor.value(z) if self.privileged_critic is None else self.privileged_critic(z, p)

    def _clipped_parameters(self) -> list[torch.nn.Parameter]:
        """What the grad-norm clip spans: the actor-critic, and the privileged critic when there is one."""
        extra = [] if self.privileged_critic is None else list(self.privileged_critic.parameters())
        return list(self.actor.parameters()) + extra

    @torch.no_grad()
    def _z(self, obs) -> torch.Tensor:
        return self.encoder.encode(*observation_tensors(obs))

    def _reset(self):
        for _ in range(self.config.max_reset_tries):
            obs = self.env.reset()
            if obs is not None:
                return obs
        raise InvalidInputError("env.reset()", None, "an Observation within max_reset_tries attempts")

    def _reward(self, info, action: np.ndarray) -> float:
        if isinstance(info, RewardInfo):
            return step_reward(info, action, self.config.weights).total
        return float(info)  # an environment may compute its own reward

    def _rollout(self, n: int, obs, ep: dict) -> tuple[dict, object]:
        z_buf = torch.zeros(n, self.encoder.config.z_dim)
        p_buf: list[torch.Tensor] = []  # privileged critic features per step ((1, 0) each without one)
        act = np.zeros((n, 4), np.float32)
        label = np.zeros((n, 4), np.float32)  # the teacher's action on the policy's own state (DAgger)
        logp, val, rew, raw, done = (np.zeros(n) for _ in range(5))
        for t in range(n):
            z, p = self._z(obs), self._critic_input()
            with torch.no_grad():
                dist = self.actor.distribution(z)
                a = dist.sample()
                logp[t], val[t] = float(dist.log_prob(a).sum()), float(self._value(z, p))
            p_buf.append(p)
            z_buf[t], act[t] = z[0], a[0].numpy()
            if self.teacher is not None:
                label[t] = np.clip(self.teacher(obs), -1.0, 1.0)
            next_obs, info, d = self.env.step(np.clip(act[t], -1.0, 1.0))
            d = bool(d) or next_obs is None
            r = self._reward(info, np.clip(act[t], -1.0, 1.0))
            ep["ret"] += r
            raw[t] = r
            rew[t] = self.reward_scale.scale(r, d) if self.config.normalize_reward else r
            done[t] = d
            if d:
                ep["returns"].append(ep["ret"])
                ep["success"].append(bool(getattr(info, "stable_hold", False)))
                ep["ret"] = 0.0
                obs = self._reset()
            else:
                obs = next_obs
        with torch.no_grad():
            last_v = float(self._value(self._z(obs), self._critic_input()))
        adv, ret = gae(rew, val, done, last_v, self.config.gamma, self.config.gae_lambda)
        buf = {"z": z_buf, "p": torch.cat(p_buf), "act": torch.from_numpy(act), "label": torch.from_numpy(label),
               "logp": torch.from_numpy(logp).float(),
               "val": torch.from_numpy(val).float(), "adv": torch.from_numpy(adv).float(),
               "ret": torch.from_numpy(ret).float(), "raw_reward_mean": float(raw.mean())}
        return buf, obs

    def _anchor_kl(self, z: torch.Tensor, dist: Normal) -> torch.Tensor:
        """Mean over the batch of KL(pi_theta(.|z) || pi_warm(.|z)), summed over the 4 action dimensions."""
        with torch.no_grad():
            ref = self.anchor.distribution(z)
        return kl_divergence(dist, ref).sum(-1).mean()

    def coefficients(self, it: int, n_iters: int) -> tuple[float, float]:
        """(anchor, teacher) weights at iteration ``it``: linear from the first actor iteration to the last."""
        cfg = self.config
        first, last = cfg.critic_warmup_iters, max(cfg.critic_warmup_iters, n_iters - 1)
        frac = 0.0 if last == first else min(1.0, max(0.0, (it - first) / (last - first)))

        def sched(start: float, end: float | None) -> float:
            return start if end is None else start + (end - start) * frac

        return sched(cfg.anchor_coef, cfg.anchor_final_coef), sched(cfg.teacher_coef, cfg.teacher_final_coef)

    def _update(self, buf: dict, actor_on: bool, anchor_coef: float | None = None,
                teacher_coef: float = 0.0) -> dict[str, float]:
        cfg, a = self.config, self.actor
        anchor_coef = cfg.anchor_coef if anchor_coef is None else anchor_coef
        n = buf["z"].shape[0]
        stats = {"pg_loss": [], "v_loss": [], "approx_kl": [], "clipfrac": [], "anchor_kl": [], "teacher_mse": []}
        for _ in range(cfg.update_epochs):
            perm = torch.randperm(n)
            stop = False
            for s in range(0, n, cfg.minibatch_size):
                mb = perm[s:s + cfg.minibatch_size]
                z, act, priv = buf["z"][mb], buf["act"][mb], buf["p"][mb]
                dist = a.distribution(z)
                new_logp = dist.log_prob(act).sum(-1)
                logratio = new_logp - buf["logp"][mb]
                ratio = logratio.exp()
                adv = buf["adv"][mb]
                if len(mb) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg = torch.max(-adv * ratio, -adv * ratio.clamp(1 - cfg.clip_coef, 1 + cfg.clip_coef)).mean()
                v = self._value(z, priv)
                v_clip = buf["val"][mb] + (v - buf["val"][mb]).clamp(-cfg.clip_coef, cfg.clip_coef)
                v_loss = 0.5 * torch.max((v - buf["ret"][mb]) ** 2, (v_clip - buf["ret"][mb]) ** 2).mean()
                ent = dist.entropy().sum(-1).mean()
                anchored = actor_on and anchor_coef > 0  # the critic warm-up never reads the actor loss
                anchor = self._anchor_kl(z, dist) if anchored else torch.zeros(())
                relabel = ((dist.mean - buf["label"][mb]) ** 2).sum(-1).mean() if self.teacher is not None \
                    else torch.zeros(())
                actor_loss = pg - cfg.ent_coef * ent + anchor_coef * anchor + teacher_coef * relabel
                loss = cfg.vf_coef * v_loss + (actor_loss if actor_on else 0.0)
                self.actor_opt.zero_grad(set_to_none=True)
                self.critic_opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self._clipped_parameters(), cfg.max_grad_norm)
                self.critic_opt.step()
                if actor_on:
                    self.actor_opt.step()
                with torch.no_grad():
                    kl = float(((ratio - 1) - logratio).mean())
                stats["pg_loss"].append(float(pg.detach())), stats["v_loss"].append(float(v_loss.detach()))
                stats["approx_kl"].append(kl)
                stats["anchor_kl"].append(float(anchor.detach()))
                stats["teacher_mse"].append(float(relabel.detach()))
                stats["clipfrac"].append(float(((ratio - 1).abs() > cfg.clip_coef).float().mean()))
                if actor_on and cfg.target_kl is not None and kl > cfg.target_kl:
                    stop = True
                    break
            if stop:
                break
        return {k: float(np.mean(v)) for k, v in stats.items()}

    def train(self, out_dir: str | os.PathLike[str], show_progress: bool = True,
              name: str = "stage3.pt") -> PPOResult:
        """Run ``total_steps`` environment steps of PPO; write ``out_dir/stage3.pt`` (kind "actor") and curves."""
        cfg, t0 = self.config, time.perf_counter()
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        ep = {"ret": 0.0, "returns": [], "success": []}
        first, self._first_obs = self._first_obs, None
        iterations, obs, done_steps = [], first if first is not None else self._reset(), 0
        n_iters = math.ceil(cfg.total_steps / cfg.n_steps)
        with progress("Stage III PPO", cfg.total_steps, show_progress) as advance:
            for it in range(n_iters):
                n = min(cfg.n_steps, cfg.total_steps - done_steps)
                n_eps_before = len(ep["returns"])
                buf, obs = self._rollout(n, obs, ep)
                anchor_coef, teacher_coef = self.coefficients(it, n_iters)
                stats = self._update(buf, actor_on=it >= cfg.critic_warmup_iters, anchor_coef=anchor_coef,
                                     teacher_coef=teacher_coef)
                done_steps += n
                recent = ep["returns"][n_eps_before:]
                held = ep["success"][n_eps_before:]
                stats.update(iteration=it, steps=done_steps, episodes=len(recent), held=int(sum(held)),
                             anchor_coef=anchor_coef, teacher_coef=teacher_coef,
                             mean_return=float(np.mean(recent)) if recent else float("nan"),
                             success_rate=float(np.mean(held)) if held else float("nan"),
                             std=float(self.actor.std().mean().detach()), reward_mean=buf["raw_reward_mean"])
                iterations.append(stats)
                # the record so far, after every iteration: a long run shows its curve while it runs, and an
                # interrupted one keeps what it learned about itself
                write_iterations_csv(out / "stage3_ppo.csv", iterations)
                advance(n, ret=stats["mean_return"], kl=stats["approx_kl"])
        wall = time.perf_counter() - t0
        meta = dict(self.source_meta, stage="3-ppo", ppo=asdict(cfg), ppo_iterations=iterations, wall_s=wall,
                    episodes=len(ep["returns"]))
        path = save_checkpoint(out / name, "actor", {"encoder": self.encoder, "actor": self.actor}, meta)
        png = save_learning_curve(out / "stage3_ppo.png", iterations)
        write_iterations_csv(out / "stage3_ppo.csv", iterations)
        (out / "stage3_ppo_history.json").write_text(json.dumps({"iterations": iterations, "wall_s": wall}, indent=1))
        return PPOResult(path, png, iterations, ep["returns"], ep["success"], wall)
