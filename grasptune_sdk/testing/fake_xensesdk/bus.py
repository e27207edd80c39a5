"""Simulated Xense devices: a Difference image made of sensor noise plus injected contacts, on a frame clock."""

from __future__ import annotations

import importlib.machinery
import time
import types
from dataclasses import dataclass, field

import numpy as np


@dataclass
class FakeXenseDevice:
    """One sensor. ``fps`` sets how often ``TimeStamp`` and the image change; faults are plain flags."""

    serial: str
    cam_id: int
    fps: float = 30.0
    rectify_size: tuple[int, int] = (400, 700)  # (width, height), the SDK's default 700 x 400 image
    noise_units: float = 1.5
    frozen: bool = False  # stale: the same frame and timestamp forever
    nan: bool = False  # the Difference image comes back as float with NaNs
    unavailable: bool = False  # selectSensorInfo returns None
    unplugged: bool = False  # selectSensorInfo raises
    contacts: list[tuple[float, float, float, float]] = field(default_factory=list)
    reference: np.ndarray | None = None
    phase_s: float = 0.0

    def __post_init__(self) -> None:
        self._t0 = time.monotonic() - self.phase_s
        self._rng = np.random.default_rng(abs(hash(self.serial)) % 2**32)
        self._frozen_at: int | None = None
        self._make_noise()

    def _make_noise(self) -> None:
        # a fixed pattern plus a small bank of per-frame noise, cycled: cheap frames that still differ
        shape = (self.rectify_size[1], self.rectify_size[0], 3)
        self._pattern = self._rng.uniform(0.0, 2.0, shape).astype(np.float32)
        self._noise = self._rng.normal(0.0, self.noise_units, (5, *shape)).astype(np.float32)
        self._contact_cache: tuple[tuple, np.ndarray] | None = None

    # ------------------------------------------------------------------ what tests do
    def press(self, row: float, col: float, radius_px: float, amplitude: float) -> None:
        """Add a Gaussian contact of ``amplitude`` Difference units at image ``(row, col)``."""
        self.contacts.append((row, col, radius_px, amplitude))

    def release_all(self) -> None:
        self.contacts.clear()

    def freeze(self, frozen: bool = True) -> None:
        self.frozen = frozen
        self._frozen_at = self.frame_index() if frozen else None

    # ------------------------------------------------------------------ what the Sensor reads
    def frame_index(self) -> int:
        if self.frozen and self._frozen_at is not None:
            return self._frozen_at
        return int((time.monotonic() - self._t0) * self.fps)

    def timestamp_s(self) -> float:
        return self._t0 + self.frame_index() / self.fps

    def contact_units(self) -> np.ndarray:
        key = (tuple(self.contacts), self.rectify_size)
        if self._contact_cache is None or self._contact_cache[0] != key:
            h, w = self.rectify_size[1], self.rectify_size[0]
            rows, cols = np.mgrid[0:h, 0:w]
            out = np.zeros((h, w), np.float32)
            for r, c, rad, amp in self.contacts:
                out += amp * np.exp(-((rows - r) ** 2 + (cols - c) ** 2) / (2.0 * rad**2))
            self._contact_cache = (key, out)
        return self._contact_cache[1]

    def difference(self) -> np.ndarray:
        """uint8 (H, W, 3): |contact - reference| plus a fixed pattern and per-frame noise."""
        if self._pattern.shape[:2] != (self.rectify_size[1], self.rectify_size[0]):
            self._make_noise()  # resetRectifySize changed the image size
        contact = self.contact_units()
        if self.reference is not None:
            contact = np.abs(contact - self.reference)
        img = self._pattern + contact[..., None] + self._noise[self.frame_index() % len(self._noise)]
        img = np.clip(img, 0, 255).astype(np.uint8)
        if self.nan:
            img = img.astype(np.float32)
            img[0, 0, 0] = np.nan
        return img

    def recalibrate(self) -> None:
        """What calibrateSensor() does: the current deformation becomes the reference."""
        self.reference = self.contact_units()


class FakeXenseBus:
    """The USB bus of a test: attach devices, then install :meth:`module` as ``sys.modules['xensesdk']``."""

    def __init__(self) -> None:
        self.devices: list[FakeXenseDevice] = []

    def attach(self, serial: str, cam_id: int, **kwargs: object) -> FakeXenseDevice:
        device = FakeXenseDevice(serial, cam_id, **kwargs)  # type: ignore[arg-type]
        self.devices.append(device)
        return device

    def by_serial(self, serial: str) -> FakeXenseDevice | None:
        return next((d for d in self.devices if d.serial == serial), None)

    def by_cam_id(self, cam_id: int) -> FakeXenseDevice | None:
        return next((d for d in self.devices if d.cam_id == cam_id), None)

    def module(self) -> types.ModuleType:
        """A module object with the ``xensesdk`` surface, bound to this bus."""
        from .sensor import make_sensor_class

        mod = types.ModuleType("xensesdk")
        mod.__spec__ = importlib.machinery.ModuleSpec("xensesdk", None)  # find_spec() sees it as installed
        mod.__version__ = "2.0.1"  # type: ignore[attr-defined]
        mod.Sensor = make_sensor_class(self)  # type: ignore[attr-defined]
        mod.__fake__ = True  # type: ignore[attr-defined]
        return mod
