"""Tactile ``xense``: two Xense fingertip sensors through xensesdk 2.0.1 (``pip install 'grasptune[xense]'``).

Maps follow :mod:`grasptune_sdk.types`: rows along TCP +x (pad width), columns along TCP +z toward the
fingertip, metres. Per side (paper, Deployment): ``r = mean_c |D - D0|`` of the uint8 Difference image
``D`` against the no-load baseline ``D0``, turned to the TCP axes by that side's :class:`SensorMount`,
resized (area averaging) to ``grid_shape`` and scaled by ``1e-5`` m per unit. Each ``read`` returns
the latest left/right pair whose timestamps agree within ``max_pair_skew_s``; a stale timestamp, a
missing or non-finite image, or an unsynchronised pair raises :class:`~grasptune_sdk.errors.HardwareError`.

The default mounts are an inference to confirm on the cell: the 700-pixel image axis runs along the
pad length, and the right sensor, facing the left one, sees TCP +x mirrored. Press each pad near its
fingertip +x corner; the peak must land near ``[-1, -1]`` of both maps.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np

from grasptune_sdk.errors import HardwareError, InvalidInputError, MissingDependencyError
from grasptune_sdk.types import TactileFrame

from .xense_calibrate import XenseBaseline, capture_baseline

_CHANNEL_MEAN = np.full((1, 3), 1.0 / 3.0, np.float32)
NO_SENSOR_HINT = ("check the USB cable and hub (lsusb should list vendor 3938), the udev rule (vendor 3938, "
                  "MODE 0660, GROUP xense), that your user is in group 'xense', then replug")


@dataclass(frozen=True)
class SensorMount:
    """How one sensor's image axes become the map axes: transpose first, then the flips."""

    transpose: bool = True  # image (700 rows along the pad length, 400 cols across) -> (width, length)
    flip_rows: bool = False  # reverse TCP x
    flip_cols: bool = False  # reverse TCP z (put the fingertip end last)

    def apply(self, image_2d: np.ndarray) -> np.ndarray:
        out = image_2d.T if self.transpose else image_2d
        if self.flip_rows:
            out = out[::-1, :]
        if self.flip_cols:
            out = out[:, ::-1]
        return np.ascontiguousarray(out)


def parse_sensor_id(text: str) -> str | int:
    """A camera index when ``text`` is all digits, else a serial number."""
    return int(text) if text.isdigit() else text


def import_xensesdk() -> Any:
    try:
        import xensesdk
    except ImportError:
        raise MissingDependencyError("xensesdk", "xense", "the xense tactile backend") from None
    return xensesdk


class _Side:
    """One sensor: its SDK handle, mount and staleness bookkeeping."""

    def __init__(self, label: str, sensor_id: str | int, handle: Any, mount: SensorMount) -> None:
        self.label, self.sensor_id, self.handle, self.mount = label, sensor_id, handle, mount
        self.last_ts: float | None = None
        self.last_change = time.monotonic()

    def __str__(self) -> str:
        return f"xense {self.label} ({self.sensor_id})"


