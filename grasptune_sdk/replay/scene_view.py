"""An offscreen RGB view of the simulated scene for videos and ``render()``: a free camera on the object.

Rendering reads the MuJoCo state only (``mjv_updateScene``); it never steps or alters the physics.
"""

from __future__ import annotations

import mujoco
import numpy as np

SCENE_GROUPS = (0, 1, 3)  # scene, hand, occluder; the taxel plates (group 2) coincide with the pads


class SceneView:
    """``render()`` -> (height, width, 3) uint8 of ``world`` seen from a camera orbiting the object's rest pose.

    ``distance_m`` from the look-at point, ``azimuth_deg`` / ``elevation_deg`` as in MuJoCo's free camera.
    """

    def __init__(self, world, width: int = 480, height: int = 360, distance_m: float = 0.5,
                 azimuth_deg: float = 135.0, elevation_deg: float = -22.0) -> None:
        self.world = world
        self.width, self.height = int(width), int(height)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = distance_m, azimuth_deg, elevation_deg
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = 0
        for g in SCENE_GROUPS:
            self.option.geomgroup[g] = 1

    def render(self) -> np.ndarray:
        w = self.world
        rest = w.scene.object_pose_base[:3, 3]
        self.camera.lookat[:] = (rest[0], rest[1], rest[2] + 0.07)  # a little above: the lift stays in view
        renderer = w.renderer(self.width, self.height)
        renderer.disable_depth_rendering()
        renderer.disable_segmentation_rendering()
        renderer.update_scene(w.data, camera=self.camera, scene_option=self.option)
        return renderer.render().copy()
