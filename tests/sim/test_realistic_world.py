"""The realistic world: per-trial draws from the seed, one noisy camera, a coupled speed-limited gripper,
a noisy tactile sensor the Refiner tares, and a screen that only knows what the camera saw."""

import numpy as np
import pytest

from grasptune_sdk.contact import features
from grasptune_sdk.controllers import ScriptedController
from grasptune_sdk.refiner import Refiner
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.world_config import REALISTIC


@pytest.fixture(scope="module")
def real():
    with SimWorld(tactile_shape=(100, 175), world="realistic") as w:
        yield w


@pytest.fixture(scope="module")
def ideal(small_world):
    return small_world  # conftest: the ideal world at 100 x 175


def test_draws_follow_the_seed_and_stay_in_their_ranges(real):
    a = real.reset(EpisodeSpec("mustard_bottle", seed=11)).physics
    b = real.reset(EpisodeSpec("mustard_bottle", seed=12)).physics
    again = real.reset(EpisodeSpec("mustard_bottle", seed=11)).physics
    assert a == again and a != b
    for d in (a, b):
        assert REALISTIC.pad_friction_range[0] <= d.pad_friction <= REALISTIC.pad_friction_range[1]
        assert REALISTIC.table_friction_range[0] <= d.table_friction <= REALISTIC.table_friction_range[1]
        lo, hi = REALISTIC.torsion_patch_range_m
        assert d.pad_friction * lo / 3 <= d.torsion_m <= d.pad_friction * hi / 3
        assert 20.0 <= d.grip_force_n <= 30.0
        assert any(abs(c) > 0 for c in d.com_offset_m)
    m, ids = real.model, real.ids
    assert m.geom_friction[ids.pad_geoms[0], 0] == pytest.approx(again.pad_friction)
    assert m.geom_friction[ids.table_geom, 0] == pytest.approx(again.table_friction)
    assert m.actuator_forcerange[ids.act_fingers[0], 1] == pytest.approx(again.grip_force_n)


def test_every_controller_of_a_trial_starts_from_the_same_settled_state(real):
    spec = EpisodeSpec("apple", seed=5)
    real.reset(spec)
    first = (real.data.qpos.copy(), real.data.qvel.copy())
    real.reset(EpisodeSpec("lemon", seed=5))
    real.reset(spec)
    assert np.array_equal(real.data.qpos, first[0]) and np.array_equal(real.data.qvel, first[1])
    with SimWorld(tactile_shape=(100, 175), world="realistic") as fresh:  # settled from scratch, no cache
        fresh.reset(spec)
        assert np.array_equal(fresh.data.qpos, first[0])


def test_centre_of_mass_offset_moves_the_inertial_frame_and_the_object_settles(real):
    scene = real.reset(EpisodeSpec("golf_ball", seed=2))
    ids = real.ids
    offset = np.array(scene.physics.com_offset_m)
    assert np.allclose(real.model.body_ipos[ids.object_body] - offset, 0.0, atol=1e-3)  # nominal ipos ~0
    v = real.data.qvel[ids.object_dof:ids.object_dof + 6]
    assert np.linalg.norm(v[:3]) < 0.005


def test_one_noisy_view_by_default_deterministic_per_seed(real, ideal):
    real.reset(EpisodeSpec("apple", seed=3))
    views = real.proposal_views()
    assert views.depth_m.shape[0] == 1
    again = real.proposal_views(width=640)
    assert again is views  # cached for the episode
    ideal.reset(EpisodeSpec("apple", seed=3))
    clean = ideal.proposal_views(n_views=1)
    valid = (clean.depth_m[0] > 0) & (views.depth_m[0] > 0)
    diff = np.abs(views.depth_m[0][valid] - clean.depth_m[0][valid])
    assert diff.mean() > 1e-4  # the noise is there
    real.reset(EpisodeSpec("apple", seed=3))
    assert np.array_equal(real.proposal_views().depth_m, views.depth_m)  # and repeats with the seed
    assert ideal.proposal_views().depth_m.shape[0] == 6  # the ideal world keeps six fused views


