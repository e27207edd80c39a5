"""``xensesdk.Sensor`` as 2.0.1 exposes it, over a :class:`~.bus.FakeXenseBus`."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .bus import FakeXenseBus, FakeXenseDevice


class OutputType(enum.IntEnum):
    """``Sensor.OutputType`` values of xensesdk 2.0.1 (shared/specs/hardware.md 1.4)."""

    Raw = 1000
    Rectify = 1
    Difference = 2
    Depth = 3
    Marker2D = 4
    Marker3D = 5
    Marker3DFlow = 6
    Marker3DInit = 7
    MarkerUnorder = 8
    Force = 9
    ForceNorm = 10
    Mesh3D = 11
    Mesh3DFlow = 12
    Mesh3DInit = 13
    Marker2DInit = 14
    Marker2DFlip = 15
    ForceResultant = 16
    TimeStamp = 17
    AugDifference = 18
    FineDepth = 21
    Force3DTuned = 22
    Mesh3DNorm = 101
    Flow = 103
    ImgFloat = 104
    ImgMarkerFree = 105
    ImgMarkerEnhance = 106
    ImgObjEnhance = 107
    CoarseDepth = 109


def make_sensor_class(bus: "FakeXenseBus") -> type:
    """A ``Sensor`` class whose factory methods look devices up on ``bus``."""

    class Sensor:
        OutputType = OutputType

        def __init__(self, device: "FakeXenseDevice", disable_infer: bool) -> None:
            self._device, self._disable_infer = device, disable_infer
            self._released = False
            self._callbacks: list[Callable[[], None]] = []

        # -------------------------------------------------------------- factories
        @classmethod
        def create(cls, cam_id=None, config_path=None, *, mac_addr=None, infer_mode=None, rectify_size=None,
                   raw_size=None, disable_infer=None, seeds=None, overrides=None, check_serial=True,
                   hook_modules=None, disable_cache=None) -> "Sensor":
            if cam_id is None and mac_addr is None:
                raise ValueError("at least one of cam_id, mac_addr or solver_path must be provided")
            if mac_addr is not None:
                raise RuntimeError(f"fake xensesdk: no remote sensor at {mac_addr}")
            if isinstance(cam_id, str):
                device = bus.by_serial(cam_id)
                if device is None:
                    raise ValueError(f"Bad serial number: {cam_id}")
            else:
                device = bus.by_cam_id(int(cam_id))
                if device is None:
                    if check_serial:
                        raise ValueError(f"Bad cam_id: {cam_id}")
                    raise RuntimeError(f"Cannot open camera {cam_id}")
            print(f"[INFO] [xensesdk] Found Xense devices: {Sensor.scanSerialNumber()}")  # the real SDK does this
            if rectify_size is not None:
                device.rectify_size = tuple(rectify_size)
            return cls(device, bool(disable_infer or (overrides or {}).get("dev.disable_infer")))

        @classmethod
        def createSolver(cls, solver_path, *, seeds=None, overrides=None):
            raise RuntimeError("fake xensesdk: createSolver needs a runtime file exported from a real sensor")

        @staticmethod
        def scanSerialNumber() -> dict[str, int]:
            return {d.serial: d.cam_id for d in bus.devices if not d.unplugged}

        # -------------------------------------------------------------- data
        def selectSensorInfo(self, *output_types: Any) -> Any:
            self._check()
            values = tuple(self._value(OutputType(int(t))) for t in output_types)
            return values[0] if len(values) == 1 else values

        def _value(self, kind: OutputType) -> Any:
            d = self._device
            if d.unavailable:
                return None
            if kind in (OutputType.Difference, OutputType.AugDifference):
                return d.difference()
            if kind == OutputType.Rectify:
                return np.clip(128 + d.difference().astype(np.int16), 0, 255).astype(np.uint8)
            if kind == OutputType.TimeStamp:
                return d.timestamp_s()
            if self._disable_infer:
                return None  # Depth, Force and Mesh need the inference engine
            if kind == OutputType.Depth:
                return (d.contact_units() * 0.01).astype(np.float32)  # mm
            if kind in (OutputType.Force, OutputType.ForceNorm, OutputType.Mesh3D, OutputType.Mesh3DInit,
                        OutputType.Mesh3DFlow):
                return np.zeros((35, 20, 3), np.float32)
            if kind == OutputType.ForceResultant:
                return np.zeros(6, np.float32)
            if kind == OutputType.Marker2D:
                return np.zeros((26, 14, 2), np.float32)
            return None

        def calibrateSensor(self) -> None:
            self._check()
            self._device.recalibrate()

        def registerCallback(self, callback: Callable[[], None]) -> None:
            self._callbacks.append(callback)  # when 2.0.1 calls it is not documented; the fake never does

        def release(self) -> None:
            self._released = True

        def _check(self) -> None:
            if self._released:
                raise RuntimeError("sensor released")
            if self._device.unplugged:
                raise RuntimeError(f"Cannot read camera {self._device.cam_id}")

        # -------------------------------------------------------------- the rest of the surface
        def getCameraID(self) -> int:
            return self._device.cam_id

        def getInferModes(self) -> list[str]:
            return [] if self._disable_infer else ["cpu"]

        def getNetworkStatus(self) -> None:
            return None

        def resetRectifySize(self, width: int, height: int) -> None:
            self._device.rectify_size = (int(width), int(height))

        def exportRuntimeConfig(self, save_dir: str = ".", binary: bool = False) -> str:
            path = Path(save_dir) / f"runtime_{self._device.serial}"
            path.write_bytes(b"fake runtime config")
            return str(path)

        def drawMarker2D(self, image, marker2d):
            return image

        def drawMarkerMove(self, image, color=(3, 255, 3), thickness=None, alpha=0.8, draw_arrow=True):
            return image

        @property
        def config_ready(self) -> bool:
            return True

        @property
        def has_marker(self) -> bool:
            return True

        @property
        def infer_engine_using_gpu(self) -> bool:
            return False

    return Sensor
