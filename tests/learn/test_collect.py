"""Demonstration collection on a mix of proposal sources, in the real MuJoCo world."""

import json

import numpy as np
import pytest

from grasptune_sdk.collect import CollectConfig, ProposalSource, collect
from grasptune_sdk import hookimpl
from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.plugins import build_registry, get_plugin_manager


def test_sources_alternate_and_are_logged(tmp_path):
    # the ideal world: the antipodal sampler's grasp on this scene is admitted there (the alternation is tested)
    cfg = CollectConfig(classes=("golf_ball",), per_class=2, tactile_shape=(100, 175),
                        generators=("oracle", "antipodal"), world="ideal")
    (report,) = collect(cfg, tmp_path / "demos")
    assert report.kept == 2
    attempts = [json.loads(l) for l in (tmp_path / "demos" / "attempts" / "golf_ball.jsonl").read_text().splitlines()]
    assert [a["source"] for a in attempts[:2]] == ["oracle", "antipodal"]
    manifest = json.loads((tmp_path / "demos" / "manifest.json").read_text())
    assert manifest["collection"]["generators"] == ["oracle", "antipodal"]
    assert all(a["seed"] >= 2**31 for a in attempts)  # training scenes, never evaluation scenes


class _Nothing:
    """A registered generator that never admits anything."""

    name = "none"

    def propose_sim(self, world, scene, rng):
        return []

    def from_file(self, path, camera_pose=None):
        return []


class _NothingPlugin:
    @hookimpl
    def grasptune_register(self, registry):
        registry.add("proposal", _Nothing)


def test_a_generator_that_admits_nothing_falls_back_to_the_oracle():
    from grasptune_sdk.sim import SimWorld

    registry = build_registry(get_plugin_manager(extra_plugins=[_NothingPlugin()]))
    source = ProposalSource(("lemon",), registry=registry)
    with SimWorld(tactile_shape=(100, 175)) as world:
        proposal, label = source.propose(world, "none", "lemon", 2**31 + 5, 10.0, 5.0)
    assert label == "oracle-fallback" and np.isfinite(proposal.pose).all()


def test_no_generators_is_an_error():
    with pytest.raises(InvalidInputError, match="generators"):
        CollectConfig(classes=("lemon",), generators=())


def test_a_class_no_proposal_fits_is_given_up_early(tmp_path):
    """The softball (97 mm) in the realistic world's 85 mm gripper: the oracle has no grasp; collection logs
    each attempt and stops the class after MAX_NO_GRASP instead of running all 400 attempts."""
    from grasptune_sdk.collect import MAX_NO_GRASP, NO_GRASP_SHARE

    cfg = CollectConfig(classes=("softball",), per_class=20, tactile_shape=(100, 175), generators=("oracle",))
    (report,) = collect(cfg, tmp_path / "demos")
    attempts = [json.loads(l) for l in (tmp_path / "demos" / "attempts" / "softball.jsonl").read_text().splitlines()]
    no_grasp = sum(a["source"] == "no-grasp" for a in attempts)
    # a few noisy views put the visible centre off the equator, where a chord fits: those attempts run
    assert report.kept < 20 and report.attempts == len(attempts) < 2 * MAX_NO_GRASP
    assert no_grasp >= MAX_NO_GRASP and no_grasp >= NO_GRASP_SHARE * len(attempts)
