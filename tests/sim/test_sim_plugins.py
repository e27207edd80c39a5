"""The built-in sim plugin registers its four components through the entry-point path."""

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.plugins import build_registry
from grasptune_sdk.sim import EpisodeSpec


def test_sim_components_are_registered_and_build_on_a_world(small_world):
    registry = build_registry()
    for kind, name in (("arm", "mujoco"), ("tactile", "sim-indentation"), ("camera", "sim-depth"),
                       ("proposal", "oracle")):
        assert name in registry.names(kind)
    small_world.reset(EpisodeSpec("peach", seed=0))
    arm = registry.make("arm", "mujoco", world=small_world)
    assert arm.state().finger_width_m == pytest.approx(small_world.arm.state().finger_width_m)
    tactile = registry.make("tactile", "sim-indentation", world=small_world)
    assert tactile.read().left_m.shape == (100, 175)
    camera = registry.make("camera", "sim-depth", world=small_world)
    assert camera.local_depth().shape == (64, 64)
    oracle = registry.make("proposal", "oracle", {"noise_mm": 2.0, "seed": 1}, world=small_world)
    [proposal] = oracle.from_scene()
    assert proposal.source == "oracle"
    with pytest.raises(InvalidInputError):
        oracle.from_file("grasps.npz")


def test_oracle_builds_the_way_the_eval_runner_builds_it(small_world):
    from grasptune_sdk.bench.components import generator_options
    from grasptune_sdk.bench.config import EvalConfig

    registry = build_registry()
    config = EvalConfig(classes=("lemon",), noise_mm=4.0, noise_deg=3.0)
    assert generator_options(registry, config, "oracle") == {"noise_mm": 4.0, "noise_deg": 3.0}
    cls = registry.get("proposal", "oracle")
    source = registry.make("proposal", "oracle", generator_options(registry, config, "oracle"))
    scene = small_world.reset(EpisodeSpec("lemon", seed=3))
    a = source.propose_sim(small_world, scene, np.random.default_rng(7))
    b = source.propose_sim(small_world, scene, np.random.default_rng(7))
    nominal = small_world.oracle_proposal()
    assert len(a) == 1 and np.array_equal(a[0].pose, b[0].pose)
    offset = np.linalg.norm(np.linalg.inv(nominal.pose)[:3, :3] @ (a[0].pose[:3, 3] - nominal.pose[:3, 3]))
    assert offset == pytest.approx(0.004, abs=1e-9)
    assert cls().propose_sim(small_world, scene, np.random.default_rng(0))[0].pose.shape == (4, 4)
