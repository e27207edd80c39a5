"""GraspTune/Refine-v0: a standard Gymnasium environment on the deployed refinement loop."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

gym = pytest.importorskip("gymnasium")

import grasptune_sdk.envs  # noqa: E402,F401  (registers the ids)
from grasptune_sdk.envs.options import RefineEnvOptions  # noqa: E402
from grasptune_sdk.errors import InvalidInputError  # noqa: E402
from grasptune_sdk.observation import STATE_DIM

KW = dict(classes=("apple", "lemon", "banana"), tactile_shape=(100, 175))


@pytest.fixture(scope="module")
def env():
    e = gym.make("GraspTune/Refine-v0", **KW)
    yield e
    e.close()


def test_check_env_passes(env):
    from gymnasium.utils.env_checker import check_env

    check_env(env.unwrapped, skip_render_check=True)


def test_same_seed_same_episode_and_different_seeds_differ(env):
    a, info_a = env.reset(seed=11)
    b, info_b = env.reset(seed=11)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert info_a["scene_seed"] == info_b["scene_seed"] and info_a["category"] == info_b["category"]
    steps_a = [env.step(np.full(4, 0.3, np.float32))[0]["state"] for _ in range(3)]
    env.reset(seed=11)
    steps_b = [env.step(np.full(4, 0.3, np.float32))[0]["state"] for _ in range(3)]
    np.testing.assert_array_equal(np.stack(steps_a), np.stack(steps_b))
    _, info_c = env.reset(seed=12)
    assert info_c["scene_seed"] != info_a["scene_seed"]


def test_episode_ends_with_outcome_and_the_stage_iii_reward(env):
    from grasptune_sdk.learn.reward import step_reward

    obs, info = env.reset(seed=3)
    assert set(obs) == {"depth", "tactile_left", "tactile_right", "state", "history"} and obs in env.observation_space
    assert info["privileged_cue"].shape == (8,)
    total, n, done = 0.0, 0, False
    while not done:
        obs, r, terminated, truncated, info = env.step(np.zeros(4, np.float32))
        total, n, done = total + r, n + 1, terminated or truncated
        assert obs in env.observation_space
    out = info["outcome"]
    core = env.unwrapped._core
    assert out["refinement_steps"] == n == core.outcome.refinement_steps
    assert truncated == (out["trigger"] == "limit") and terminated != truncated
    # the last step pays the terminal terms exactly as Stage III computes them
    assert info["reward_terms"]["hold"] == float(out["stable_hold"])
    assert r == pytest.approx(info["reward_terms"]["total"])
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(4, np.float32))


def test_async_vector_env_with_two_workers_steps():
    from gymnasium.vector import AsyncVectorEnv

    fns = [lambda: gym.make("grasptune_sdk.envs:GraspTune/Refine-v0", **KW) for _ in range(2)]
    venv = AsyncVectorEnv(fns, context="spawn")
    try:
        obs, infos = venv.reset(seed=[1, 2])
        assert obs["depth"].shape == (2, 64, 64) and obs["state"].shape == (2, STATE_DIM)
        assert infos["scene_seed"][0] != infos["scene_seed"][1]  # two workers, two different scenes
        assert not np.array_equal(obs["depth"][0], obs["depth"][1])
        for _ in range(5):
            obs, rew, term, trunc, infos = venv.step(np.zeros((2, 4), np.float32))
        assert rew.shape == (2,) and np.all(np.isfinite(rew))
    finally:
        venv.close()


def test_options_are_validated_before_any_world_is_built():
    with pytest.raises(InvalidInputError, match="world"):
        RefineEnvOptions(world="martian")
    with pytest.raises(InvalidInputError, match="tactile_shape"):
        RefineEnvOptions(tactile_shape=(64, 64))
    with pytest.raises(InvalidInputError, match="classes"):
        gym.make("GraspTune/Refine-v0", classes=("unobtainium",))
    with pytest.raises(InvalidInputError, match="occlusion"):
        RefineEnvOptions(occlusion=0.9)
