"""Wrist depth, proposal views (geometry of the fused cloud) and occluders."""

import numpy as np
import pytest

from grasptune_sdk.geometry import translation
from grasptune_sdk.sim import EpisodeSpec


def test_wrist_depth_is_finite_metres(small_world):
    small_world.reset(EpisodeSpec("baseball", seed=0))
    p = small_world.oracle_proposal()
    small_world.arm.move_free(p.pose @ translation(0, 0, -0.05))
    d = small_world.camera.local_depth()
    assert d.shape == (64, 64) and d.dtype == np.float32 and np.all(np.isfinite(d))
    assert d.min() >= 0.0 and d.max() < 0.5
    # the centre pixel looks down the approach at the ball's top: palm (0.11 m above the pads) to ball top
    centre = d[30:34, 30:34].mean()
    ball_top = small_world.privileged().object_com_base[2] + 0.0366
    cam_z = p.pose[2, 3] + 0.05 + 0.0605
    assert centre == pytest.approx(cam_z - ball_top, abs=0.004)


def test_proposal_views_reconstruct_table_and_object(small_world):
    s = small_world.reset(EpisodeSpec("softball", seed=1))
    views = small_world.proposal_views(n_views=3)
    assert views.depth_m.shape == (3, 480, 640) and views.depth_m.dtype == np.float32
    assert views.K[0, 0] == 540.0 and views.T_world_camera.shape == (3, 4, 4)
    for T in views.T_world_camera:  # cameras on VGN's circle: 0.6 m from the table centre, 30 deg off vertical
        assert np.linalg.norm(T[:3, 3]) == pytest.approx(0.6)
        assert T[2, 3] == pytest.approx(0.6 * np.cos(np.pi / 6))
    centre = s.object_pose_base[:3, 3]
    for i in range(3):
        pts = views.view_points(i)
        r = np.linalg.norm(pts - centre, axis=1)
        table = pts[(r > 0.07) & (pts[:, 2] < 0.01)]
        assert np.percentile(np.abs(table[:, 2]), 99) < 5e-4
        ball = pts[(r < 0.06) & (pts[:, 2] > 0.003)]
        A = np.c_[2 * ball, np.ones(len(ball))]
        fit = np.linalg.lstsq(A, (ball**2).sum(1), rcond=None)[0]
        assert np.linalg.norm(fit[:3] - centre) < 5e-4  # sub-millimetre: intrinsics and extrinsics agree
    cloud = views.point_cloud()
    lo = views.workspace_origin
    assert np.all(cloud >= lo - 1e-9) and np.all(cloud <= lo + 0.3 + 1e-9)
    assert np.allclose(lo, (-0.15, -0.15, -0.05))


@pytest.mark.parametrize("category", ["apple", "banana", "cracker_box", "golf_ball"])
@pytest.mark.parametrize("coverage", [0.2, 0.4])
def test_occlusion_achieved_is_near_nominal(small_world, category, coverage):
    s = small_world.reset(EpisodeSpec(category, seed=9, occlusion=coverage))
    assert s.occlusion_nominal == coverage
    assert abs(s.occlusion_achieved - coverage) < 0.02
    assert s.occluder.active


def test_occluder_is_seen_by_proposal_cameras_only(small_world):
    clear = small_world.reset(EpisodeSpec("peach", seed=4, occlusion=0.0))
    wrist_clear = small_world.camera.local_depth()
    view_clear = small_world.proposal_views(n_views=1).depth_m[0]
    occluded = small_world.reset(EpisodeSpec("peach", seed=4, occlusion=0.4))
    assert np.array_equal(clear.object_pose_base, occluded.object_pose_base)
    assert np.array_equal(small_world.camera.local_depth(), wrist_clear)
    view_occ = small_world.proposal_views(n_views=1).depth_m[0]
    assert (np.abs(view_occ - view_clear) > 0.05).sum() > 500  # a floating plate in front of the peach
    assert clear.occlusion_achieved == 0.0 and not clear.occluder.active


def test_shared_renderer_draws_what_a_dedicated_renderer_of_each_size_draws():
    """All image sizes of a model share one OpenGL upload (SizedRenderer): wrist depth, proposal depth and
    segmentation are pixel for pixel those of a mujoco.Renderer built for that size alone."""
    import mujoco

    from grasptune_sdk.sim import SimWorld
    from grasptune_sdk.sim.depth import (LOCAL_DEPTH_SIZE, PROPOSAL_GROUPS, WRIST_GROUPS, render_depth,
                                         render_segmentation, scene_option)

    with SimWorld(tactile_shape=(100, 175)) as world:
        world.reset(EpisodeSpec("mustard_bottle", seed=4, occlusion=0.2))
        p = world.oracle_proposal()
        world.arm.move_free(p.pose @ translation(0, 0, -0.02))
        m, d, ids = world.model, world.data, world.ids
        cases = [(LOCAL_DEPTH_SIZE, LOCAL_DEPTH_SIZE, ids.wrist_camera, WRIST_GROUPS),
                 (640, 480, ids.proposal_camera, PROPOSAL_GROUPS), (160, 120, ids.proposal_camera, PROPOSAL_GROUPS)]
        for width, height, camera, groups in cases:
            option = scene_option(*groups)
            shared = world.renderer(width, height)
            dedicated = mujoco.Renderer(m, height=height, width=width)
            try:
                for render in (render_depth, render_segmentation):
                    a, b = render(shared, d, camera, option), render(dedicated, d, camera, option)
                    assert a.shape == (height, width) and np.array_equal(a, b), (render.__name__, width, height)
                    assert np.any(a > 0)
            finally:
                dedicated.close()
