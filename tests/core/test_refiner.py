"""The Refiner on the real MuJoCo world: phases, stepwise API, hooks, and clean aborts on faults."""

import numpy as np
import pytest

from grasptune_sdk import GraspProposal, InvalidInputError, Phase, Refiner
from grasptune_sdk.controllers import RawController, ScriptedController
from grasptune_sdk.errors import HardwareError
from grasptune_sdk.execution import ExecutionTiming
from grasptune_sdk.geometry import make_pose, rot_x
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.types import TactileFrame
from grasptune_sdk.observation import STATE_DIM


@pytest.fixture(scope="module")
def world():
    with SimWorld(tactile_shape=(100, 175), world="ideal") as w:
        yield w


def _proposal(world, noise_mm=0.0, seed=0):
    world.reset(EpisodeSpec(category="apple", seed=seed))
    return world.oracle_proposal(noise_mm, 0.0, rng=np.random.default_rng(seed))


def test_scripted_execute_holds_and_traces(world):
    p = _proposal(world, 6.0)
    out = Refiner(world.arm, world.tactile, ScriptedController(), world.camera, judge=world.judge_hold).execute(p)
    assert out.stable_hold and out.phase is Phase.DONE, out.reason
    assert out.refinement_steps == len(out.trace) > 0
    assert out.final_close_trigger in ("strict", "soft", "limit")
    assert all(r.cue is not None and r.cue.shape == (8,) for r in out.trace)
    assert all(np.all(np.abs(r.sent_delta[:2]) <= 0.0015 + 1e-12) for r in out.trace)


def test_raw_has_no_refinement_steps(world):
    p = _proposal(world)
    out = Refiner(world.arm, world.tactile, RawController(), world.camera, judge=world.judge_hold).execute(p)
    assert out.stable_hold and out.refinement_steps == 0 and out.final_close_trigger == "raw"


def test_stepwise_equals_execute(world):
    outcomes = []
    for stepwise in (False, True):
        p = _proposal(world, 5.0, seed=3)
        r = Refiner(world.arm, world.tactile, ScriptedController(), world.camera, judge=world.judge_hold)
        if stepwise:
            obs = r.begin(p)
            while not r.done:
                assert obs is not None and obs.state.shape == (STATE_DIM,)
                obs = r.step().obs
            outcomes.append(r.finish())
        else:
            outcomes.append(r.execute(p))
    a, b = outcomes
    assert a.stable_hold == b.stable_hold and a.refinement_steps == b.refinement_steps
    np.testing.assert_allclose(a.final_residual, b.final_residual)


def test_observer_plugins_see_every_step(world):
    from grasptune_sdk import hookimpl
    from grasptune_sdk.observers import Observers
    from grasptune_sdk.plugins import get_plugin_manager

    seen = {"start": 0, "step": 0, "end": 0}

    class Hooks:
        @hookimpl
        def grasptune_episode_start(self, proposal, run):
            seen["start"] += 1

        @hookimpl
        def grasptune_step(self, record):
            seen["step"] += 1

        @hookimpl
        def grasptune_episode_end(self, outcome):
            seen["end"] += 1

    observers = Observers(get_plugin_manager(extra_plugins=[Hooks()]))
    out = Refiner(world.arm, world.tactile, ScriptedController(), world.camera, judge=world.judge_hold,
                  observers=observers).execute(_proposal(world, 4.0))
    assert seen == {"start": 1, "step": out.refinement_steps, "end": 1}


class NanPolicy(ScriptedController):
    name = "nan"

    def act(self, obs):
        out = super().act(obs)
        if obs.step >= 3:
            out.action = np.array([np.nan, 0, 0, 0])
        return out


def test_non_finite_policy_output_aborts_and_stops(world):
    out = Refiner(world.arm, world.tactile, NanPolicy(), world.camera, judge=world.judge_hold).execute(_proposal(world, 8.0))
    assert not out.stable_hold and "not finite" in out.reason and out.phase is Phase.REFINE


