"""``grasptune run`` on the loopback cell (fake UR controller, Robotiq URCap, xensesdk, pyrealsense2).

The dry run must read every device and log ticks while the robot receives no motion command; a real run
must execute, log ticks and append one operator-confirmed line to the trial log.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from grasptune_sdk.geometry import pose_from_ur, translation
from grasptune_sdk.testing.fake_pyrealsense2 import FakeRealSense
from grasptune_sdk.testing.fake_xensesdk import FakeXenseBus
from grasptune_sdk.testing.robotiq_server import FakeRobotiq
from grasptune_sdk.trial_log import TrialLog
from grasptune_plugins.hw_run import run

MOTION = {"moveL", "moveJ", "servoL", "servoJ", "speedL", "speedJ"}
LEFT, RIGHT = "OG000018", "OG000019"
# the fake arm's setpoint may move fast, so a full run takes seconds instead of half a minute
FAST_ARM = ["--arm-opt", 'limits={"speed_m_s": 0.1, "accel_m_s2": 1.0}']
# a loaded machine (load 5-6 on 2 cores here) stalls the fake controller's process by up to half a second,
# past the 0.05 s staleness limit and the 5 Hz watchdog, which then (correctly) stop the run; those limits
# are tested in test_ur5e_faults.py, not here
TOLERANT_ARM = ["--arm-opt", "stale_after_s=2.0", "--arm-opt", "watchdog_hz=null"]


def invoke(*args: str, input: str | None = None):
    app = typer.Typer()
    app.command()(run)
    return CliRunner().invoke(app, list(args), input=input)


def ticks_of(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def _sensors(tmp_path_factory):
    """One fake Xense pair, RealSense and no-load baseline per module (capturing one takes seconds here)."""
    bus = FakeXenseBus()
    left, right = bus.attach(LEFT, cam_id=0, fps=30.0), bus.attach(RIGHT, cam_id=2, fps=30.0)
    cams = FakeRealSense()
    cams.attach("555", lambda t: np.full((480, 640), 300, np.uint16))
    baseline = tmp_path_factory.mktemp("xense") / "b.npz"
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(sys.modules, "xensesdk", bus.module())
        from grasptune_plugins.tactile.xense import XenseTactile
        from grasptune_plugins.tactile.xense_calibrate import capture_baseline

        with XenseTactile(LEFT, RIGHT, baseline=None) as t:
            capture_baseline(t, n_frames=6, period_s=0.03).save(baseline)
    return bus, cams, left, right, baseline


@pytest.fixture
def cell(shared_ur, _sensors, tmp_path, monkeypatch):
    """Fake sensors and gripper beside ``shared_ur``; returns what a test needs to drive and inspect them."""
    bus, cams, left, right, baseline = _sensors
    for device in (left, right):
        device.release_all()
    monkeypatch.setitem(sys.modules, "xensesdk", bus.module())
    monkeypatch.setitem(sys.modules, "pyrealsense2", cams.module())
    pose = pose_from_ur(shared_ur.get_state("actual_TCP_pose")) @ translation(0.0, 0.0, 0.05)
    (tmp_path / "p.json").write_text(json.dumps({"pose": pose.tolist(), "width_m": 0.04, "source": "graspnet"}))
    with FakeRobotiq(host=shared_ur.host, port=0, object_count=150) as gripper:
        devices = ["--robot-ip", shared_ur.host, *TOLERANT_ARM, "--left", LEFT, "--right", RIGHT,
                   "--baseline", str(baseline), "--camera-serial", "555",
                   "--trial-log", str(tmp_path / "trials.jsonl"), "--log", str(tmp_path / "ticks.jsonl")]
        yield {"ur": shared_ur, "gripper": gripper, "left": left, "right": right, "dir": tmp_path, "devices": devices,
               "args": [*devices, "--gripper-port", str(gripper.port)],
               "proposal": ["--proposal", str(tmp_path / "p.json")]}


def test_refuses_to_move_without_yes(tmp_path):
    result = invoke("--proposal", str(tmp_path / "p.json"), "--robot-ip", "127.0.0.1", "--category", "apple",
                    "--trial-log", str(tmp_path / "t.jsonl"))
    assert result.exit_code == 2 and "--yes" in result.stderr and "--dry-run" in result.stderr
    assert not (tmp_path / "t.jsonl").exists()


@pytest.mark.parametrize("args, says", [
    (["--yes", "--category", "apple", "--input", "gg.npy"], "--generator"),
    (["--yes", "--proposal", "p.json"], "--category"),
    (["--yes", "--category", "apple"], "no proposal"),
    (["--yes", "--category", "apple", "--proposal", "p.json", "--outcome", "maybe"], "held or dropped"),
    (["--dry-run", "--gripper-opt", "bogus=1", "--robot-ip", "127.0.0.1"], "--gripper-opt"),
    (["--dry-run", "--gripper", "jodell"], "--gripper-port"),
    (["--dry-run", "--arm", "no-such-arm"], "no arm named 'no-such-arm'"),
])
def test_usage_errors_name_the_option(args, says, tmp_path):
    result = invoke(*args, "--trial-log", str(tmp_path / "t.jsonl"))
    assert result.exit_code in (1, 2), result.output
    assert says in result.stderr and "Traceback" not in result.output
    assert not (tmp_path / "t.jsonl").exists()


def test_dry_run_reads_every_device_logs_ticks_and_moves_nothing(cell):
    cell["left"].press(row=350, col=200, radius_px=40, amplitude=80)  # one finger touching: no final closure
    result = invoke(*cell["args"], *cell["proposal"], "--controller", "scripted", "--dry-run", "--ticks", "4")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["dry_run"] is True and doc["ticks"] == 4 and doc["aborted"] is None
    lines = ticks_of(cell["dir"] / "ticks.jsonl")
    ticks = [t for t in lines if t["event"] == "tick"]
    assert lines[0]["event"] == "episode_start" and [t["step"] for t in ticks] == [0, 1, 2, 3]
    for t in ticks:
        assert t["dry_run"] is True and t["sent"] is False
        assert t["contact"]["area_left_px"] > 0 and t["contact"]["area_right_px"] == 0
        assert t["contact"]["balance"] == pytest.approx(1.0)
        assert t["contact"]["peak_left_m"] > t["contact"]["peak_right_m"]
        assert {"tactile_s", "depth_s", "preprocess_s", "policy_s", "command_s", "sync_s"} <= set(t["latency_s"])
        assert len(t["action"]) == 4 and len(t["sent_delta"]) == 4 and isinstance(t["clip_reasons"], list)
    # the scripted controller reacted to the one-sided contact, yet nothing reached the robot or the gripper
    assert any(np.abs(t["sent_delta"]).sum() > 0 for t in ticks)
    assert doc["blocked_commands"]["servo_tcp"] >= 4 and doc["blocked_commands"]["command_fingers"] >= 1
    assert not MOTION & set(cell["ur"].command_names()), cell["ur"].command_names()
    assert not [line for line in cell["gripper"].lines if line.startswith("SET")]
    assert not (cell["dir"] / "trials.jsonl").exists()


def test_dry_run_converts_a_generator_output_with_the_hand_eye_pose(cell):
    """Also: any registered gripper through the same path (a Jodell on a Modbus pty), and none written to."""
    from grasptune_sdk.testing.modbus_pty import FakeJodellModel, ModbusPtySlave
    from grasptune_plugins.cameras.realsense import HandEye
    from grasptune_plugins.grippers.jodell import JodellGripper
    from grasptune_plugins.hw_run_cell import hardware_registry

    T_tcp_cam = translation(0.0, 0.05, -0.1)
    np.save(cell["dir"] / "T.npy", T_tcp_cam)
    approach, closing = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    R = np.column_stack([approach, closing, np.cross(approach, closing)]).reshape(9)
    # the best-scored grasp is wider than the Jodell's 50 mm default stroke: the adapter clips it to the stroke
    rows = np.stack([np.concatenate([[s, w, 0.02, 0.02], R, [0.01 * i, 0.0, 0.3], [-1.0]])
                     for i, (s, w) in enumerate([(0.5, 0.03), (0.9, 0.07), (0.7, 0.04)])])
    np.save(cell["dir"] / "gg.npy", rows)
    with ModbusPtySlave(FakeJodellModel()) as bus:
        result = invoke(*cell["devices"], "--gripper", "jodell", "--gripper-port", bus.path, "--hand-eye",
                        str(cell["dir"] / "T.npy"), "--generator", "graspnet", "--input", str(cell["dir"] / "gg.npy"),
                        "--controller", "raw", "--dry-run", "--ticks", "1")
        assert result.exit_code == 0, result.output
        assert bus.requests and not [f for f in bus.requests if f[1] in (0x05, 0x06, 0x0F, 0x10)]  # reads only
        with JodellGripper(bus.path, activate=False) as jodell:
            spec = jodell.spec
    doc = json.loads(result.stdout)
    tcp = pose_from_ur(cell["ur"].get_state("actual_TCP_pose"))
    T_base_cam = HandEye.load(cell["dir"] / "T.npy").camera_pose_base(tcp)
    converted = hardware_registry().make("proposal", "graspnet", {"gripper": spec}).from_file(
        str(cell["dir"] / "gg.npy"), camera_pose=T_base_cam)
    fits = [p for p in converted if p.width_m <= spec.max_opening_m]
    best = max(fits, key=lambda p: p.score)
    assert doc["devices"]["gripper"] == "jodell" and doc["generator"] == "graspnet"
    assert (doc["n_proposals"], doc["n_admitted"]) == (len(converted), len(fits)) == (3, 3)
    assert np.allclose(doc["proposal"]["pose"], best.pose, atol=1e-6) and doc["proposal"]["score"] == pytest.approx(0.9)
    assert doc["proposal"]["width_m"] == pytest.approx(spec.max_opening_m)
    assert doc["ticks"] == 1  # raw does not refine, but a dry run still observes a tick


def test_run_with_outcome_flag_appends_one_trial_line(cell):
    for side in ("left", "right"):  # bilateral but shallow (0.4 mm peak): strict readiness after two ticks
        cell[side].press(row=350, col=200, radius_px=40, amplitude=40)
    result = invoke(*cell["args"], *cell["proposal"], *FAST_ARM, "--controller", "scripted", "--category", "apple",
                    "--trial-id", "t1", "--outcome", "held", "--note", "clean lift", "--yes")
    assert result.exit_code == 0, result.output
    (rec,) = TrialLog(cell["dir"] / "trials.jsonl").records()
    assert json.loads(result.stdout)["trial_id"] == rec.trial_id == "t1"
    assert (rec.controller, rec.category, rec.generator, rec.stable_hold, rec.note) == ("scripted", "apple", "graspnet",
                                                                                        True, "clean lift")
    assert rec.admitted and rec.confirmed_by == "flag" and rec.phase == "done", rec.reason
    assert rec.judge_stable_hold is not None
    assert rec.refinement_steps >= 1 and rec.final_close_trigger == "strict"
    lines = ticks_of(cell["dir"] / "ticks.jsonl")
    ticks = [t for t in lines if t["event"] == "tick"]
    assert len(ticks) == rec.refinement_steps and all(t["sent"] for t in ticks) and lines[-1]["event"] == "episode_end"
    names = cell["ur"].command_names()
    assert "moveL" in names and "servoL" in names
    assert cell["gripper"].requested == 230  # final closure commanded fully closed


def test_operator_answer_overrides_the_judge(cell):
    for side in ("left", "right"):
        cell[side].press(row=350, col=200, radius_px=40, amplitude=40)
    result = invoke(*cell["args"], *cell["proposal"], *FAST_ARM, "--controller", "scripted", "--category", "pear",
                    "--yes", input="maybe\nn\nslid out during the hold\n")
    assert result.exit_code == 0, result.output
    assert "Stable hold for 3 s? [y/n]" in result.stderr and "answer y or n" in result.stderr
    (rec,) = TrialLog(cell["dir"] / "trials.jsonl").records()
    assert rec.judge_stable_hold is True  # the fingers stopped on the fake object ...
    assert rec.stable_hold is False and rec.note == "slid out during the hold" and rec.confirmed_by == "operator"


def test_a_proposal_wider_than_the_gripper_is_logged_unadmitted_and_not_executed(cell):
    wide = json.loads((cell["dir"] / "p.json").read_text()) | {"width_m": 0.1}  # the 2F-85 opens 85 mm
    (cell["dir"] / "wide.json").write_text(json.dumps(wide))
    result = invoke(*cell["args"], "--proposal", str(cell["dir"] / "wide.json"), "--controller", "raw",
                    "--category", "plum", "--yes")
    assert result.exit_code == 1 and "no admitted proposal" in result.stderr
    (rec,) = TrialLog(cell["dir"] / "trials.jsonl").records()
    assert not rec.admitted and not rec.stable_hold and (rec.n_proposals, rec.n_admitted) == (1, 0)
    assert json.loads(result.stdout)["trial_id"] == rec.trial_id
    assert not MOTION & set(cell["ur"].command_names())


@pytest.mark.slow
def test_stdout_is_one_json_document_from_the_real_entry_point(cell):
    """In a child process, so that ur_rtde's C++ output (file descriptor 1) would show if it leaked."""
    import subprocess

    child = ("import sys, numpy as np\n"
             "from grasptune_sdk.testing.fake_xensesdk import FakeXenseBus\n"
             "from grasptune_sdk.testing.fake_pyrealsense2 import FakeRealSense\n"
             f"bus = FakeXenseBus(); bus.attach({LEFT!r}, cam_id=0); bus.attach({RIGHT!r}, cam_id=2)\n"
             "cams = FakeRealSense(); cams.attach('555', lambda t: np.full((480, 640), 300, np.uint16))\n"
             "sys.modules['xensesdk'] = bus.module(); sys.modules['pyrealsense2'] = cams.module()\n"
             "from grasptune_cli.main import main\n"
             "sys.argv = ['grasptune', 'run', *sys.argv[1:]]\n"
             "main()\n")
    proc = subprocess.run([sys.executable, "-c", child, *cell["args"], "--dry-run", "--ticks", "2", "--controller",
                           "scripted"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.strip().splitlines()) == 1 and json.loads(proc.stdout)["ticks"] == 2
    assert "connected:" in proc.stderr


@pytest.mark.slow
def test_unanswered_prompt_logs_nothing(cell):
    result = invoke(*cell["args"], *cell["proposal"], *FAST_ARM, "--controller", "raw", "--category", "pear",
                    "--yes", input="")
    assert result.exit_code == 1 and "NOT logged" in result.stderr
    assert not (cell["dir"] / "trials.jsonl").exists()


@pytest.mark.slow
def test_learned_policy_at_the_paper_speed_limits(cell):
    result = invoke(*cell["args"], *cell["proposal"], "--controller", "grasptune", "--category", "apple",
                    "--outcome", "dropped", "--yes")
    assert result.exit_code == 0, result.output
    (rec,) = TrialLog(cell["dir"] / "trials.jsonl").records()
    assert rec.controller == "grasptune" and rec.stable_hold is False and rec.phase == "done"
    assert len([t for t in ticks_of(cell["dir"] / "ticks.jsonl") if t["event"] == "tick"]) == rec.refinement_steps


def test_example_observer_plugin_is_called_once_per_tick_in_run(cell, tmp_path, monkeypatch):
    from tests.test_observer_hooks import episodes, example_paths

    for path in reversed(example_paths(tmp_path)):
        monkeypatch.syspath_prepend(path)
    monkeypatch.setenv("GRASPTUNE_EXAMPLE_LOG", str(tmp_path / "events.jsonl"))
    for side in ("left", "right"):
        cell[side].press(row=350, col=200, radius_px=40, amplitude=40)
    result = invoke(*cell["args"], *cell["proposal"], *FAST_ARM, "--controller", "scripted", "--category", "apple",
                    "--outcome", "held", "--note", "", "--yes")
    assert result.exit_code == 0, result.output
    (rec,) = TrialLog(cell["dir"] / "trials.jsonl").records()
    (ep,) = episodes(tmp_path / "events.jsonl")
    logged = [t["step"] for t in ticks_of(cell["dir"] / "ticks.jsonl") if t["event"] == "tick"]
    assert [e["step"] for e in ep if e["event"] == "step"] == logged == list(range(rec.refinement_steps))
    assert ep[0]["tactile"] == "xense" and ep[-1] == {"event": "end", "stable_hold": rec.judge_stable_hold,
                                                      "refinement_steps": rec.refinement_steps}
    ticks = [e["tick"] for e in ep if e["event"] == "tick"]
    assert ticks == list(range(1, len(ticks) + 1)) and len(ticks) > rec.refinement_steps
