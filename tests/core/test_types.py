"""GraspProposal validation: typed errors naming the field and the accepted range."""

import math

import numpy as np
import pytest

from grasptune_sdk import GraspProposal, InvalidInputError, ProposalError
from grasptune_sdk.geometry import make_pose, rot_z


def good_pose():
    return make_pose(rot_z(0.3), [0.1, 0.2, 0.3])


def test_valid_proposal_is_frozen_float64():
    p = GraspProposal(good_pose(), 0.05, 0.9, "test")
    assert p.pose.dtype == np.float64 and not p.pose.flags.writeable
    assert p.to_json()["width_m"] == 0.05


@pytest.mark.parametrize("pose, field, fragment", [
    (np.eye(3), "pose", "shape (4, 4)"),
    (np.full((4, 4), np.nan), "pose", "finite"),
    (make_pose(np.diag([1.0, 1.0, 1.001]), [0, 0, 0]), "pose", "orthonormal"),
    (make_pose(np.diag([1.0, 1.0, -1.0]), [0, 0, 0]), "pose", "+1"),
    ("abc", "pose", "(4, 4)"),
])
def test_bad_pose(pose, field, fragment):
    with pytest.raises(ProposalError) as e:
        GraspProposal(pose, 0.05)
    assert e.value.field == field and fragment in str(e.value)
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("width", [0.0, -0.01, 0.2, math.nan, math.inf])
def test_bad_width_names_range(width):
    with pytest.raises(InvalidInputError) as e:
        GraspProposal(good_pose(), width)
    assert e.value.field == "width_m" and "(0, 0.116]" in str(e.value)


def test_custom_max_opening():
    GraspProposal(good_pose(), 0.14, max_opening_m=0.15)
    with pytest.raises(ProposalError):
        GraspProposal(good_pose(), 0.14)


def test_rotation_tolerance_is_1e6():
    R = rot_z(0.1)
    R[0, 0] += 5e-7
    GraspProposal(make_pose(R, [0, 0, 0]), 0.05)
    R[0, 0] += 5e-6
    with pytest.raises(ProposalError):
        GraspProposal(make_pose(R, [0, 0, 0]), 0.05)