class NanTactile:
    """Wraps the sim sensor and corrupts frames after a few reads (a stale/NaN sensor)."""

    name = "nan-tactile"

    def __init__(self, inner, after=2):
        self.inner, self.after, self.n = inner, after, 0
        self.grid_shape = inner.grid_shape
        self.area_threshold_m = inner.area_threshold_m

    def read(self):
        f = self.inner.read()
        self.n += 1
        if self.n > self.after:
            return TactileFrame(np.full_like(f.left_m, np.nan), f.right_m, f.timestamp_s)
        return f


def test_nan_tactile_aborts_with_reason(world):
    r = Refiner(world.arm, NanTactile(world.tactile), ScriptedController(), world.camera, judge=world.judge_hold)
    out = r.execute(_proposal(world, 8.0))
    assert not out.stable_hold and "tactile frame is not finite" in out.reason


class FailingTactile(NanTactile):
    def read(self):
        raise HardwareError("xense: no frame for 0.5 s (stale)")


def test_hardware_error_aborts_with_reason(world):
    out = Refiner(world.arm, FailingTactile(world.tactile), ScriptedController(), world.camera,
                  judge=world.judge_hold).execute(_proposal(world))
    # the first tactile read is the tare at the pre-grasp pose: a dead sensor stops the grasp before the approach
    assert not out.stable_hold and "stale" in out.reason and out.phase is Phase.APPROACH


def test_bad_proposal_and_force_rejected_before_motion(world):
    world.reset(EpisodeSpec(category="apple", seed=0))
    with pytest.raises(InvalidInputError):
        Refiner(world.arm, world.tactile, RawController(), grip_force_n=-1)
    with pytest.raises(InvalidInputError):
        Refiner(world.arm, world.tactile, RawController()).execute("not a proposal")
    wide = GraspProposal(make_pose(rot_x(np.pi), [0, 0, 0.05]), 0.14, max_opening_m=0.2)
    before = world.arm.state().tcp_pose_base.copy()
    with pytest.raises(InvalidInputError, match="width_m"):
        Refiner(world.arm, world.tactile, RawController()).execute(wide)
    np.testing.assert_allclose(world.arm.state().tcp_pose_base, before)


def test_refinement_starts_from_a_finger_the_approach_wedged_open():
    # A 25 mm / 15 deg oracle error that, with a pre-grasp opening of width + 10 mm, lands the left finger on
    # a tennis ball's side during the approach: the ball holds that finger ~22 mm wider than commanded. The schedule must start from where the fingers
    # are, or relieving the contact snaps the finger shut and flings the ball.
    with SimWorld(tactile_shape=(100, 175), world="ideal") as w:
        w.reset(EpisodeSpec(category="tennis_ball", seed=1794249359))
        c, s = 0.25881904510252074, 0.9659258262890683
        pose = np.array([[c, s, 0.0, 0.0009482222269404927], [s, -c, 0.0, 0.01774584439789111],
                         [0.0, 0.0, -1.0, 0.033132818160494557], [0.0, 0.0, 0.0, 1.0]])
        p = GraspProposal(pose, 0.06699657351511648)
        r = Refiner(w.arm, w.tactile, ScriptedController(), w.camera, judge=w.judge_hold,
                    timing=ExecutionTiming(opening_margin_m=0.010))
        obs = r.begin(p)
        assert obs is not None and obs.features.left.area_px > 0  # the finger touches the ball at once
        assert obs.opening_m > p.width_m + 0.010 + 0.005  # held open beyond the pre-grasp command
        assert r.opening_command_m == pytest.approx(obs.opening_m, abs=1e-3)
        while not r.done:
            r.step()
        r.finish()


def test_a_backend_missing_a_declared_attribute_is_refused_by_name(world):
    class OldTactile:
        name = "old"
        grid_shape = (100, 175)

        def read(self):
            return world.tactile.read()

    with pytest.raises(InvalidInputError, match="area_threshold_m"):
        Refiner(world.arm, OldTactile(), RawController())
