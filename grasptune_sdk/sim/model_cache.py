"""Compiled scenes, one per object class: built once, the last few kept, one OpenGL upload each.

Changing class costs 0.2-0.6 s (compiling the scene of table, hand, taxel plates and object, plus its OpenGL
upload), a reset within a class 2-10 ms (docs/simulation.md "Measured"), so :class:`~.world.SimWorld` keeps
the :data:`MODEL_CACHE_SIZE` most recently used classes. The per-episode
randomisation (mass, friction, centre of mass, occluder) is written into the cached model at each reset, so a
cached scene carries nothing from one episode into the next.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..world_config import WorldConfig
from .catalogue import ObjectModel
from .depth import LOCAL_DEPTH_SIZE, SizedRenderer, ensure_headless_gl
from .scene import SceneIds, build_model
from .shapes import lowest_point_m, surface_points
from .tactile import TaxelLayout

MODEL_CACHE_SIZE = 4


@dataclass
class CompiledScene:
    """One compiled model with everything derived from it: ids, taxel layouts, the object's surface samples
    (body frame, metres) and its nominal mass properties, which each episode scales from."""

    model: mujoco.MjModel
    data: mujoco.MjData
    probe: mujoco.MjData  # a second data for collision screening, so screening never touches the episode's state
    ids: SceneIds
    layouts: tuple[TaxelLayout, TaxelLayout]
    points_body: np.ndarray
    lowest_z_m: float
    nominal_mass: float
    nominal_inertia: np.ndarray
    nominal_ipos: np.ndarray
    half_extent_m: np.ndarray
    renderers: dict[tuple[int, int], SizedRenderer] = field(default_factory=dict)
    gl: mujoco.Renderer | None = None  # one OpenGL upload of the model, shared by every image size

    @classmethod
    def build(cls, obj: ObjectModel, tactile_shape: tuple[int, int], grip_force_n: float,
              config: WorldConfig) -> "CompiledScene":
        model = build_model(obj, tactile_shape, grip_force_n, config)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)  # the tactile backend runs the sensor
        ids = SceneIds.of(model)
        plates = (model.geom("plate_left").id, model.geom("plate_right").id)
        layouts = tuple(TaxelLayout.of(model, s, g, tactile_shape) for s, g in zip(ids.tactile_sensors, plates))
        points = surface_points(obj)
        return cls(model, mujoco.MjData(model), mujoco.MjData(model), ids, layouts,  # type: ignore[arg-type]
                   points, lowest_point_m(obj), float(model.body_mass[ids.object_body]),
                   model.body_inertia[ids.object_body].copy(), model.body_ipos[ids.object_body].copy(),
                   (points.max(axis=0) - points.min(axis=0)) / 2.0)

    def renderer(self, width: int, height: int) -> SizedRenderer:
        """A renderer of this model at this size (the ``mujoco.Renderer`` API), created once and reused; all
        sizes share one OpenGL upload of the model (:class:`~.depth.SizedRenderer`)."""
        key = (width, height)
        if key not in self.renderers:
            if self.gl is None:
                ensure_headless_gl()
                vis = self.model.vis.global_
                self.gl = mujoco.Renderer(self.model, height=vis.offheight, width=vis.offwidth)
            self.renderers[key] = SizedRenderer(self.gl, width, height)
        return self.renderers[key]

    def close(self) -> None:
        self.renderers.clear()
        if self.gl is not None:
            self.gl.close()
            self.gl = None


class ModelCache:
    """The ``size`` most recently used :class:`CompiledScene` of a catalogue, least recently used evicted."""

    def __init__(self, catalogue: dict[str, ObjectModel], tactile_shape: tuple[int, int], grip_force_n: float,
                 config: WorldConfig, size: int = MODEL_CACHE_SIZE) -> None:
        self._catalogue, self._tactile_shape = catalogue, tactile_shape
        self._grip_force_n, self._config, self._size = grip_force_n, config, size
        self._scenes: OrderedDict[str, CompiledScene] = OrderedDict()

    def get(self, category: str) -> CompiledScene:
        """The compiled scene of ``category``, built (with its wrist-camera renderer) on a miss."""
        if category in self._scenes:
            self._scenes.move_to_end(category)
            return self._scenes[category]
        scene = CompiledScene.build(self._catalogue[category], self._tactile_shape, self._grip_force_n, self._config)
        self._scenes[category] = scene
        scene.renderer(LOCAL_DEPTH_SIZE, LOCAL_DEPTH_SIZE)  # GL context setup (~0.1 s) belongs to loading, not ticks
        while len(self._scenes) > self._size:
            _, old = self._scenes.popitem(last=False)
            old.close()
        return scene

    def close(self) -> None:
        """Release every scene's renderers; safe to call twice."""
        for scene in self._scenes.values():
            scene.close()
        self._scenes.clear()
