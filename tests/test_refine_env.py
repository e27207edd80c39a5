"""RefineEnv on the real MuJoCo world: the PPO view of the deployed loop."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from grasptune_sdk.learn.reward import RewardInfo  # noqa: E402
from grasptune_sdk.observation import Observation  # noqa: E402
from grasptune_sdk.refine_env import RefineEnv  # noqa: E402
from grasptune_sdk.sim import SimWorld  # noqa: E402


@pytest.fixture(scope="module")
def world():
    with SimWorld(tactile_shape=(100, 175)) as w:
        yield w


def test_an_episode_runs_to_a_terminal_reward(world):
    env = RefineEnv(world, ("apple", "lemon"), seed=3)
    obs = None
    while obs is None:  # an episode whose refinement ends on its first tick yields no observation
        obs = env.reset()
    assert isinstance(obs, Observation)
    steps, done, info = 0, False, None
    while not done:
        obs, info, done = env.step(np.zeros(4))
        steps += 1
        assert steps <= 200, "the refinement limit (N_ref = 200) must end the episode"
        if not done:
            assert isinstance(obs, Observation) and not info.terminal
    assert obs is None and isinstance(info, RewardInfo) and info.terminal
    # the PPO view is the deployed loop: the same proposal, executed by Refiner.execute with a policy that
    # always outputs zeros, ends the same way after the same number of refinement steps
    outcome = _execute_zero_policy(world, env.refiner.proposal)
    assert (info.stable_hold, steps) == (outcome.stable_hold, outcome.refinement_steps)
    assert info.timeout == (outcome.final_close_trigger == "limit")


class _Zeros:
    name, refines = "zeros", True

    def reset(self, proposal):
        pass

    def act(self, obs):
        from grasptune_sdk.protocols import PolicyOutput

        return PolicyOutput(np.zeros(4, dtype=np.float32))


def _execute_zero_policy(world, proposal):
    from grasptune_sdk.refiner import Refiner
    from grasptune_sdk.sim import EpisodeSpec

    scene = world.scene
    world.reset(EpisodeSpec(category=scene.category, seed=scene.seed, occlusion=0.0))
    return Refiner(world.arm, world.tactile, _Zeros(), world.camera, judge=world.judge_hold).execute(proposal)


def test_errors_reach_past_the_demonstrations_and_classes_cycle(world):
    env = RefineEnv(world, ("apple", "lemon"), seed=0)
    assert env.noise == (30.0, 15.0)  # past the demos' 20 mm / 10 deg, where raw execution starts to fail
    seen = []
    for _ in range(4):
        env.reset()
        seen.append(world.scene.category)  # an unfinished episode is simply dropped by the next reset
    assert seen == ["apple", "lemon", "apple", "lemon"]


def test_softball_has_no_episode_in_the_85_mm_gripper(world):
    """The oracle has no grasp for a 97 mm sphere in the 2F-85: begin() yields no episode instead of raising."""
    env = RefineEnv(world, ("softball",), seed=0)
    assert env.reset() is None and env.refiner is None and env.outcome is None


def test_mixed_env_follows_its_pattern(world):
    from grasptune_sdk.refine_env import MixedRefineEnv

    a, b = RefineEnv(world, ("apple",), seed=0), RefineEnv(world, ("lemon",), seed=1)
    mix = MixedRefineEnv([a, b], pattern=(0, 0, 1))
    seen = []
    for _ in range(6):
        mix.reset()
        seen.append(world.scene.category)
    assert seen == ["apple", "apple", "lemon"] * 2 and a._episode == 4 and b._episode == 2
    with pytest.raises(ValueError, match="pattern"):
        MixedRefineEnv([a], pattern=(0, 1))


def test_critic_features_describe_the_running_episode(world):
    from grasptune_sdk.sim.critic_truth import CRITIC_FEATURES

    env = RefineEnv(world, ("apple",), seed=3)
    obs = None
    while obs is None:
        obs = env.reset()
    p = env.critic_features()
    assert p.shape == (len(CRITIC_FEATURES),) and p.dtype == np.float32 and np.all(np.isfinite(p))
    assert p[CRITIC_FEATURES.index("friction")] == pytest.approx(world.scene.friction)


def test_truth_relabel_labels_come_from_the_truth_teacher_of_the_running_episode(world):
    from grasptune_sdk.controllers import ScriptedController
    from grasptune_sdk.learn.stage3 import _TruthTeacher
    from grasptune_sdk.sim.teacher import TruthCentredTeacher

    env = RefineEnv(world, ("apple", "lemon"), seed=3)
    labeller = _TruthTeacher(env)
    differs = 0
    for _ in range(4):
        obs = None
        while obs is None:
            obs = env.reset()
        label = labeller(obs)
        reference = TruthCentredTeacher(world)
        reference.reset(env.refiner.proposal)
        assert label == pytest.approx(np.asarray(reference.act(obs).action, dtype=np.float32))
        scripted = ScriptedController()
        scripted.reset(env.refiner.proposal)
        differs += not np.allclose(label, scripted.act(obs).action)
        done = False
        while not done:  # the episode runs on the labels, so the next one starts from a fresh touch memory
            obs, _, done = env.step(label)
            if not done:
                label = labeller(obs)
    assert differs >= 1  # 0-30 mm oracle errors: the truth aims the pre-contact centring elsewhere
