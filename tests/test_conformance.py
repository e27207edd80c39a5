"""The shipped conformance checkers pass every built-in component they apply to, and catch broken ones."""

from __future__ import annotations

import numpy as np
import pytest

from grasptune_sdk.plugins import build_registry
from grasptune_sdk.protocols import PolicyOutput
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.testing import (ConformanceError, check_arm_backend, check_policy, check_proposal_adapter,
                                   check_tactile_backend, sample_observation)

REGISTRY = build_registry()
SIM_PROPOSALS = [c.name for c in REGISTRY.components() if c.kind == "proposal" and c.available
                 and callable(getattr(c.cls, "propose_sim", None)) and c.name in ("oracle", "antipodal", "vgn")]


@pytest.fixture(scope="module")
def world():
    with SimWorld(tactile_shape=(100, 175), world="ideal") as w:
        w.reset(EpisodeSpec("lemon", seed=2))
        yield w


@pytest.mark.parametrize("name", ["raw", "scripted", "grasptune"])
def test_builtin_policies_conform(name):
    check_policy(REGISTRY.make("policy", name))


@pytest.mark.parametrize("name", ["sim-indentation", "sim-noisy"])
def test_builtin_sim_tactile_backends_conform(name, world):
    check_tactile_backend(REGISTRY.make("tactile", name, world=world))


def test_builtin_sim_arm_conforms(world):
    check_arm_backend(REGISTRY.make("arm", "mujoco", world=world))


@pytest.mark.parametrize("name", SIM_PROPOSALS)
def test_builtin_sim_generators_conform(name, world):
    world.reset(EpisodeSpec("lemon", seed=2))
    check_proposal_adapter(REGISTRY.make("proposal", name), world)


@pytest.mark.parametrize("name", ["graspnet", "anygrasp", "contact-graspnet"])
def test_file_only_adapters_conform_without_a_world(name):
    check_proposal_adapter(REGISTRY.make("proposal", name))


class _OutOfRange:
    name = "out-of-range"
    refines = True

    def reset(self, proposal):
        pass

    def act(self, obs):
        return PolicyOutput(np.array([0.0, 2.0, 0.0, 0.0]))


class _Drifting(_OutOfRange):
    name = "drifting"

    def __init__(self):
        self.n = 0

    def act(self, obs):
        self.n += 1
        return PolicyOutput(np.array([0.0, 0.01 * self.n, 0.0, 0.0]))


class _NegativeTactile:
    name = "negative"
    grid_shape = (4, 5)
    area_threshold_m = 1e-4

    def read(self):
        from grasptune_sdk.types import TactileFrame

        return TactileFrame(np.full((4, 5), -1e-4, np.float32), np.zeros((4, 5), np.float32), 0.0)

    def close(self):
        pass


@pytest.mark.parametrize("bad, check, says", [
    (_OutOfRange(), check_policy, "in [-1, 1]"),
    (_Drifting(), check_policy, "repeat itself"),
    (_NegativeTactile(), check_tactile_backend, "left map must be finite indentation"),
])
def test_checkers_name_the_broken_rule(bad, check, says):
    with pytest.raises(ConformanceError, match=r"^%s: .*%s" % (bad.name, __import__("re").escape(says))):
        check(bad)


def test_arm_checker_catches_a_clock_that_does_not_advance(world):
    arm = REGISTRY.make("arm", "mujoco", world=world)

    class Frozen:
        name = "frozen"
        control_period_s, gripper_spec, action_scale, scripted_speed_m_s = arm.control_period_s, arm.gripper_spec, \
            arm.action_scale, None
        state = staticmethod(arm.state)
        servo_tcp = command_fingers = stop = close = staticmethod(lambda *a: None)

        def sync(self):
            pass

    with pytest.raises(ConformanceError, match="time_s must advance"):
        check_arm_backend(Frozen())


def test_sample_observation_has_the_contact_it_was_asked_for():
    obs = sample_observation(300, 0)
    assert obs.features.left.area_px > 0 and obs.features.right.area_px == 0
