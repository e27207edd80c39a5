"""realsense camera against the fake pyrealsense2 module, plus the real wheel where installed (no camera)."""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np
import pytest

from grasptune_sdk.errors import HardwareError, InvalidInputError
from grasptune_sdk.geometry import make_pose, rot_z, translation
from grasptune_sdk.protocols import DepthCamera
from grasptune_sdk.testing.fake_pyrealsense2 import FakeRealSense
from grasptune_plugins.cameras.realsense import HandEye, RealSenseCamera


@pytest.fixture
def cams(monkeypatch):
    cams = FakeRealSense()
    monkeypatch.setitem(sys.modules, "pyrealsense2", cams.module())
    return cams


def plane(units):
    return lambda t: np.full((480, 640), units, np.uint16)


def test_fake_names_exist_in_the_real_wheel(cams, monkeypatch):
    fake = sys.modules["pyrealsense2"]
    monkeypatch.delitem(sys.modules, "pyrealsense2")
    real = pytest.importorskip("pyrealsense2")
    for name in ("context", "pipeline", "config", "stream", "format", "camera_info", "intrinsics"):
        assert hasattr(real, name), name
    for cls, methods in (("pipeline", ("start", "stop", "wait_for_frames")), ("config", ("enable_device", "enable_stream")),
                         ("depth_frame", ("get_data", "get_width", "get_height", "get_timestamp", "get_frame_number",
                                          "get_distance")), ("pipeline_profile", ("get_device", "get_stream")),
                         ("composite_frame", ("get_depth_frame",)), ("device", ("get_info", "first_depth_sensor")),
                         ("depth_sensor", ("get_depth_scale",)), ("video_stream_profile", ("get_intrinsics",))):
        for m in methods:
            assert hasattr(getattr(real, cls), m) and hasattr(getattr(fake, cls), m), f"{cls}.{m}"
    for attr in ("fx", "fy", "ppx", "ppy", "width", "height", "model", "coeffs"):
        assert hasattr(real.intrinsics(), attr) and hasattr(fake.intrinsics(), attr)
    assert hasattr(real.stream, "depth") and hasattr(real.format, "z16") and hasattr(real.camera_info, "serial_number")


def test_real_wheel_without_a_camera_fails_fast_and_clearly(monkeypatch):
    pytest.importorskip("pyrealsense2")
    t0 = time.monotonic()
    with pytest.raises(HardwareError, match="no RealSense camera found"):
        RealSenseCamera()
    assert time.monotonic() - t0 < 3.0  # pipeline.start() would have blocked ~15 s


def test_no_device_and_wrong_serial(cams):
    with pytest.raises(HardwareError, match="no RealSense camera found"):
        RealSenseCamera()
    cams.attach("111", plane(400))
    with pytest.raises(HardwareError, match=r"realsense 222 not found; connected: \['111'\]"):
        RealSenseCamera("222")


def test_frame_in_metres_with_intrinsics(cams):
    cams.attach("111", plane(400), fx=380.0, fy=381.0)
    with RealSenseCamera() as cam:
        assert isinstance(cam, DepthCamera)
        f = cam.frame()
        assert f.depth_m.shape == (480, 640) and f.depth_m.dtype == np.float32
        np.testing.assert_allclose(f.depth_m, 0.4, atol=1e-6)
        np.testing.assert_allclose(f.K, [[380.0, 0, 319.5], [0, 381.0, 239.5], [0, 0, 1]])
        assert f.frame_number == 1


def test_local_depth_crops_the_sim_field_of_view(cams):
    fx = 385.0
    half_px = fx * math.tan(math.radians(30.0))  # the sim wrist camera's 60 deg square view

    def scene(t):
        v, u = np.mgrid[0:480, 0:640]
        inside = (np.abs(u - 319.5) < half_px - 2) & (np.abs(v - 239.5) < half_px - 2)
        depth = np.where(inside, 500, 900).astype(np.uint16)
        depth[::2, ::2] = 0  # holes: no return
        depth[:20, :] = 5000  # beyond max_depth_m: also no return
        return depth

    cams.attach("111", scene, fx=fx, fy=fx)
    with RealSenseCamera() as cam:
        d = cam.local_depth()
        assert d.shape == (64, 64) and d.dtype == np.float32
        np.testing.assert_allclose(d[1:-1, 1:-1], 0.5, atol=1e-6)  # holes do not pull the average toward 0


def test_local_rot90_turns_the_view(cams):
    cams.attach("111", lambda t: np.tile(np.linspace(300, 900, 640), (480, 1)).astype(np.uint16))
    with RealSenseCamera() as a, RealSenseCamera(local_rot90=1) as b:
        np.testing.assert_allclose(b.local_depth(), np.rot90(a.local_depth()), atol=1e-6)


def test_hand_eye_files_and_composition(cams, tmp_path):
    T_tcp_cam = make_pose(rot_z(0.3), (0.0, 0.05, -0.1))
    np.save(tmp_path / "he.npy", T_tcp_cam)
    (tmp_path / "he.json").write_text(json.dumps({"T": T_tcp_cam.tolist(), "mode": "eye_to_hand"}))
    cams.attach("111", plane(400))
    T_base_tcp = translation(0.4, 0.0, 0.3)
    with RealSenseCamera(hand_eye=tmp_path / "he.npy") as cam:
        np.testing.assert_allclose(cam.camera_pose_base(T_base_tcp), T_base_tcp @ T_tcp_cam)
        with pytest.raises(InvalidInputError, match="tcp_pose_base"):
            cam.camera_pose_base()
    with RealSenseCamera(hand_eye=tmp_path / "he.json") as cam:
        np.testing.assert_allclose(cam.camera_pose_base(), T_tcp_cam)
    with pytest.raises(InvalidInputError, match="hand_eye"):
        HandEye(np.eye(3))


def test_stalled_stream_is_a_bounded_fault(cams):
    cam_state = cams.attach("111", plane(400))
    with RealSenseCamera(timeout_ms=50) as cam:
        cam_state.stalled = True
        with pytest.raises(HardwareError, match="no frame"):
            cam.frame()
