"""The inner servo loop's setpoint profile, and the pure-Python parts of the RTDE fake and probe."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from grasptune_sdk.errors import HardwareError
from grasptune_sdk.geometry import make_pose, rot_z, rotvec_from_matrix, translation
from grasptune_sdk.testing import rtde_wire as w
from grasptune_sdk.testing.ur_services import URControllerServer
from grasptune_plugins.arms.ur_connect import probe_controller, probe_rtde
from grasptune_plugins.arms.ur_servo import ServoLimits, SetpointProfile

DT = 0.008


def trajectory(profile, steps):
    poses = [profile.setpoint]
    for _ in range(steps):
        poses.append(profile.advance(DT))
    return poses


@pytest.mark.parametrize("limits", [ServoLimits(), ServoLimits(0.05, 0.5, 0.5, 2.0)])
def test_profile_bounds_speed_and_acceleration_and_lands(limits):
    start = make_pose(np.eye(3), (0.3, -0.1, 0.4))
    p = SetpointProfile(start, limits)
    target = start @ translation(0.002, -0.001, 0.0005) @ make_pose(rot_z(math.radians(1.5)), (0, 0, 0))
    p.set_target(target)
    poses = trajectory(p, 400)
    pos = np.array([T[:3, 3] for T in poses])
    v = np.diff(pos, axis=0) / DT
    assert np.linalg.norm(v, axis=1).max() <= limits.speed_m_s * (1 + 1e-9)
    a = np.linalg.norm(np.diff(v, axis=0), axis=1) / DT
    landed = int(np.argmax(np.all(np.abs(pos - target[:3, 3]) < 1e-12, axis=1)))
    assert landed > 0 and a[: landed - 2].max() <= limits.accel_m_s2 * (1 + 1e-9)
    w_ = np.array([np.linalg.norm(rotvec_from_matrix(b[:3, :3] @ a_[:3, :3].T)) for a_, b in zip(poses, poses[1:])]) / DT
    assert w_.max() <= limits.angular_speed_rad_s * (1 + 1e-6)
    np.testing.assert_allclose(poses[-1], target, atol=1e-12)
    assert p.converged


def test_profile_follows_a_moving_target_without_exceeding_limits():
    p = SetpointProfile(np.eye(4), ServoLimits())
    for k in range(1, 11):  # ten 10 Hz targets, each 2.5 mm further
        p.set_target(translation(0.0025 * k, 0.0, 0.0))
        poses = trajectory(p, int(0.1 / DT))
        assert np.all(np.diff([T[0, 3] for T in poses]) >= -1e-15)  # never backs up
    assert p.setpoint[0, 3] < 0.025  # 0.012 m/s cannot keep up with 25 mm/s of targets


def test_recipes_pack_and_unpack():
    r = w.Recipe(3, ("timestamp", "actual_TCP_pose", "robot_mode", "output_int_register_0"),
                 ("DOUBLE", "VECTOR6D", "INT32", "INT32"))
    values = {"timestamp": 1.5, "actual_TCP_pose": [1.0, 2, 3, 4, 5, 6], "robot_mode": 7, "output_int_register_0": -2}
    assert r.unpack(r.pack(values)) == values
    assert w.variable_type("input_double_register_17") == "DOUBLE" and w.variable_type("bogus") is None
    assert w.split_names(b"timestamp,robot_mode,") == ("timestamp", "robot_mode")


def test_probe_reads_the_handshake_and_bounds_a_silent_server():
    with URControllerServer(lifetime_s=20.0) as server:
        assert probe_rtde(server.host, 1.0) == (5, 15, 0, 0)
        assert probe_controller(server.host, 1.0, control=True).dashboard_banner.startswith("Connected")
    with URControllerServer(silent=True, lifetime_s=20.0) as silent:
        t0 = time.monotonic()
        with pytest.raises(HardwareError, match="did not answer the handshake"):
            probe_rtde(silent.host, 0.2)
        assert time.monotonic() - t0 < 0.5
