"""A stand-in for ``pyrealsense2`` (2.59) covering what a depth backend uses, for tests without a camera.

Names and call shapes follow the real wheel (checked with ``dir()`` on pyrealsense2 2.59.1):
``context().query_devices()``, ``config.enable_device / enable_stream``, ``pipeline.start / stop /
wait_for_frames``, ``profile.get_device().first_depth_sensor().get_depth_scale()``,
``profile.get_stream(stream.depth).as_video_stream_profile().get_intrinsics()``, and depth frames
whose ``get_data()`` is a uint16 buffer for ``np.asanyarray``. With no device, ``start`` raises
``RuntimeError('No device connected')`` at once (the real one takes about 15 s)::

    cams = FakeRealSense()
    cams.attach("123456789", depth_fn=lambda t: np.full((480, 640), 400, np.uint16))
    monkeypatch.setitem(sys.modules, "pyrealsense2", cams.module())
"""

from __future__ import annotations

import enum
import importlib.machinery
import time
import types
from dataclasses import dataclass, field
from typing import Callable

import numpy as np


class stream(enum.IntEnum):  # noqa: N801 - the real module's spelling
    any = 0
    depth = 1
    color = 2
    infrared = 3


class format(enum.IntEnum):  # noqa: N801,A001
    any = 0
    z16 = 1
    bgr8 = 6
    rgb8 = 5


class camera_info(enum.IntEnum):  # noqa: N801
    name = 0
    serial_number = 1
    firmware_version = 2


class distortion(enum.IntEnum):  # noqa: N801
    none = 0
    brown_conrady = 4


class intrinsics:  # noqa: N801
    def __init__(self) -> None:
        self.width = self.height = 0
        self.fx = self.fy = self.ppx = self.ppy = 0.0
        self.model = distortion.brown_conrady
        self.coeffs = [0.0] * 5


@dataclass
class FakeCamera:
    """One camera: ``depth_fn(t_s) -> (H, W) uint16`` in device units, intrinsics, scale, faults."""

    serial: str
    depth_fn: Callable[[float], np.ndarray]
    width: int = 640
    height: int = 480
    fx: float = 385.0
    fy: float = 385.0
    depth_scale: float = 0.001
    fps: float = 30.0
    stalled: bool = False  # wait_for_frames times out
    frames_served: int = field(default=0)

    def intrinsics(self) -> intrinsics:
        k = intrinsics()
        k.width, k.height, k.fx, k.fy = self.width, self.height, self.fx, self.fy
        k.ppx, k.ppy = (self.width - 1) / 2.0, (self.height - 1) / 2.0
        return k


class FakeRealSense:
    """The cameras on this test's USB bus; :meth:`module` gives the ``pyrealsense2`` stand-in."""

    def __init__(self) -> None:
        self.cameras: list[FakeCamera] = []

    def attach(self, serial: str, depth_fn: Callable[[float], np.ndarray], **kwargs: object) -> FakeCamera:
        cam = FakeCamera(serial, depth_fn, **kwargs)  # type: ignore[arg-type]
        self.cameras.append(cam)
        return cam

    def module(self) -> types.ModuleType:
        mod = types.ModuleType("pyrealsense2")
        mod.__spec__ = importlib.machinery.ModuleSpec("pyrealsense2", None)  # find_spec() sees it as installed
        for obj in (stream, format, camera_info, distortion, intrinsics):
            setattr(mod, obj.__name__, obj)
        cams = self.cameras
        _install_classes(mod, cams)
        mod.__fake__ = True  # type: ignore[attr-defined]
        return mod


def _install_classes(mod: types.ModuleType, cams: list[FakeCamera]) -> None:
    class device:  # noqa: N801
        def __init__(self, cam: FakeCamera) -> None:
            self._cam = cam

        def get_info(self, info: camera_info) -> str:
            return {camera_info.serial_number: self._cam.serial, camera_info.name: "Intel RealSense D435",
                    camera_info.firmware_version: "5.16.0.1"}[info]

        def first_depth_sensor(self) -> "depth_sensor":
            return depth_sensor(self._cam)

    class depth_sensor:  # noqa: N801
        def __init__(self, cam: FakeCamera) -> None:
            self._cam = cam

        def get_depth_scale(self) -> float:
            return self._cam.depth_scale

    class video_stream_profile:  # noqa: N801
        def __init__(self, cam: FakeCamera) -> None:
            self._cam = cam

        def as_video_stream_profile(self) -> "video_stream_profile":
            return self

        def get_intrinsics(self) -> intrinsics:
            return self._cam.intrinsics()

    class pipeline_profile:  # noqa: N801
        def __init__(self, cam: FakeCamera) -> None:
            self._cam = cam

        def get_device(self) -> device:
            return device(self._cam)

        def get_stream(self, kind: stream) -> video_stream_profile:
            return video_stream_profile(self._cam)

    class depth_frame:  # noqa: N801
        def __init__(self, data: np.ndarray, number: int, ts_ms: float, scale: float) -> None:
            self._data, self._number, self._ts, self._scale = data, number, ts_ms, scale

        def get_data(self) -> memoryview:
            return memoryview(self._data)

        def get_width(self) -> int:
            return self._data.shape[1]

        def get_height(self) -> int:
            return self._data.shape[0]

        def get_frame_number(self) -> int:
            return self._number

        def get_timestamp(self) -> float:
            return self._ts  # milliseconds, as the real SDK reports

        def get_distance(self, x: int, y: int) -> float:
            return float(self._data[y, x]) * self._scale

    class composite_frame:  # noqa: N801
        def __init__(self, depth: depth_frame) -> None:
            self._depth = depth

        def get_depth_frame(self) -> depth_frame:
            return self._depth

    class config:  # noqa: N801
        def __init__(self) -> None:
            self.serial: str | None = None
            self.streams: list[tuple] = []

        def enable_device(self, serial: str) -> None:
            self.serial = serial

        def enable_stream(self, kind, width=0, height=0, fmt=format.any, fps=0) -> None:
            self.streams.append((kind, width, height, fmt, fps))

    class pipeline:  # noqa: N801
        def __init__(self, ctx=None) -> None:
            self._cam: FakeCamera | None = None

        def start(self, cfg: config | None = None) -> pipeline_profile:
            choices = [c for c in cams if cfg is None or cfg.serial is None or c.serial == cfg.serial]
            if not choices:
                raise RuntimeError("No device connected")
            self._cam = choices[0]
            for kind, w, h, _, _ in (cfg.streams if cfg else []):
                if kind == stream.depth and (w, h) != (self._cam.width, self._cam.height):
                    raise RuntimeError("Couldn't resolve requests")
            return pipeline_profile(self._cam)

        def wait_for_frames(self, timeout_ms: int = 5000) -> composite_frame:
            cam = self._cam
            if cam is None:
                raise RuntimeError("wait_for_frames cannot be called before start()")
            if cam.stalled:
                time.sleep(timeout_ms / 1000.0)
                raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
            cam.frames_served += 1
            now = time.monotonic()
            data = np.ascontiguousarray(cam.depth_fn(now), dtype=np.uint16)
            return composite_frame(depth_frame(data, cam.frames_served, now * 1000.0, cam.depth_scale))

        def stop(self) -> None:
            if self._cam is None:
                raise RuntimeError("stop() cannot be called before start()")
            self._cam = None

    class context:  # noqa: N801
        def query_devices(self) -> list[device]:
            return [device(c) for c in cams]

    for cls in (device, depth_sensor, video_stream_profile, pipeline_profile, depth_frame, composite_frame, config,
                pipeline, context):
        setattr(mod, cls.__name__, cls)
