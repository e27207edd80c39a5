"""Pre-contact depth cues: synthetic images with known geometry, and the real wrist camera in MuJoCo."""

import numpy as np
import pytest

from grasptune_sdk.depth_cues import LocalDepthCamera, object_between_fingers
from grasptune_sdk.observation import STATE_DEPTH_SEEN, STATE_DEPTH_TARGET

CAM = LocalDepthCamera()


def _image(table_depth_m=0.12):
    return np.full((CAM.size_px, CAM.size_px), table_depth_m, dtype=np.float32)


def _pixel(x_m: float, y_m: float, depth_m: float) -> tuple[int, int]:
    """Row and column that see the TCP-frame point (x, y) at ``depth_m`` (the inverse of the module's model)."""
    centre = (CAM.size_px - 1) / 2.0
    return int(round(centre - x_m / depth_m * CAM.focal_px)), int(round(centre + y_m / depth_m * CAM.focal_px))


def test_table_alone_is_nothing_to_grasp():
    assert object_between_fingers(_image(), opening_m=0.08) is None
    assert object_between_fingers(np.zeros((64, 64)), opening_m=0.08) is None  # no returns at all


@pytest.mark.parametrize("x_m,y_m", [(0.01, 0.0), (-0.012, 0.008), (0.0, -0.015)])
def test_centroid_follows_a_block_in_the_tcp_frame(x_m, y_m):
    img, depth = _image(), 0.07  # block top 9.5 mm above the TCP plane, inside finger reach
    r, c = _pixel(x_m, y_m, depth)
    img[r - 3:r + 4, c - 3:c + 4] = depth
    t = object_between_fingers(img, opening_m=0.10)
    assert t is not None and t.pixels == 49
    assert t.x_m == pytest.approx(x_m, abs=1.5e-3) and t.y_m == pytest.approx(y_m, abs=1.5e-3)


def test_surfaces_at_or_outside_the_fingers_are_ignored():
    img, depth = _image(), 0.07
    r, c = _pixel(0.0, 0.03, depth)  # 30 mm right of the TCP: outside a 50 mm opening, inside a 100 mm one
    img[r - 3:r + 4, c - 3:c + 4] = depth
    assert object_between_fingers(img, opening_m=0.05) is None
    assert object_between_fingers(img, opening_m=0.10) is not None
    beyond_tips = _image()
    beyond_tips[28:36, 28:36] = CAM.camera_to_tcp_m + CAM.tip_beyond_tcp_m + 0.001  # below the fingertips
    assert object_between_fingers(beyond_tips, opening_m=0.10) is None


def test_real_wrist_camera_sees_the_offset_direction():
    from grasptune_sdk.refiner import Refiner
    from grasptune_sdk.controllers import ScriptedController
    from grasptune_sdk.sim import EpisodeSpec, SimWorld

    with SimWorld(tactile_shape=(100, 175), world="ideal") as world:
        checked = 0
        for seed in range(6):
            world.reset(EpisodeSpec(category="golf_ball", seed=seed))
            p = world.oracle_proposal(12.0, 0.0, rng=np.random.default_rng(seed))
            pts = world.object_points_base()
            local = (np.linalg.inv(p.pose) @ np.c_[pts, np.ones(len(pts))].T).T[:, :3]
            true_xy = local[:, :2].mean(axis=0)
            refiner = Refiner(world.arm, world.tactile, ScriptedController(), world.camera, judge=world.judge_hold)
            obs = refiner.begin(p)
            if obs is None or obs.features.left.area_px + obs.features.right.area_px > 0:
                continue  # already touching: tactile rules apply, not depth
            t = object_between_fingers(obs.depth_m, obs.opening_m)
            assert t is not None
            # the policy sees the same cue in its state vector (over the lateral bound, with a seen flag)
            lateral_m = refiner.builder.bounds.lateral_m
            np.testing.assert_allclose(obs.state[STATE_DEPTH_TARGET], np.float32([t.x_m, t.y_m]) / lateral_m,
                                       rtol=1e-6)
            assert obs.state[STATE_DEPTH_SEEN] == 1.0 and obs.depth_target == t
            for axis, seen in enumerate((t.x_m, t.y_m)):
                # the cue is the centroid of what lies between the fingers, biased toward the image centre when
                # the object fills the gap: it may under-report an offset, never point the wrong way
                assert seen * true_xy[axis] >= 0 or abs(seen) < 0.0015, (seed, axis, seen, true_xy)
                if abs(true_xy[axis]) > 0.005:
                    assert np.sign(seen) == np.sign(true_xy[axis]), (seed, axis, seen, true_xy)
                    checked += 1
        assert checked >= 3
