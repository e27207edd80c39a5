"""The ``sim-indentation`` tactile backend: MuJoCo's native ``<tactile>`` sensor on each pad.

The sensor is disabled during physics substeps (``mjDSBL_SENSOR``) and run by one ``mj_forward`` per
:meth:`SimTactile.read`, which is what makes 200x350 taxels affordable (~4 ms for both pads, against ~3 ms per
physics step if it ran every step; shared/specs/simulation.md section 1).

Orientation. MuJoCo re-frames the plate mesh at compile time, so the order of the sensor's outputs is not the
order the plate was described in. :class:`TaxelLayout` therefore reads the compiled taxel positions, expresses
them in the TCP frame and builds the index map to the documented convention (:mod:`grasptune_sdk.types`):
rows along TCP +x, columns along TCP +z (palm to fingertip), the same axes for both fingers.

Imperfections. In a world with a :class:`~.world_config.TactileImperfection` each episode draws a gain and an
offset per pad, a fixed pattern and dead taxels (:class:`~.sensor_models.TactileCorruption`), each read adds
fresh noise, and ``latency_ticks`` delays what a read returns (the real loop acts on the latest complete
frame). The ideal world's maps are the exact indentation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np

from ..contact import AREA_THRESHOLD_M
from ..errors import InvalidInputError
from ..types import TactileFrame
from .sensor_models import TactileCorruption

if TYPE_CHECKING:  # pragma: no cover
    from .world import SimWorld

GRID_SHAPES: tuple[tuple[int, int], ...] = ((200, 350), (100, 175))
NOISE_STREAM = 0x7AC7


def _quat_mat(q: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
    return out.reshape(3, 3)


@dataclass(frozen=True)
class TaxelLayout:
    """Where each native taxel lands in the documented ``[row, col]`` grid of one finger.

    ``source`` (rows*cols,) are absolute ``sensordata`` indices in row-major output order;
    ``x_m``/``z_m`` are the row and column centres in the TCP frame; ``face_y_m`` the taxels' y in the
    finger body frame (0 = on the pad face).
    """

    shape: tuple[int, int]
    source: np.ndarray
    x_m: np.ndarray
    z_m: np.ndarray
    face_y_m: float

    @classmethod
    def of(cls, m: mujoco.MjModel, sensor_id: int, geom_id: int, shape: tuple[int, int]) -> "TaxelLayout":
        mesh_id = int(m.geom_dataid[geom_id])
        n = int(m.mesh_vertnum[mesh_id])
        rows, cols = shape
        if n != rows * cols:
            raise RuntimeError(f"plate mesh has {n} vertices, expected {rows}x{cols}")
        adr = int(m.mesh_vertadr[mesh_id])
        verts = np.asarray(m.mesh_vert[adr:adr + n], dtype=np.float64)
        # taxel positions in the finger body frame, whose x and z axes are the TCP's
        p = verts @ _quat_mat(m.geom_quat[geom_id]).T + m.geom_pos[geom_id]
        x_centres, z_centres = np.unique(np.round(p[:, 0], 7)), np.unique(np.round(p[:, 2], 7))
        if len(x_centres) != rows or len(z_centres) != cols:
            raise RuntimeError("plate taxels do not form the expected grid along TCP x and z")
        r = np.searchsorted(x_centres, np.round(p[:, 0], 7))
        c = np.searchsorted(z_centres, np.round(p[:, 2], 7))
        source = np.empty(n, dtype=np.int64)
        source[r * cols + c] = np.arange(n) + int(m.sensor_adr[sensor_id])
        return cls(shape, source, x_centres, z_centres, float(np.median(p[:, 1])))

    def extract(self, sensordata: np.ndarray) -> np.ndarray:
        """(rows, cols) float32 indentation in metres from the first (depth) block of the sensor output."""
        return sensordata[self.source].astype(np.float32).reshape(self.shape)


class SimTactile:
    """Both pads' native indentation maps (metres, float32), in the convention of :mod:`grasptune_sdk.types`."""

    name: ClassVar[str] = "sim-indentation"
    requires: ClassVar[tuple[str, ...]] = ("mujoco",)
    resources: ClassVar[tuple[str, ...]] = ("world",)
    area_threshold_m: ClassVar[float] = AREA_THRESHOLD_M  # the paper's 0.1 mm contact criterion

    def __init__(self, world: "SimWorld") -> None:
        self._world = world
        self._seq = 0
        self._corruption: TactileCorruption | None = None
        self._rng = np.random.default_rng(0)
        self._queue: list[TactileFrame] = []
        world.attach_sensor(self)  # the world's reset starts this backend's episodes
        if world._scene is not None:  # built mid-episode: draw this episode's imperfections now
            self.begin_episode(world._scene.seed)

    @property
    def grid_shape(self) -> tuple[int, int]:
        return self._world.tactile_shape

    def begin_episode(self, seed: int) -> None:
        """Draw this episode's sensor imperfections (called by the world's ``reset``)."""
        model = self._world.config.tactile
        self._queue = []
        if model is None:
            self._corruption = None
            return
        self._rng = np.random.default_rng([int(seed), NOISE_STREAM])
        self._corruption = TactileCorruption.draw(model, self.grid_shape, self._rng)

    def _exact_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """The true indentation of both pads now (the state does not advance).

        The native sensor evaluates every taxel against every geom touching *any* geom of the finger's weld
        body. A geom that touches only the finger link behind the pad cannot penetrate a taxel (the taxels lie
        on the pad's face, so a penetrating geom overlaps the pad and collides with it), and a geom's taxels
        of zero depth are skipped by the sensor: so the sensor runs with the finger links' collisions
        switched off, and its depth output is bit-identical to the full sensor's at a fraction of the cost.
        With no pad contact at all the maps are exactly zero and the taxel loop is skipped. A second
        ``mj_forward`` without sensors then restores every derived quantity (contacts, forces) of the full
        model, so nothing else can tell that the read happened differently. That second forward costs more
        than it saves while the links touch nothing, so the filtered read runs only when the last physics step
        left a finger link in contact (a choice of path, not of result: both give the same bits).
        """
        w = self._world
        m, d, ids = w.model, w.data, w.ids
        links = ids.finger_link_geoms
        if not (d.ncon > 0 and np.isin(d.contact.geom[: d.ncon], links).any()):
            return self.full_sensor_maps()
        contype, conaffinity = m.geom_contype[links].copy(), m.geom_conaffinity[links].copy()
        m.geom_contype[links] = 0
        m.geom_conaffinity[links] = 0
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        try:
            mujoco.mj_forward(m, d)
            touching = d.ncon > 0 and bool(np.isin(d.contact.geom[: d.ncon], ids.pad_geoms).any())
        finally:
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
            m.geom_contype[links] = contype
            m.geom_conaffinity[links] = conaffinity
        if touching:
            left, right = w.taxel_layouts
            maps = left.extract(d.sensordata), right.extract(d.sensordata)
        else:
            maps = np.zeros(self.grid_shape, np.float32), np.zeros(self.grid_shape, np.float32)
        mujoco.mj_forward(m, d)  # sensors off: the full model's contacts and forces for anyone reading them
        return maps

    def full_sensor_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """The reference the pad-only read must equal bit for bit: the native sensor with every collision on
        (one plain ``mj_forward``, the read before issue 14). Slower; for tests and benchmarks."""
        w = self._world
        m, d = w.model, w.data
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        try:
            mujoco.mj_forward(m, d)
        finally:
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        left, right = w.taxel_layouts
        return left.extract(d.sensordata), right.extract(d.sensordata)

    def peek(self) -> TactileFrame:
        """The exact maps now, for observers (replays): no noise, no latency, and the episode's sensor noise
        stream untouched, so watching an episode never changes it. Sim truth: never for a policy."""
        left, right = self._exact_maps()
        return TactileFrame(left, right, float(self._world.data.time), self._seq)

    def read(self) -> TactileFrame:
        """What the sensor reports for the current state (``mj_forward``; the state does not advance)."""
        d = self._world.data
        self._seq += 1
        maps = self._exact_maps()
        c = self._corruption
        if c is None:
            return TactileFrame(maps[0], maps[1], float(d.time), self._seq)
        frame = TactileFrame(c.apply(0, maps[0], self._rng), c.apply(1, maps[1], self._rng), float(d.time), self._seq)
        self._queue.append(frame)
        if len(self._queue) > c.model.latency_ticks + 1:
            self._queue.pop(0)
        return self._queue[0]  # the frame latency_ticks reads ago (the oldest kept)

    def close(self) -> None:
        """Nothing to release: the world owns the model."""

    def __enter__(self) -> "SimTactile":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def check_grid_shape(shape: tuple[int, int]) -> tuple[int, int]:
    """Validate a tactile grid shape; only the two resolutions the pads are built for are accepted."""
    try:
        shape = (int(shape[0]), int(shape[1]))
    except (TypeError, ValueError, IndexError):
        raise InvalidInputError("tactile_shape", shape, " or ".join(map(str, GRID_SHAPES))) from None
    if shape not in GRID_SHAPES:
        raise InvalidInputError("tactile_shape", shape, " or ".join(map(str, GRID_SHAPES)))
    return shape
