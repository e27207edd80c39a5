"""``GraspTune/Refine-v0``: the Refiner's stepwise loop as a Gymnasium environment.

``reset(seed=...)`` draws a class and a training scene seed from the env's generator (so the same seed gives
the same episode), puts the proposal's error on it, runs the approach and returns the first refinement
observation. ``step(action)`` sends one normalised action through :meth:`Refiner.step` (the envelope clamps it,
the closure schedule moves the fingers). When refinement ends the same call finishes the episode (final
closure, post-close, lift, 3 s hold), so the last step carries the terminal reward.

* reward: the Stage III reward (:func:`grasptune_sdk.learn.reward.step_reward`, default weights);
* ``terminated``: the episode reached its outcome by readiness or an abort;
* ``truncated``: the refinement limit (N_ref ticks) forced final closure. The episode is still finished, so
  ``info["outcome"]`` holds its result and the reward includes its terminal terms, as in Stage III;
* ``info``: ``category``, ``scene_seed``, ``privileged_cue`` (the scripted teacher's 8-d p_t for the returned
  observation: actions and closure cues, training signal only, never part of the observation),
  ``reward_terms``, and once the episode ended ``outcome`` (stable_hold, reason, phase, trigger, steps).

Scenes whose refinement would end before its first tick (readiness at once, or an abort) have no observation
to return; ``reset`` draws the next scene, up to ``max_reset_tries`` times.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import gymnasium as gym
import numpy as np

from ..bench.plan import TRAINING_BIT
from ..errors import InvalidInputError
from ..learn.reward import RewardWeights, step_reward
from ..observation import Observation
from .options import RefineEnvOptions, build_world
from .spaces import NO_CUE, action_space, observation_space, to_dict


class RefineGymEnv(gym.Env):
    """Tactile refinement of one perturbed grasp proposal per episode (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, reward_weights: RewardWeights | None = None,
                 max_reset_tries: int = 20, **options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise InvalidInputError("render_mode", render_mode, "None or 'rgb_array'")
        self.options = RefineEnvOptions(**options)
        self.classes = self.options.resolved_classes()
        self.render_mode = render_mode
        self.weights = reward_weights or RewardWeights()
        self.max_reset_tries = int(max_reset_tries)
        self.observation_space = observation_space()
        self.action_space = action_space()
        self._core = None  # RefineEnv on a world, built on the first reset (spaces need no MuJoCo)
        self._obs: Observation | None = None
        self._scene: tuple[str, int] = ("", 0)
        self._view = None
        self._teacher = None  # the scripted controller whose p_t goes into info["privileged_cue"]

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        core = self._ensure_core()
        for _ in range(self.max_reset_tries):
            category = self.classes[int(self.np_random.integers(len(self.classes)))]
            scene_seed = TRAINING_BIT | int(self.np_random.integers(0, 2**31))  # never an evaluation seed
            obs = core.begin(category, scene_seed)
            if obs is not None:
                self._obs, self._scene = obs, (category, scene_seed)
                return to_dict(obs), self._info(obs, None, None)
        raise InvalidInputError("reset", self.max_reset_tries, "a scene whose refinement lasts at least one tick",
                                "raise max_reset_tries")

    def step(self, action):
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step(), and again after an episode ends")
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
        core = self._core
        nxt, reward_info, done = core.step(a)
        terms = step_reward(reward_info, a, self.weights)
        outcome = core.outcome if done else None
        obs = nxt if nxt is not None else core.refiner.last_observation or self._obs
        truncated = bool(done and outcome is not None and outcome.final_close_trigger == "limit")
        terminated = bool(done and not truncated)
        self._obs = None if done else obs
        return to_dict(obs), float(terms.total), terminated, truncated, self._info(obs, outcome, terms)

    def render(self):
        if self.render_mode != "rgb_array" or self._core is None:
            return None
        from ..replay.scene_view import SceneView

        if self._view is None:
            self._view = SceneView(self._core.world)
        return self._view.render()

    def close(self) -> None:
        if self._core is not None:
            self._core.world.close()
            self._core = None
        super().close()

    # ------------------------------------------------------------------ helpers
    def _ensure_core(self):
        if self._core is None:
            from ..refine_env import RefineEnv

            o = self.options
            self._core = RefineEnv(build_world(o), self.classes, noise_mm_max=o.noise_mm_max,
                                   noise_deg_max=o.noise_deg_max, generator=o.generator, occlusion=o.occlusion)
        return self._core

    def _info(self, obs: Observation, outcome, terms) -> dict[str, Any]:
        if self._teacher is None:
            from ..controllers import ScriptedController

            self._teacher = ScriptedController()
        cue = self._teacher.act(obs).cue if obs is not None else None
        info: dict[str, Any] = {"category": self._scene[0], "scene_seed": self._scene[1],
                                "privileged_cue": NO_CUE.copy() if cue is None else np.asarray(cue, np.float32)}
        if terms is not None:
            info["reward_terms"] = {k: float(v) for k, v in asdict(terms).items()}
        if outcome is not None:
            info["outcome"] = {"stable_hold": bool(outcome.stable_hold), "reason": outcome.reason,
                               "phase": outcome.phase.value, "trigger": outcome.final_close_trigger,
                               "refinement_steps": int(outcome.refinement_steps)}
        return info