def test_gripper_is_coupled_and_closes_at_most_150_mm_per_s(real):
    real.reset(EpisodeSpec("apple", seed=1))
    arm = real.arm
    assert arm.gripper_spec.max_opening_m == pytest.approx(0.085)
    widths = [arm.finger_width_m()]
    arm.command_fingers(0.0, 25.0)
    for _ in range(20):
        arm.sync()
        widths.append(arm.finger_width_m())
        ql, qr = (real.data.qpos[a] for a in real.ids.finger_qpos)
        assert ql == pytest.approx(qr, abs=2e-4)
    rates = -np.diff(widths) / arm.control_period_s
    assert rates.max() <= 0.150 * 1.15
    assert widths[-1] < widths[0] - 0.02  # it does close


def test_tactile_reads_noise_with_nothing_touching_and_the_refiner_tares_it(real):
    real.reset(EpisodeSpec("apple", seed=4))
    frame = real.tactile.read()
    assert features(frame.left_m, frame.right_m).total_px > 100  # the fixed 0.1 mm test would see contact
    proposal = real.oracle_proposal()
    refiner = Refiner(real.arm, real.tactile, ScriptedController(), real.camera, judge=real.judge_hold,
                      grip_force_n=real.scene.grip_force_n)
    obs = refiner.begin(proposal)
    assert refiner.tare.threshold_m > 1.5e-4
    assert obs is not None and obs.features.total_px == 0  # approached but not yet touching
    while not refiner.done:
        refiner.step()
    out = refiner.finish()
    assert out.final_close_trigger in ("strict", "soft", "limit") and out.refinement_steps > 1


def test_screen_judges_by_the_camera_and_the_truth_is_kept_apart(real):
    real.reset(EpisodeSpec("cracker_box", seed=0))
    p = real.oracle_proposal(error=None)
    from grasptune_sdk.geometry import translation
    from grasptune_sdk.types import GraspProposal

    lifted = GraspProposal(p.pose @ translation(0.0, 0.0, -0.15), p.width_m, max_opening_m=p.max_opening_m)
    assert real.screen(lifted).admitted  # 15 cm above the box in free space: the cloud screen does not refuse all
    assert real.observed_obstacles() is real.observed_obstacles()  # the cloud is built once per episode

    sunk = GraspProposal(p.pose @ translation(0.0, 0.03, 0.0), p.width_m, max_opening_m=p.max_opening_m)
    verdict = real.screen(sunk)  # a finger inside the seen face of the box
    assert not verdict.admitted and "collision" in verdict.reason
    assert not real.screen_truth(sunk).admitted


def test_oracle_error_is_seeded_and_centred_oracle_has_none(real):
    from grasptune_sdk.world_config import CENTRED_ORACLE

    real.reset(EpisodeSpec("apple", seed=7))
    a = real.oracle_proposal()
    real.reset(EpisodeSpec("apple", seed=7))
    assert np.array_equal(real.oracle_proposal().pose, a.pose)
    centred = real.oracle_proposal(error=CENTRED_ORACLE)
    com = real.data.xipos[real.ids.object_body]
    assert np.linalg.norm(centred.pose[:2, 3] - com[:2]) < 0.03
    assert not np.array_equal(centred.pose, a.pose)


def test_realistic_shapes_replace_the_primitives_that_hide_failures(real, ideal):
    from grasptune_sdk.sim.shapes import object_mesh

    for name, kinds in (("mustard_bottle", {"box", "mesh", "cylinder"}), ("strawberry", {"mesh"})):
        model = real._catalogue[name]
        assert {p.kind for p in model.parts} == kinds
        assert model.mass_kg == ideal._catalogue[name].mass_kg  # the YCB mass either way
    ext = lambda m: object_mesh(m).extents  # noqa: E731
    assert ext(real._catalogue["strawberry"]) == pytest.approx([0.055, 0.044, 0.044], abs=1e-3)
    assert ext(real._catalogue["mustard_bottle"]) == pytest.approx(ext(ideal._catalogue["mustard_bottle"]), abs=1e-3)
    assert {p.kind for p in ideal._catalogue["strawberry"].parts} == {"ellipsoid"}
    real.reset(EpisodeSpec("strawberry", seed=1))  # a mesh object settles and reads tactile like the rest
    assert real.data.qvel[real.ids.object_dof:real.ids.object_dof + 3] @ np.ones(3) == pytest.approx(0.0, abs=1e-3)
