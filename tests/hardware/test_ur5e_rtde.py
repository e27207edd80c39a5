"""ur5e-rtde against the loopback controller: the real ur_rtde client on the real wire protocol."""

from __future__ import annotations

import time

import numpy as np
import pytest

from grasptune_sdk.errors import HardwareError, InvalidInputError
from grasptune_sdk.geometry import pose_from_ur, pose_to_ur, translation
from grasptune_sdk.protocols import ArmBackend
from grasptune_plugins.arms.ur_motion import ARRIVED_M, ARRIVED_RAD, pose_error
from grasptune_plugins.arms.ur_servo import ServoLimits

FAST = ServoLimits(speed_m_s=0.05, accel_m_s2=0.5)  # quicker than the paper's limits, for short tests


def run_ticks(arm, n):
    for _ in range(n):
        arm.sync()


def test_receive_interface_reads_the_fake_state(shared_ur):
    ur = shared_ur
    import rtde_receive

    r = rtde_receive.RTDEReceiveInterface(ur.host)
    try:
        assert r.getActualTCPPose() == pytest.approx(ur.get_state("actual_TCP_pose"))
        assert (r.getRobotMode(), r.getSafetyMode()) == (7, 1)
        t0 = r.getTimestamp()
        time.sleep(0.05)
        assert r.getTimestamp() > t0
        ur.set_state(robot_mode=5)
        assert ur.wait_for(lambda: r.getRobotMode() == 5, 1.0)
    finally:
        r.disconnect()


def test_connect_and_state(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm()
    assert isinstance(arm, ArmBackend)
    s = arm.state()
    assert s.fault is None
    np.testing.assert_allclose(s.tcp_pose_base, pose_from_ur(ur.get_state("actual_TCP_pose")), atol=1e-12)
    assert arm.control_period_s == 0.1
    assert arm.action_scale.x_m == 0.0025 and arm.action_scale.max_translation_norm_m == 0.003
    assert "setWatchdog" in ur.command_names()
    assert ur.scripts()[-1].lstrip().startswith("def rtde_control")


def test_servo_stream_respects_paper_limits_and_lands_on_target(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm()  # default limits: 0.012 m/s, 0.015 m/s^2
    start = arm.state().tcp_pose_base
    target = start @ translation(0.001, 0.0, 0.0)
    ur.clear_records()
    arm.servo_tcp(target)
    run_ticks(arm, 7)  # 1 mm needs 2 sqrt(d/a) = 0.52 s
    servo = [c for c in ur.commands() if c.name == "servoL"]
    assert len(servo) > 40
    assert {c.doubles[8:] for c in servo} == {(1 / 125, 0.1, 300.0)}  # time, lookahead, gain
    pos = np.array([c.doubles[:3] for c in servo])
    dt = 1 / 125
    velocity = np.diff(pos, axis=0) / dt
    accel = np.linalg.norm(np.diff(velocity, axis=0), axis=1) / dt
    assert np.linalg.norm(velocity, axis=1).max() <= 0.012 * (1 + 1e-6)
    landed = int(np.argmax(np.all(np.abs(pos - target[:3, 3]) < 1e-12, axis=1)))
    assert accel[: landed - 2].max() <= 0.015 * (1 + 1e-6)
    assert accel.max() <= 2 * 0.015  # the landing step: a few micrometres
    np.testing.assert_allclose(pos[-1], target[:3, 3], atol=1e-9)
    np.testing.assert_allclose(pose_from_ur(ur.get_state("actual_TCP_pose")), target, atol=1e-9)


def test_movel_mode_sends_one_async_movel_with_paper_speeds(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(command_mode="movel")
    target = arm.state().tcp_pose_base @ translation(0.0, 0.002, 0.001)
    ur.clear_records()
    arm.servo_tcp(target)
    (cmd,) = [c for c in ur.commands() if c.name == "moveL"]
    np.testing.assert_allclose(cmd.doubles[:6], pose_to_ur(target), atol=1e-12)
    assert cmd.doubles[6:8] == (0.012, 0.015) and cmd.ints == (1,)


def test_move_free_arrives_and_bounds_its_time(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(move_speed_m_s=0.1)
    target = arm.state().tcp_pose_base @ translation(0.0, 0.0, -0.02)
    t0 = time.monotonic()
    arm.move_free(target)
    assert time.monotonic() - t0 < 1.0
    # The controller holds the exact target; the receive interface may lag it by one RTDE cycle on a loaded
    # machine, so the client-side pose is checked against the arrival tolerance move_free promises.
    np.testing.assert_allclose(pose_from_ur(ur.get_state("actual_TCP_pose")), target, atol=1e-9)
    dp_m, dr_rad = pose_error(arm.state().tcp_pose_base, target)
    assert dp_m <= ARRIVED_M and dr_rad <= ARRIVED_RAD
    (cmd,) = [c for c in ur.commands() if c.name == "moveL"]
    assert cmd.doubles[6:8] == (0.1, 0.25) and cmd.ints == (1,)
    arm.close()  # one control client at a time, as on a real controller (inputs would be IN_USE)
    slow = make_arm(move_speed_m_s=0.001, move_timeout_s=0.3)
    with pytest.raises(HardwareError, match="did not arrive"):
        slow.move_free(target @ translation(0.0, 0.0, -0.05))
    assert ur.command_names()[-1] == "stopL"


def test_servo_tcp_rejects_bad_and_far_targets(make_arm):
    arm = make_arm()
    with pytest.raises(InvalidInputError, match="pose_base"):
        arm.servo_tcp(np.full((4, 4), np.nan))
    with pytest.raises(InvalidInputError, match="move_free"):
        arm.servo_tcp(arm.state().tcp_pose_base @ translation(0.0, 0.0, 0.5))


def test_fingers_delegate_to_the_gripper(make_arm):
    class Recorder:
        spec = None
        calls: list = []

        def move(self, width_m, force_n, speed_m_s=None):
            self.calls.append((width_m, force_n))

        def status(self):
            from grasptune_plugins.grippers.base import GripperStatus

            return GripperStatus(0.042, 0.04, 100, True, False, False)

        def close(self):
            self.calls.append("closed")

    gripper = Recorder()
    arm = make_arm(gripper=gripper)
    arm.command_fingers(0.04, 15.0)
    assert gripper.calls == [(0.04, 15.0)]
    assert arm.state().finger_width_m == 0.042
    arm.close()
    assert gripper.calls[-1] == "closed"


def test_stop_and_close_are_idempotent(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(limits=FAST)
    arm.servo_tcp(arm.state().tcp_pose_base @ translation(0.002, 0.0, 0.0))
    arm.stop()
    arm.stop()
    assert ur.command_names()[-2:] == ["servoStop", "stopL"]
    arm.close()
    arm.close()
    assert "stopScript" in ur.command_names()
    with pytest.raises(HardwareError, match="closed"):
        arm.servo_tcp(np.eye(4))


def test_idle_arm_keeps_its_control_script(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(watchdog_hz=10.0)
    time.sleep(0.5)  # five watchdog periods with no sync() from the caller
    assert arm.state().fault is None
    assert not any("watchdog" in e for e in ur.events())
