"""Robotiq (URCap socket) and Jodell (Modbus-RTU on a pty) grippers against their loopback fakes."""

from __future__ import annotations

import json
import time

import pytest

from grasptune_sdk.errors import HardwareError, InvalidInputError
from grasptune_sdk.testing.modbus_pty import FakeJodellModel, ModbusPtySlave, crc16
from grasptune_sdk.testing.robotiq_server import FakeRobotiq
from grasptune_plugins.grippers.base import ParallelGripper
from grasptune_plugins.grippers.calibration import ROBOTIQ_2F85, GripperCalibration
from grasptune_plugins.grippers.jodell import JodellGripper, JodellRegisters
from grasptune_plugins.grippers.robotiq import RobotiqGripper


def test_calibration_maps_both_directions_and_round_trips(tmp_path):
    cal = ROBOTIQ_2F85
    assert cal.count_for_width(0.085) == 12 and cal.count_for_width(0.0) == 230
    assert cal.width_for_count(230 - 100) == pytest.approx(0.039, abs=1e-9)  # (230 - 130) x 0.39 mm
    inverted = GripperCalibration(count_open=255, width_open_m=0.05, count_closed=0, width_closed_m=0.0)
    assert inverted.count_for_width(0.05) == 255 and inverted.count_for_width(0.0) == 0
    assert inverted.width_for_count(inverted.count_for_width(0.02)) == pytest.approx(0.02, abs=0.05 / 255)
    assert cal.count_for_force(20.0) == 0 and cal.count_for_force(235.0) == 255 and cal.count_for_force(5.0) == 0
    path = tmp_path / "cal.json"
    inverted.to_json(path)
    assert GripperCalibration.from_json(path) == inverted
    path.write_text(json.dumps({"count_open": 0, "bogus": 1}))
    with pytest.raises(InvalidInputError, match="bogus"):
        GripperCalibration.from_json(path)
    with pytest.raises(InvalidInputError, match="count_closed"):
        GripperCalibration(count_open=5, count_closed=5)


def test_robotiq_activates_moves_and_reports_an_object():
    with FakeRobotiq(object_count=200) as fake, RobotiqGripper(fake.host, fake.port) as g:
        assert isinstance(g, ParallelGripper)
        assert "SET ACT 1" in fake.lines
        g.move(0.0, 40.0, speed_m_s=0.15)
        assert fake.lines[-1] == f"SET POS 230 SPE 255 FOR {ROBOTIQ_2F85.count_for_force(40.0)} GTO 1"
        s = g.wait_until_stopped(2.0)
        assert s.object_detected and s.position_count == 200
        assert s.width_m == pytest.approx((230 - 200) * 0.39e-3, abs=1e-6)
        n = len(fake.lines)
        g.move(0.0, 40.0, speed_m_s=0.15)  # unchanged: not resent
        assert len(fake.lines) == n
        with pytest.raises(InvalidInputError, match="width_m"):
            g.move(0.2, 10.0)


def test_robotiq_does_not_reset_an_active_gripper():
    with FakeRobotiq() as fake:
        RobotiqGripper(fake.host, fake.port).close()
        fake.lines.clear()
        RobotiqGripper(fake.host, fake.port).close()
        assert fake.lines == ["GET STA"]


def test_robotiq_not_responding_is_a_bounded_named_fault():
    with FakeRobotiq() as fake, RobotiqGripper(fake.host, fake.port, timeout_s=0.1) as g:
        fake.silent = True
        t0 = time.monotonic()
        with pytest.raises(HardwareError, match="not responding: no reply to 'GET POS'"):
            g.status()
        assert time.monotonic() - t0 < 0.3
    with FakeRobotiq() as fake, RobotiqGripper(fake.host, fake.port) as g:
        fake.set_fault(0x0E)
        assert g.status().fault == "0x0E overcurrent"


@pytest.mark.parametrize("force_high", [True, False])
def test_jodell_over_modbus_rtu(force_high):
    model = FakeJodellModel(force_high=force_high, object_count=180)
    with ModbusPtySlave(model) as bus, JodellGripper(bus.path, registers=JodellRegisters(force_in_high_byte=force_high)) as g:
        assert isinstance(g, ParallelGripper)
        g.move(0.0, 25.0, speed_m_s=0.1)
        assert model.target == 255 and model.speed_force == (255, g.calibration.count_for_force(25.0))
        s = g.wait_until_stopped(2.0)
        assert s.object_detected and s.position_count == 180 and s.active
        assert s.width_m == pytest.approx(g.calibration.width_for_count(180))


def test_jodell_not_responding_and_wrong_slave_id():
    with ModbusPtySlave(FakeJodellModel()) as bus:
        with JodellGripper(bus.path, timeout_s=0.1) as g:
            bus.silent = True
            with pytest.raises(HardwareError, match=r"slave 9 on .* not responding"):
                g.move(0.03, 10.0)
        bus.silent = False
        with pytest.raises(HardwareError, match="slave 7 .* not responding"):
            JodellGripper(bus.path, slave_id=7, timeout_s=0.1)


def test_modbus_crc_matches_the_spec_example():
    # activate frame from shared/specs/hardware.md 3.3: 09 10 03 E8 00 01 02 00 01 CRC
    frame = bytes.fromhex("091003E80001020001")
    assert crc16(frame + crc16(frame)) == b"\x00\x00"  # a frame with its CRC has a zero remainder


def test_arm_stops_when_the_gripper_stops_answering(shared_ur, make_arm):
    from grasptune_sdk.geometry import translation
    from grasptune_plugins.arms.ur_servo import ServoLimits

    with FakeRobotiq() as fake:
        arm = make_arm(gripper=RobotiqGripper(fake.host, fake.port, timeout_s=0.05), limits=ServoLimits(0.05, 0.5))
        arm.servo_tcp(arm.state().tcp_pose_base @ translation(0.01, 0.0, 0.0))
        arm.sync()
        shared_ur.clear_records()
        fake.silent = True
        with pytest.raises(HardwareError, match="not responding"):
            arm.command_fingers(0.01, 20.0)
        assert "gripper" in arm.state().fault
        assert shared_ur.wait_for(lambda: "servoStop" in shared_ur.command_names(), 1.0)
        assert not arm._streamer.active
