"""A reinforcement-learning view of the Refiner: PPO trains on exactly the deployed loop.

``reset()`` samples a class and an episode seed, perturbs the oracle proposal (lateral offset up to
``noise_mm_max``, yaw up to ``noise_deg_max``), and returns the first refinement observation; ``step(action)`` applies one action through the Refiner's
stepwise API and returns ``(next_obs | None, RewardInfo, done)``. When refinement ends, the episode is
finished (final closure, lift, 3 s hold) inside the same call and the terminal fields are filled.
Sim ground truth is used for the terminal ``dropped`` flag and, through :meth:`RefineEnv.critic_features`, for
a privileged critic's input; never for the observation.
"""

from __future__ import annotations

import numpy as np

from .bench.plan import training_seed
from .collect import ProposalSource, oracle_error
from .errors import InvalidInputError
from .observation import Observation
from .refiner import Refiner
from .types import Outcome


class _ExternalActions:
    """Stands in for a policy: actions come from the trainer through ``Refiner.step(action)``."""

    name = "external"
    refines = True

    def reset(self, proposal) -> None:
        pass

    def act(self, obs):
        raise RuntimeError("RefineEnv actions must be passed to step(action)")


class RefineEnv:
    """Episodes on a :class:`~grasptune_sdk.sim.SimWorld` for the Stage III PPO trainer.

    The default errors reach past the demonstrations' (20 mm, 10 deg) to 30 mm and 15 deg, where raw execution
    starts to fail (benchmarks/noise_sweep.py: raw 100 % up to 22 mm, 67.5 % at 30 mm): below that nearly every
    episode holds whatever the actor does, and PPO gets no signal to adapt from.
    """

    def __init__(self, world, classes: tuple[str, ...], seed: int = 0, noise_mm_max: float = 30.0,
                 noise_deg_max: float = 15.0, generator: str = "oracle", occlusion: float = 0.0,
                 tactile: str = "sim-indentation", registry=None) -> None:
        from .observers import Observers
        from .plugins import build_registry

        self.world = world
        self.registry = registry or build_registry()
        self.tactile = self.registry.make("tactile", tactile, world=world)
        self.observers = Observers(self.registry.plugin_manager)  # PPO episodes report to observer plugins too
        self.classes = tuple(classes)
        self.seed = seed
        self.noise = (noise_mm_max, noise_deg_max)
        self.generator = generator
        self.occlusion = float(occlusion)
        self._policy = _ExternalActions()
        self._source = ProposalSource(self.classes, registry=self.registry)
        self._episode = 0
        self.refiner: Refiner | None = None
        self.outcome: Outcome | None = None  # the finished episode's outcome (None while it runs)

    def reset(self) -> Observation | None:
        """The next episode of this env's fixed sequence (class ``k mod n``, training seed ``k``, stream 1)."""
        k = self._episode
        self._episode += 1
        category = self.classes[k % len(self.classes)]
        return self.begin(category, training_seed(self.seed, category, k, stream=1))

    def begin(self, category: str, seed: int) -> Observation | None:
        """Start the episode of scene ``(category, seed)``: its oracle error, proposal, approach, first tick.

        Returns None when refinement ended at once (readiness on the first tick, or an abort); the episode is
        then already finished and ``outcome`` is set. Also None, with ``outcome`` None, when no proposal fits
        the gripper.
        """
        noise_mm, noise_deg = oracle_error(seed, *self.noise)
        proposal, _ = self._source.propose(self.world, self.generator, category, seed, noise_mm, noise_deg,
                                           occlusion=self.occlusion)
        if proposal is None:  # nothing fits the gripper: no episode (the trainer draws the next one)
            self.refiner, self.outcome = None, None
            return None
        self.refiner = Refiner(self.world.arm, self.tactile, self._policy, self.world.camera,
                               grip_force_n=self.world.scene.grip_force_n, judge=self.world.judge_hold,
                               observers=self.observers)
        self.outcome = None
        obs = self.refiner.begin(proposal)
        if obs is None:
            self.outcome = self.refiner.finish()
        return obs

    def step(self, action: np.ndarray):
        from .learn.reward import RewardInfo

        assert self.refiner is not None, "call reset() first"
        result = self.refiner.step(np.asarray(action, dtype=np.float64))
        rec = result.record
        pending = result.obs
        soft = bool(pending.closure.soft_ready) if pending is not None else False
        strict = bool(pending.closure.strict_ready) if pending is not None else False
        if not result.done:
            return pending, RewardInfo(rec.area_left_px, rec.area_right_px, soft, strict), False
        outcome = self.outcome = self.refiner.finish()
        post = getattr(self.refiner, "post_close_features", None)
        lifted = outcome.phase.value in ("hold", "done")
        info = RewardInfo(
            rec.area_left_px, rec.area_right_px, soft, strict, terminal=True, stable_hold=outcome.stable_hold,
            dropped=lifted and not outcome.stable_hold, timeout=outcome.final_close_trigger == "limit",
            post_area_left_px=post.left.area_px if post else 0.0, post_area_right_px=post.right.area_px if post else 0.0,
        )
        return None, info, True

    def critic_features(self) -> np.ndarray:
        """Sim truth about the current state for a privileged critic (:mod:`grasptune_sdk.sim.critic_truth`);
        call it while an episode runs, on the state the last observation was taken in."""
        from .sim.critic_truth import critic_features

        assert self.refiner is not None and self.refiner.envelope is not None, "no episode is running"
        env = self.refiner.envelope
        return critic_features(self.world, env.proposal, env.residual, env.bounds)


class MixedRefineEnv:
    """Several :class:`RefineEnv` in a fixed rotation: episode ``k`` comes from ``envs[pattern[k mod len]]``.

    Stage III uses it to oversample the hard part of the distribution (for example two hard-world episodes,
    one realistic oracle episode and one realistic VGN episode in every four); each env keeps its own scene
    sequence, so the episodes are the same whatever the policy does.
    """

    def __init__(self, envs, pattern: tuple[int, ...] | None = None) -> None:
        self.envs = list(envs)
        self.pattern = tuple(range(len(self.envs))) if pattern is None else tuple(pattern)
        if not self.envs or not self.pattern or not all(0 <= i < len(self.envs) for i in self.pattern):
            raise InvalidInputError("pattern", self.pattern, f"indices into the {len(self.envs)} envs")
        self._k = 0
        self.current: RefineEnv = self.envs[0]

    def reset(self) -> Observation | None:
        self.current = self.envs[self.pattern[self._k % len(self.pattern)]]
        self._k += 1
        return self.current.reset()

    def step(self, action: np.ndarray):
        return self.current.step(action)

    def critic_features(self) -> np.ndarray:
        return self.current.critic_features()

    @property
    def outcome(self) -> Outcome | None:
        return self.current.outcome