class XenseTactile:
    """Both fingers' Xense sensors. ``baseline``: npz path, :class:`XenseBaseline`, ``"capture"`` or None."""

    name: ClassVar[str] = "xense"
    requires: ClassVar[tuple[str, ...]] = ("xensesdk",)

    def __init__(self, left: str | int, right: str | int, *, grid_shape: tuple[int, int] = (200, 350),
                 baseline: str | Path | XenseBaseline | None = "capture", scale_m_per_unit: float = 1e-5,
                 left_mount: SensorMount = SensorMount(), right_mount: SensorMount = SensorMount(flip_rows=True),
                 stale_after_s: float = 0.2, max_pair_skew_s: float = 0.05, read_timeout_s: float = 0.2) -> None:
        if len(grid_shape) != 2 or min(grid_shape) < 1:
            raise InvalidInputError("grid_shape", grid_shape, "(rows, cols) of positive ints")
        self.left_id, self.right_id = left, right
        self.grid_shape = (int(grid_shape[0]), int(grid_shape[1]))
        self.scale_m_per_unit = scale_m_per_unit
        self.stale_after_s, self.max_pair_skew_s, self.read_timeout_s = stale_after_s, max_pair_skew_s, read_timeout_s
        self._seq = 0
        self._sdk = import_xensesdk()
        self._sides = {"left": self._open("left", left, left_mount)}
        try:
            self._sides["right"] = self._open("right", right, right_mount)
        except HardwareError:
            self.close()
            raise
        self.baseline: XenseBaseline | None = None
        if isinstance(baseline, XenseBaseline):
            self.set_baseline(baseline)
        elif baseline == "capture":
            self.set_baseline(capture_baseline(self, reset_reference=False))
        elif baseline is not None:
            self.set_baseline(XenseBaseline.load(baseline))

    # ------------------------------------------------------------------ set-up
    def _open(self, label: str, sensor_id: str | int, mount: SensorMount) -> _Side:
        Sensor = self._sdk.Sensor
        found = Sensor.scanSerialNumber()
        if not found:
            raise HardwareError(f"no Xense sensor found for the {label} finger: xensesdk scanned USB and found "
                                f"none (asked for {sensor_id!r}); {NO_SENSOR_HINT}")
        try:
            with contextlib.redirect_stdout(sys.stderr):  # the SDK prints its device list to stdout
                handle = Sensor.create(sensor_id)
        except (ValueError, RuntimeError) as exc:
            raise HardwareError(f"xense {label} sensor {sensor_id!r} could not be opened ({exc}); found "
                                f"{found}; {NO_SENSOR_HINT}") from None
        return _Side(label, sensor_id, handle, mount)

    def set_baseline(self, baseline: XenseBaseline) -> None:
        """Use ``baseline``, which must come from these sensors when both name them by serial."""
        for label, want, got in (("left", self.left_id, baseline.left_serial), ("right", self.right_id, baseline.right_serial)):
            if isinstance(want, str) and got and not got.isdigit() and got != want:
                raise InvalidInputError("baseline", f"{label} serial {got}", f"a baseline captured on {want}")
        self.baseline = baseline
        self.area_thresholds_m = (baseline.left_threshold_m, baseline.right_threshold_m)
        # the Refiner takes one threshold for both maps: the higher floor keeps noise out of either area
        self.area_threshold_m = max(self.area_thresholds_m)

    def reset_reference(self) -> None:
        """Ask both sensors to re-take their own reference (nothing may touch the gels)."""
        for side in self._sides.values():
            side.handle.calibrateSensor()

    # ------------------------------------------------------------------ reading
    def _read_side(self, side: _Side) -> tuple[np.ndarray, float]:
        Out = self._sdk.Sensor.OutputType
        try:
            image, ts = side.handle.selectSensorInfo(Out.Difference, Out.TimeStamp)
        except RuntimeError as exc:
            raise HardwareError(f"{side}: read failed ({exc}); is it still plugged in?") from None
        if image is None or ts is None:
            raise HardwareError(f"{side}: no Difference image from the SDK (returned None)")
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] != 3:
            raise HardwareError(f"{side}: Difference image has shape {image.shape}, expected (H, W, 3)")
        if not np.all(np.isfinite(image)) or not math.isfinite(float(ts)):
            raise HardwareError(f"{side}: non-finite values (NaN or inf) in the Difference image or timestamp")
        now = time.monotonic()
        if side.last_ts is None or float(ts) != side.last_ts:
            side.last_ts, side.last_change = float(ts), now
        elif now - side.last_change > self.stale_after_s:
            raise HardwareError(f"{side}: stale frames: timestamp {ts:.3f} s unchanged for {now - side.last_change:.2f} s")
        return image, float(ts)

    def read_difference_pair(self) -> tuple[np.ndarray, np.ndarray, float, float]:
        """The latest synchronised (left image, right image, left ts, right ts)."""
        left, right = self._sides["left"], self._sides["right"]
        deadline = time.monotonic() + self.read_timeout_s
        (img_l, ts_l), (img_r, ts_r) = self._read_side(left), self._read_side(right)
        while abs(ts_l - ts_r) > self.max_pair_skew_s:
            if time.monotonic() > deadline:
                raise HardwareError(f"xense: no synchronised pair within {self.read_timeout_s:g} s: left and right "
                                    f"timestamps differ by {abs(ts_l - ts_r):.3f} s (limit {self.max_pair_skew_s:g} s)")
            time.sleep(0.005)
            if ts_l < ts_r:
                img_l, ts_l = self._read_side(left)
            else:
                img_r, ts_r = self._read_side(right)
        return img_l, img_r, ts_l, ts_r

    def map_from_difference(self, side: str, image: np.ndarray, baseline_image: np.ndarray) -> np.ndarray:
        """``1e-5 * mount(resize(mean_c |image - baseline|))``: (rows, cols) float32 metres.

        Resizing before the mount's transpose and flips gives the same map (area averaging commutes
        with them for integer factors such as 700x400 -> 350x200) at a fraction of the cost."""
        diff = cv2.absdiff(np.asarray(image, dtype=np.float32), np.asarray(baseline_image, dtype=np.float32))
        r = cv2.transform(diff, _CHANNEL_MEAN)  # (H, W): mean over the 3 channels
        mount, (rows, cols) = self._sides[side].mount, self.grid_shape
        r = cv2.resize(r, (rows, cols) if mount.transpose else (cols, rows), interpolation=cv2.INTER_AREA)
        return (mount.apply(r) * self.scale_m_per_unit).astype(np.float32)

    def read(self) -> TactileFrame:
        """Both maps (metres) from the latest synchronised pair; ``timestamp_s`` is the later of the two."""
        if self.baseline is None:
            raise HardwareError("xense: no baseline yet: run 'grasptune xense calibrate' or pass baseline='capture'")
        img_l, img_r, ts_l, ts_r = self.read_difference_pair()
        b = self.baseline
        if img_l.shape != b.left_image.shape or img_r.shape != b.right_image.shape:
            raise HardwareError(f"xense: image size {img_l.shape[:2]} does not match the baseline's "
                                f"{b.left_image.shape[:2]}: recalibrate")
        self._seq += 1
        return TactileFrame(left_m=self.map_from_difference("left", img_l, b.left_image),
                            right_m=self.map_from_difference("right", img_r, b.right_image),
                            timestamp_s=max(ts_l, ts_r), seq=self._seq)

    def close(self) -> None:
        """Release both sensors (safe twice)."""
        for side in getattr(self, "_sides", {}).values():
            with contextlib.suppress(Exception):
                side.handle.release()
        self._sides = {}

    def __enter__(self) -> "XenseTactile":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
