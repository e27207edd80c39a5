"""``grasptune hw check`` against the loopback fakes: reports state, moves nothing, exits 1 on faults."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
import typer
from typer.testing import CliRunner

from grasptune_sdk.testing.modbus_pty import FakeJodellModel, ModbusPtySlave
from grasptune_sdk.testing.robotiq_server import FakeRobotiq
from grasptune_sdk.testing.rtde_server import FakeURController
from grasptune_plugins import hardware


@pytest.fixture
def cli():
    app = typer.Typer()
    hardware.grasptune_add_commands(app=app)
    return lambda *args: CliRunner().invoke(app, list(args))


def test_arm_check_reports_state_through_receive_only(shared_ur, cli):
    scripts_before = len(shared_ur.scripts())
    result = cli("hw", "check", "--arm", "ur5e-rtde", "--robot-ip", shared_ur.host, "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["ok"] is True
    assert (doc["arm"]["robot_mode"], doc["arm"]["safety_mode"]) == (7, 1)
    assert doc["arm"]["tcp_pose"] == pytest.approx(shared_ur.get_state("actual_TCP_pose"), abs=1e-12)
    assert len(shared_ur.scripts()) == scripts_before and shared_ur.commands() == []  # nothing uploaded or sent


def test_json_mode_prints_exactly_one_document_on_stdout(shared_ur):
    proc = subprocess.run([sys.executable, "-m", "grasptune_plugins.hw_check", "hw", "check", "--arm", "ur5e-rtde",
                           "--robot-ip", shared_ur.host, "--json"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.strip().splitlines()) == 1
    assert json.loads(proc.stdout)["arm"]["robot_mode_name"] == "RUNNING"
    assert "arm ur5e-rtde: OK" in proc.stderr


def test_arm_fault_exits_nonzero_naming_it(shared_ur, cli):
    shared_ur.protective_stop()
    result = cli("hw", "check", "--arm", "ur5e-rtde", "--robot-ip", shared_ur.host, "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert doc["ok"] is False and "protective stop" in doc["arm"]["fault"]
    assert "FAULT" in result.stderr


def test_silent_controller_is_bounded(cli):
    pytest.importorskip("rtde_control")
    with FakeURController(silent=True, lifetime_s=30.0) as silent:
        t0 = time.monotonic()
        result = cli("hw", "check", "--arm", "ur5e-rtde", "--robot-ip", silent.host, "--timeout-s", "0.3")
        assert time.monotonic() - t0 < 2.0
    assert result.exit_code == 1 and "did not answer" in result.stderr


def test_grippers_are_read_not_activated(cli):
    with FakeRobotiq() as fake:
        result = cli("hw", "check", "--gripper", "robotiq", "--gripper-host", fake.host,
                     "--gripper-port", str(fake.port), "--json")
        assert result.exit_code == 0, result.output
        doc = json.loads(result.stdout)["gripper"]
        assert doc["active"] is False and doc["width_m"] > 0
        assert not [line for line in fake.lines if line.startswith("SET")]  # moved nothing
    model = FakeJodellModel()
    with ModbusPtySlave(model) as bus:
        result = cli("hw", "check", "--gripper", "jodell", "--serial-port", bus.path, "--json")
        assert result.exit_code == 0, result.output
        assert json.loads(result.stdout)["gripper"]["active"] is False
        assert model.holding[1000] == 0  # no command written
    result = cli("hw", "check", "--gripper", "robotiq", "--gripper-host", "127.0.0.1", "--gripper-port", "1")
    assert result.exit_code == 1 and "cannot connect" in result.stderr


def test_tactile_and_camera_checks(cli, monkeypatch):
    import numpy as np

    from grasptune_sdk.testing.fake_pyrealsense2 import FakeRealSense
    from grasptune_sdk.testing.fake_xensesdk import FakeXenseBus

    bus = FakeXenseBus()
    monkeypatch.setitem(sys.modules, "xensesdk", bus.module())
    result = cli("hw", "check", "--tactile", "xense", "--left", "OG000018", "--right", "OG000019")
    assert result.exit_code == 1 and "no Xense sensor found" in result.stderr
    bus.attach("OG000018", cam_id=0, fps=60.0)
    bus.attach("OG000019", cam_id=2, fps=60.0)
    cams = FakeRealSense()
    cams.attach("555", lambda t: np.full((480, 640), 350, np.uint16))
    monkeypatch.setitem(sys.modules, "pyrealsense2", cams.module())
    result = cli("hw", "check", "--tactile", "xense", "--left", "OG000018", "--right", "OG000019",
                 "--camera", "realsense", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["tactile"]["image_shape"] == [700, 400, 3] and doc["tactile"]["pair_skew_s"] < 0.05
    assert doc["camera"]["median_depth_m"] == pytest.approx(0.35) and doc["camera"]["serial"] == "555"


def test_usage_errors(cli):
    assert cli("hw", "check").exit_code == 2
    result = cli("hw", "check", "--arm", "ur5e-rtde")
    assert result.exit_code == 2 and "--robot-ip" in result.stderr


def test_plugin_registers_every_hardware_component():
    from grasptune_sdk.plugins import Registry

    registry = Registry()
    hardware.grasptune_register(registry=registry)
    names = {(c.kind, c.name) for c in registry.components()}
    assert names == {("arm", "ur5e-rtde"), ("gripper", "robotiq"), ("gripper", "jodell"), ("tactile", "xense"),
                     ("camera", "realsense")}
