"""Camera ``realsense``: an Intel RealSense D400 (D435 in the paper) through pyrealsense2.

Two outputs. :meth:`RealSenseCamera.frame` serves proposal generators: the full depth image in metres
(H, W) float32 with 0 = no return, the pinhole ``K`` (OpenCV pixel convention) and the camera's pose in
the robot base frame from the hand-eye calibration. :meth:`RealSenseCamera.local_depth` is the policy's
``D_t``: (64, 64) float32 metres made like the simulated wrist camera (``sim-depth``: 60 deg square
field of view about the optical axis): the matching square crop around the principal point, resized by
averaging valid pixels only (so holes do not pull depth toward 0), far returns beyond ``max_depth_m`` set
to 0, then ``local_rot90`` quarter turns so that image right is TCP +y and image up TCP +x as in sim.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np

from grasptune_sdk.errors import HardwareError, InvalidInputError, MissingDependencyError
from grasptune_sdk.geometry import is_rotation

SIM_WRIST_FOV_DEG = 60.0  # grasptune_sdk.sim.hand.WRIST_CAMERA_FOVY_DEG
LOCAL_SIZE = 64
HAND_EYE_MODES = ("eye_in_hand", "eye_to_hand")


@dataclass(frozen=True)
class DepthFrame:
    """Full depth image (H, W) float32 metres (0 = no return), intrinsics (3, 3), device time and number."""

    depth_m: np.ndarray
    K: np.ndarray
    timestamp_s: float
    frame_number: int


@dataclass(frozen=True)
class HandEye:
    """Camera extrinsics: ``T_tcp_camera`` (eye-in-hand) or ``T_base_camera`` (eye-to-hand), OpenCV camera axes."""

    T: np.ndarray
    mode: str = "eye_in_hand"

    def __post_init__(self) -> None:
        T = np.asarray(self.T, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not is_rotation(T[:3, :3], 1e-5):
            raise InvalidInputError("hand_eye", f"array of shape {T.shape}", "a finite 4x4 rigid transform")
        if self.mode not in HAND_EYE_MODES:
            raise InvalidInputError("hand_eye.mode", self.mode, " or ".join(HAND_EYE_MODES))
        object.__setattr__(self, "T", T)

    @classmethod
    def load(cls, path: str | Path, mode: str = "eye_in_hand") -> "HandEye":
        """A ``.npy`` 4x4 (``mode`` as given) or a ``.json`` ``{"T": [[...]] , "mode": ...}``."""
        path = Path(path)
        try:
            if path.suffix == ".npy":
                return cls(np.load(path), mode)
            data = json.loads(path.read_text())
            return cls(np.array(data["T"], dtype=np.float64), data.get("mode", mode))
        except (OSError, ValueError, KeyError) as exc:
            raise InvalidInputError("hand_eye", str(path), "a .npy 4x4 or a .json with key 'T'", hint=str(exc)) from None

    def camera_pose_base(self, tcp_pose_base: np.ndarray | None) -> np.ndarray:
        """``T_base_camera``; eye-in-hand needs the current TCP pose ``T_base_tcp``."""
        if self.mode == "eye_to_hand":
            return self.T.copy()
        if tcp_pose_base is None:
            raise InvalidInputError("tcp_pose_base", None, "the current T_base_tcp (eye-in-hand camera)")
        return np.asarray(tcp_pose_base, dtype=np.float64) @ self.T


def valid_mean_resize(depth_m: np.ndarray, size: int) -> np.ndarray:
    """Area-resize to (size, size) averaging only pixels with a return; 0 where none had one."""
    valid = (depth_m > 0).astype(np.float32)
    total = cv2.resize(depth_m.astype(np.float32) * valid, (size, size), interpolation=cv2.INTER_AREA)
    count = cv2.resize(valid, (size, size), interpolation=cv2.INTER_AREA)
    out = np.zeros((size, size), np.float32)
    np.divide(total, count, out=out, where=count > 1e-6)
    return out


def import_pyrealsense2() -> Any:
    try:
        import pyrealsense2
    except ImportError:
        raise MissingDependencyError("pyrealsense2", "realsense", "the realsense camera") from None
    return pyrealsense2


class RealSenseCamera:
    """One RealSense depth stream (``serial`` or the only camera), started on construction."""

    name: ClassVar[str] = "realsense"
    requires: ClassVar[tuple[str, ...]] = ("pyrealsense2",)

    def __init__(self, serial: str | None = None, *, width: int = 640, height: int = 480, fps: int = 30,
                 hand_eye: HandEye | str | Path | np.ndarray | None = None, hand_eye_mode: str = "eye_in_hand",
                 local_fov_deg: float = SIM_WRIST_FOV_DEG, local_rot90: int = 0, max_depth_m: float = 3.0,
                 timeout_ms: int = 1000) -> None:
        if not 1.0 <= local_fov_deg < 170.0:
            raise InvalidInputError("local_fov_deg", local_fov_deg, "[1, 170) degrees")
        self.rs = rs = import_pyrealsense2()
        self.local_fov_deg, self.local_rot90, self.max_depth_m = local_fov_deg, int(local_rot90) % 4, max_depth_m
        self.timeout_ms = timeout_ms
        if isinstance(hand_eye, (str, Path)):
            hand_eye = HandEye.load(hand_eye, hand_eye_mode)
        elif isinstance(hand_eye, np.ndarray):
            hand_eye = HandEye(hand_eye, hand_eye_mode)
        self.hand_eye: HandEye | None = hand_eye
        self.serial = self._pick_device(serial)  # before start(): with no camera it would block for ~15 s
        cfg = rs.config()
        cfg.enable_device(self.serial)
        cfg.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        self._pipeline = rs.pipeline()
        try:
            profile = self._pipeline.start(cfg)
        except RuntimeError as exc:
            raise HardwareError(f"realsense {self.serial}: cannot start a {width}x{height} depth stream at {fps} Hz "
                                f"({exc})") from None
        self.depth_scale_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
        k = profile.get_stream(rs.stream.depth).as_video_stream_profile().get_intrinsics()
        self.K = np.array([[k.fx, 0.0, k.ppx], [0.0, k.fy, k.ppy], [0.0, 0.0, 1.0]])

    def _pick_device(self, serial: str | None) -> str:
        rs = self.rs
        found = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
        if not found:
            raise HardwareError("no RealSense camera found: pyrealsense2 lists no devices; check the USB 3 cable and "
                                "port (lsusb should list vendor 8086) and librealsense's udev rules")
        if serial is None:
            if len(found) > 1:
                raise InvalidInputError("serial", None, f"one of {found} (several cameras are connected)")
            return found[0]
        if serial not in found:
            raise HardwareError(f"realsense {serial} not found; connected: {found}")
        return serial

    def frame(self) -> DepthFrame:
        """The next depth frame in metres, with ``K``."""
        try:
            frames = self._pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError as exc:
            raise HardwareError(f"realsense {self.serial}: no frame ({exc})") from None
        depth = frames.get_depth_frame()
        raw = np.asanyarray(depth.get_data())
        depth_m = raw.astype(np.float32) * self.depth_scale_m
        depth_m[depth_m > self.max_depth_m] = 0.0
        return DepthFrame(depth_m, self.K.copy(), depth.get_timestamp() / 1000.0, int(depth.get_frame_number()))

    def local_depth(self) -> np.ndarray:
        """D_t: (64, 64) float32 metres, 0 = no return (see the module docstring)."""
        return self.crop_local(self.frame().depth_m)

    def crop_local(self, depth_m: np.ndarray) -> np.ndarray:
        K, h, w = self.K, depth_m.shape[0], depth_m.shape[1]
        half = math.tan(math.radians(self.local_fov_deg) / 2.0)
        hw, hh = K[0, 0] * half, K[1, 1] * half
        u0, u1 = int(round(K[0, 2] - hw)), int(round(K[0, 2] + hw)) + 1
        v0, v1 = int(round(K[1, 2] - hh)), int(round(K[1, 2] + hh)) + 1
        crop = np.zeros((v1 - v0, u1 - u0), np.float32)  # pixels outside the sensor read "no return"
        su0, su1, sv0, sv1 = max(u0, 0), min(u1, w), max(v0, 0), min(v1, h)
        crop[sv0 - v0:sv1 - v0, su0 - u0:su1 - u0] = depth_m[sv0:sv1, su0:su1]
        return np.ascontiguousarray(np.rot90(valid_mean_resize(crop, LOCAL_SIZE), self.local_rot90))

    def camera_pose_base(self, tcp_pose_base: np.ndarray | None = None) -> np.ndarray:
        """``T_base_camera`` (OpenCV axes) for bringing camera-frame proposals into the base frame."""
        if self.hand_eye is None:
            raise HardwareError(f"realsense {self.serial}: no hand-eye calibration (pass hand_eye=path.npy/.json)")
        return self.hand_eye.camera_pose_base(tcp_pose_base)

    def close(self) -> None:
        """Stop the stream (safe twice)."""
        pipeline, self._pipeline = getattr(self, "_pipeline", None), None
        if pipeline is not None:
            try:
                pipeline.stop()
            except RuntimeError:
                pass

    def __enter__(self) -> "RealSenseCamera":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
