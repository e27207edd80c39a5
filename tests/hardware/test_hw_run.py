"""``grasptune run`` end to end on the loopback cell: every real backend, the lead's Refiner, one grasp."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from grasptune_sdk.geometry import pose_from_ur, translation
from grasptune_sdk.testing.fake_pyrealsense2 import FakeRealSense
from grasptune_sdk.testing.fake_xensesdk import FakeXenseBus
from grasptune_sdk.testing.robotiq_server import FakeRobotiq
from grasptune_plugins.hw_run import run


def test_run_refuses_to_move_without_yes(tmp_path):
    app = typer.Typer()
    app.command()(run)
    result = CliRunner().invoke(app, ["--proposal", str(tmp_path / "p.json"), "--robot-ip", "127.0.0.1",
                                      "--left", "a", "--right", "b"])
    assert result.exit_code == 2 and "--yes" in result.stderr


@pytest.mark.slow
def test_one_grasp_on_the_loopback_cell(ur, tmp_path, monkeypatch):
    bus = FakeXenseBus()
    bus.attach("OG000018", cam_id=0, fps=30.0)
    bus.attach("OG000019", cam_id=2, fps=30.0)
    cams = FakeRealSense()
    cams.attach("555", lambda t: np.full((480, 640), 300, np.uint16))
    monkeypatch.setitem(sys.modules, "xensesdk", bus.module())
    monkeypatch.setitem(sys.modules, "pyrealsense2", cams.module())
    from grasptune_plugins.tactile.xense import XenseTactile
    from grasptune_plugins.tactile.xense_calibrate import capture_baseline

    with XenseTactile("OG000018", "OG000019", baseline=None) as t:
        capture_baseline(t, n_frames=6, period_s=0.03).save(tmp_path / "b.npz")
    pose = pose_from_ur(ur.get_state("actual_TCP_pose")) @ translation(0.0, 0.0, 0.05)
    (tmp_path / "p.json").write_text(json.dumps({"pose": pose.tolist(), "width_m": 0.04}))
    app = typer.Typer()
    app.command()(run)
    with FakeRobotiq(host=ur.host, port=63352, object_count=150) as gripper:
        result = CliRunner().invoke(app, ["--proposal", str(tmp_path / "p.json"), "--robot-ip", ur.host,
                                          "--left", "OG000018", "--right", "OG000019", "--baseline",
                                          str(tmp_path / "b.npz"), "--policy", "scripted", "--yes"])
        assert result.exit_code == 0, result.output
        outcome = json.loads(result.stdout.strip().splitlines()[-1])
        assert outcome["phase"] == "done" and outcome["refinement_steps"] >= 1
        assert gripper.requested == 230  # final closure commanded fully closed
    names = ur.command_names()
    assert "moveL" in names and "servoL" in names and names.count("stopScript") == 1
