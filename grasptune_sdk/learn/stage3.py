"""Stage III in closed loop: which episodes PPO sees, with which recipe, and whether it beat its warm start.

``grasptune train`` calls :func:`run_stage3` after the Stage III warm start. It

* builds the episode mix (:data:`DEFAULT_MIX`): half the episodes in the hard world (20-30 mm / 10-15 deg
  oracle errors, mu 0.3-0.5, a noisier sensor), where about two thirds of raw executions fail, and half in the
  realistic world, on the oracle error model and on VGN's top admitted grasp, so PPO sees failures to learn
  from and the benchmark's own proposal sources;
* runs PPO with a named recipe (:data:`RECIPES`);
* probes the warm start and the final policy, deterministic (the actor's mean, as deployed), on the same
  fixed hard-world training scenes (stream 2: disjoint from the PPO episodes and from every evaluation scene)
  and writes ``stage3_report.json`` with both rates and their difference.

No checkpoint is selected: the final one is the policy.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ..bench.plan import training_seed
from ..bench.stats import Difference, Rate
from ..errors import InvalidInputError
from .ppo import PPOConfig, PPOResult, PPOTrainer


@dataclass(frozen=True)
class EpisodeSource:
    """Where a Stage III episode comes from: a world, a proposal generator and an extra uniform oracle error."""

    world: str
    generator: str = "oracle"
    noise_mm_max: float = 0.0
    noise_deg_max: float = 0.0


DEFAULT_MIX: tuple[EpisodeSource, ...] = (EpisodeSource("hard"), EpisodeSource("realistic"),
                                          EpisodeSource("realistic", "vgn"))
# hard, realistic oracle, hard, realistic VGN: half the episodes from the hard world
DEFAULT_PATTERN: tuple[int, ...] = (0, 1, 0, 2)

RECIPES: dict[str, PPOConfig] = {
    # the v4 recipe: a fixed KL anchor to the warm start, one critic warm-up iteration
    "anchored": PPOConfig(),
    # value warm-up of two iterations and the anchor annealed 3.0 -> 0.3: more room for PPO late in training
    "annealed": PPOConfig(critic_warmup_iters=2, anchor_coef=3.0, anchor_final_coef=0.3),
    # the same plus DAgger relabelling by the scripted teacher, annealed 1.0 -> 0.1 (issue 11's candidates
    # from RL fine-tuning of pretrained policies)
    "relabel": PPOConfig(critic_warmup_iters=2, anchor_coef=3.0, anchor_final_coef=0.3, teacher_coef=1.0,
                         teacher_final_coef=0.1),
    # relabel with an asymmetric critic V(Z, p) on sim truth (sim/critic_truth.py): the last candidate
    "privileged": PPOConfig(critic_warmup_iters=2, anchor_coef=3.0, anchor_final_coef=0.3, teacher_coef=1.0,
                            teacher_final_coef=0.1, privileged_critic=True),
    # relabel with the labels of the privileged teacher (the paper's distillation from a privileged teacher):
    # the truth-centred scripted controller, sim/teacher.py
    "truth-relabel": PPOConfig(critic_warmup_iters=2, anchor_coef=3.0, anchor_final_coef=0.3, teacher_coef=1.0,
                               teacher_final_coef=0.1),
    # the same labels with no KL anchor and the relabelling weight fixed at 1.0: DAgger toward the privileged
    # teacher plus PPO (truth-relabel's actor kept to its warm start and never learnt the labels)
    "truth-dagger": PPOConfig(critic_warmup_iters=2, anchor_coef=0.0, teacher_coef=1.0),
}
# recipes whose DAgger labels come from the truth-centred teacher rather than the scripted controller
TRUTH_LABELLED = frozenset({"truth-relabel", "truth-dagger"})
DEFAULT_RECIPE = "relabel"
PROBE_EPISODES = 60


@dataclass(frozen=True)
class Probe:
    """Deterministic episodes of one checkpoint on the fixed probe scenes: who held."""

    checkpoint: str
    held: tuple[bool, ...]
    scenes: tuple[tuple[str, int], ...]

    @property
    def rate(self) -> Rate:
        return Rate(n=len(self.held), successes=sum(self.held))


@dataclass(frozen=True)
class Stage3Report:
    warm: Probe
    final: Probe
    ppo: PPOResult
    recipe: str
    config: PPOConfig  # what PPO ran with: the recipe with this run's budget, seed and anchor

    def to_json(self) -> dict:
        diff = Difference(self.final.rate, self.warm.rate)
        return {"recipe": self.recipe, "ppo_config": asdict(self.config),
                "probe_world": "hard", "probe_stream": 2,
                "warm_start": self.warm.rate.to_json(), "final": self.final.rate.to_json(),
                "final_minus_warm": diff.to_json(), "episodes": len(self.ppo.episode_returns),
                "episodes_held": int(sum(self.ppo.episode_success)), "wall_s": self.ppo.wall_s}


class _ScriptedTeacher:
    """The DAgger labeller: the scripted controller's action on the policy's own observation."""

    def __init__(self) -> None:
        from ..controllers import ScriptedController

        self.controller = ScriptedController()

    def __call__(self, obs) -> np.ndarray:
        return np.asarray(self.controller.act(obs).action, dtype=np.float32)


class _TruthTeacher:
    """The DAgger labeller of the :data:`TRUTH_LABELLED` recipes:
    :class:`~grasptune_sdk.sim.teacher.TruthCentredTeacher` (the scripted controller with its pre-contact
    centring aimed by sim truth) on the policy's own observation, in the world and for the proposal of the
    episode that produced it. Sim truth reaches only the labels, never the actor's input, so the trained actor
    stays deployable."""

    def __init__(self, env) -> None:
        self.env = env  # a RefineEnv or MixedRefineEnv, mid-episode whenever the trainer asks for a label
        self._teachers: dict[int, object] = {}  # id(world) -> its teacher
        self._proposal = None

    def __call__(self, obs) -> np.ndarray:
        from ..sim.teacher import TruthCentredTeacher

        env = getattr(self.env, "current", self.env)
        proposal = env.refiner.proposal
        teacher = self._teachers.get(id(env.world))
        if teacher is None:
            teacher = self._teachers[id(env.world)] = TruthCentredTeacher(env.world)
        if proposal is not self._proposal:  # a new episode: the teacher's touch memory starts afresh
            teacher.reset(proposal)
            self._proposal = proposal
        return np.asarray(teacher.act(obs).action, dtype=np.float32)


def _env(world, classes: tuple[str, ...], source: EpisodeSource, seed: int, tactile: str = "sim-indentation"):
    from ..refine_env import RefineEnv

    return RefineEnv(world, classes, seed=seed, noise_mm_max=source.noise_mm_max,
                     noise_deg_max=source.noise_deg_max, generator=source.generator, tactile=tactile)


def probe(checkpoint: str | os.PathLike[str], world, classes: tuple[str, ...], n_episodes: int = PROBE_EPISODES,
          seed: int = 0) -> Probe:
    """``n_episodes`` deterministic episodes of ``checkpoint`` in ``world`` on training scenes of stream 2
    (class ``k mod len(classes)``); scenes with no proposal that fits the gripper are skipped."""
    from .policy import GraspTunePolicy

    policy = GraspTunePolicy(checkpoint)
    env = _env(world, classes, EpisodeSource(world.config.name), seed)
    held, scenes = [], []
    for k in range(n_episodes):
        category = classes[k % len(classes)]
        scene_seed = training_seed(seed, category, k, stream=2)
        obs = env.begin(category, scene_seed)
        if env.refiner is None:
            continue
        while obs is not None:  # None once the episode is finished
            obs, _, _ = env.step(policy.act(obs).action)
        held.append(bool(env.outcome.stable_hold))
        scenes.append((category, scene_seed))
    return Probe(str(checkpoint), tuple(held), tuple(scenes))


def run_stage3(warm_checkpoint: str | os.PathLike[str], out_dir: str | os.PathLike[str], classes: tuple[str, ...],
               total_steps: int, seed: int = 0, tactile_shape: tuple[int, int] = (200, 350),
               recipe: str = DEFAULT_RECIPE, anchored: bool = True, mix: tuple[EpisodeSource, ...] = DEFAULT_MIX,
               pattern: tuple[int, ...] = DEFAULT_PATTERN, probe_episodes: int = PROBE_EPISODES,
               show_progress: bool = True, tactile: str = "sim-indentation") -> Stage3Report:
    """PPO from ``warm_checkpoint`` on the episode mix; writes ``stage3.pt``, the CSV / PNG learning record
    and ``stage3_report.json`` into ``out_dir``. ``anchored=False`` drops the KL anchor (the no-pretraining
    ablation has nothing to stay near). ``tactile`` names the simulated tactile backend the PPO episodes read."""
    from ..sim import SimWorld

    if recipe not in RECIPES:
        raise InvalidInputError("recipe", recipe, " | ".join(RECIPES))
    cfg = replace(RECIPES[recipe], total_steps=total_steps, n_steps=min(2048, total_steps), seed=seed)
    if not anchored:
        cfg = replace(cfg, anchor_coef=0.0, anchor_final_coef=None)
    out = Path(out_dir)
    worlds: dict[str, SimWorld] = {}
    try:
        for name in {s.world for s in mix} | {"hard"}:
            worlds[name] = SimWorld(tactile_shape=tactile_shape, world=name)
        envs = [_env(worlds[s.world], classes, s, seed * 100 + i, tactile) for i, s in enumerate(mix)]
        from ..refine_env import MixedRefineEnv

        env = MixedRefineEnv(envs, pattern)
        teacher = None if not cfg.uses_teacher else _TruthTeacher(env) if recipe in TRUTH_LABELLED \
            else _ScriptedTeacher()
        warm = probe(warm_checkpoint, worlds["hard"], classes, probe_episodes, seed)
        result = PPOTrainer(warm_checkpoint, lambda: env, cfg, teacher=teacher).train(out, show_progress)
        final = probe(result.checkpoint, worlds["hard"], classes, probe_episodes, seed)
    finally:
        for w in worlds.values():
            w.close()
    report = Stage3Report(warm, final, result, recipe, cfg)
    (out / "stage3_report.json").write_text(json.dumps(report.to_json(), indent=2))
    return report
