"""What a plugin author's own tests look like: GraspTune's shipped conformance checkers on each component."""

import numpy as np

from grasptune_example_plugin.plugin import CentringPolicy, JitteredOracle
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.testing import check_policy, check_proposal_adapter, sample_observation


def test_policy_conforms():
    check_policy(CentringPolicy())


def test_policy_centres_toward_the_untouched_finger():
    assert np.allclose(CentringPolicy().act(sample_observation(300, 0)).action, [0, -0.3, 0, 0])


def test_proposal_source_conforms_in_simulation():
    with SimWorld(tactile_shape=(100, 175), world="ideal") as world:
        world.reset(EpisodeSpec("lemon", seed=1))
        check_proposal_adapter(JitteredOracle(), world)
