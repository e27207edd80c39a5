"""The envelope is the only path to the arm: any policy output yields a bounded command or a clean abort."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from grasptune_sdk.envelope import Envelope, EnvelopeBounds
from grasptune_sdk.geometry import residual_of, rot_x, make_pose
from grasptune_sdk.types import SIM_ACTION_SCALE, ActionScale, GraspProposal

UR_SCALE = ActionScale(0.0025, 0.0025, 0.0025, math.radians(1), 0.003, math.radians(2))


class RecordingArm:
    """Records the poses the envelope sends (an arm-side view of what was commanded)."""

    def __init__(self, scale):
        self.action_scale = scale
        self.sent = []

    def servo_tcp(self, pose):
        self.sent.append(np.array(pose))


PROPOSAL = GraspProposal(make_pose(rot_x(math.pi), [0.4, 0.1, 0.05]), 0.06)
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
actions = st.one_of(
    arrays(np.float64, 4, elements=floats),
    arrays(np.float64, st.integers(0, 7), elements=floats),
    st.lists(floats, min_size=4, max_size=4),
    st.just("not an action"),
    st.none(),
)


@settings(max_examples=300, deadline=None)
@given(seq=st.lists(st.tuples(actions, st.floats(-2, 3)), min_size=1, max_size=40),
       scale=st.sampled_from([SIM_ACTION_SCALE, UR_SCALE]))
def test_any_policy_output_is_bounded_or_aborts(seq, scale):
    arm = RecordingArm(scale)
    env = Envelope(arm, PROPOSAL)
    b = EnvelopeBounds()
    prev = np.zeros(4)
    for action, fwd in seq:
        n_before = len(arm.sent)
        out = env.refine(action, fwd)
        if out.abort:
            assert len(arm.sent) == n_before, "an aborted command must send nothing"
            assert out.abort
            break
        d = out.delta
        assert np.all(np.isfinite(d))
        assert abs(d[0]) <= scale.x_m + 1e-12 and abs(d[1]) <= scale.y_m + 1e-12
        assert -1e-12 <= d[2] <= scale.z_m + 1e-12
        assert abs(d[3]) <= scale.yaw_rad + 1e-12
        if scale.max_translation_norm_m:
            assert np.linalg.norm(d[:3]) <= scale.max_translation_norm_m + 1e-12
        r = out.residual
        assert np.all(r >= b.lower() - 1e-12) and np.all(r <= b.upper() + 1e-12)
        np.testing.assert_allclose(r, prev + d, atol=1e-12)
        # what reached the arm is exactly the proposal-relative residual reported
        np.testing.assert_allclose(residual_of(PROPOSAL.pose, arm.sent[-1]), r, atol=1e-9)
        prev = r


def test_forward_motion_clipped_by_contact_and_never_backwards():
    arm = RecordingArm(SIM_ACTION_SCALE)
    env = Envelope(arm, PROPOSAL)
    out = env.refine([0, 0, 1, 0], forward_scale=0.0)
    assert out.delta[2] == 0 and "contact forward clip" in out.reasons
    out = env.refine([0, 0, -1, 0], forward_scale=1.0)
    assert out.delta[2] == 0 and "no retreat along approach" in out.reasons
    out = env.refine([0, 0, 1, 0], forward_scale=0.5)
    assert math.isclose(out.delta[2], 0.0002)


def test_envelope_saturates_and_reports():
    arm = RecordingArm(SIM_ACTION_SCALE)
    env = Envelope(arm, PROPOSAL)
    for _ in range(20):
        out = env.refine([1, -1, 1, 1])
    assert np.allclose(out.residual, [0.015, -0.015, 0.005, math.radians(5)])
    assert "proposal envelope" in out.reasons and np.allclose(out.delta, 0)


def test_ur_norm_limit():
    arm = RecordingArm(UR_SCALE)
    out = Envelope(arm, PROPOSAL).refine([1, 1, 1, 1])
    assert math.isclose(np.linalg.norm(out.delta[:3]), 0.003)  # 2.5 mm on three axes is 4.3 mm: clipped to 3
    assert "translation norm limit" in out.reasons


def test_nan_aborts_cleanly():
    arm = RecordingArm(SIM_ACTION_SCALE)
    out = Envelope(arm, PROPOSAL).refine([np.nan, 0, 0, 0])
    assert out.abort.startswith("policy output is not finite") and not arm.sent
