"""Fault injection on ur5e-rtde: each fault ends in a stopped arm within one control period (0.1 s)
and a fault reason naming it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from grasptune_sdk.errors import HardwareError
from grasptune_sdk.geometry import translation
from grasptune_sdk.testing.rtde_server import FakeURController
from grasptune_plugins.arms.ur_servo import ServoLimits

PERIOD_S = 0.1
_CHILD_ENV = "GRASPTUNE_UR_FAULT_CHILD"  # set only in the child process of test_connection_dropped
FAST = ServoLimits(speed_m_s=0.05, accel_m_s2=0.5)


def start_servoing(arm):
    """Stream toward a far-enough target that the arm is still moving when the fault hits."""
    arm.servo_tcp(arm.state().tcp_pose_base @ translation(0.01, 0.0, 0.0))
    arm.sync()
    arm.sync()
    assert arm._streamer.active


def assert_stopped_after(ur, t_fault_s):
    """servoStop arrived within one period of the fault (fake controller's clock), and no servoL after it."""
    ur.wait_for(lambda: any(c.name == "servoStop" and c.time_s >= t_fault_s for c in ur.commands()), 1.0)
    time.sleep(2 * PERIOD_S)  # anything streamed after the stop would show up by now
    names = [(c.name, c.time_s) for c in ur.commands() if c.time_s >= t_fault_s]
    stops = [t for n, t in names if n == "servoStop"]
    assert stops, f"no servoStop after the fault; got {[n for n, _ in names][:10]}"
    assert stops[0] - t_fault_s <= PERIOD_S
    assert not [n for n, t in names if n == "servoL" and t > stops[0]]


def wait_fault(arm, timeout_s=PERIOD_S):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if arm._fault:
            return arm._fault
        time.sleep(0.002)
    return arm._fault


def test_protective_stop_while_servoing(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(limits=FAST)
    start_servoing(arm)
    t_fault = ur.protective_stop(stop_program=False)  # script keeps running: every command would be seen
    assert "protective stop" in (wait_fault(arm) or "")
    assert_stopped_after(ur, t_fault)
    assert "protective stop" in arm.state().fault
    with pytest.raises(HardwareError, match="protective stop"):
        arm.servo_tcp(arm.state().tcp_pose_base)


def test_protective_stop_that_ends_the_script_is_named_as_such(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(limits=FAST)
    start_servoing(arm)
    ur.protective_stop()  # as on a real controller: the control script stops too
    assert "protective stop" in (wait_fault(arm) or "")
    assert not arm._streamer.active


class _StopBeforeServoL:
    """The control interface, except that its next ``servoL`` lands just after a protective stop.

    This is the race CI once hit: the streamer's check passed, then the script stopped, and ``servoL`` was
    refused before either interface reported why. The fault must still name the protective stop.
    """

    def __init__(self, ctrl, ur):
        self._ctrl, self._ur, self.refused = ctrl, ur, 0

    def servoL(self, *args):
        if not self.refused:
            self._ur.protective_stop()
            self.refused += 1
            return False
        return self._ctrl.servoL(*args)

    def __getattr__(self, name):
        return getattr(self._ctrl, name)


def test_a_refused_servoL_names_the_protective_stop_behind_it(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(limits=FAST)
    start_servoing(arm)
    real = arm._ctrl
    arm._ctrl = _StopBeforeServoL(real, ur)
    try:
        fault = wait_fault(arm, 1.0) or ""
    finally:
        arm._ctrl = real
    assert "servoL failed" in fault and "protective stop" in fault, fault
    assert not arm._streamer.active


@pytest.mark.parametrize("state, reason", [
    ({"robot_mode": 5}, "robot mode 5 IDLE"),
    ({"safety_mode": 5}, "safety mode 5 SAFEGUARD_STOP"),
    ({"speed_scaling": 0.0}, "speed scaling is 0"),
    ({"runtime_state": 1}, "control script not running"),
])
def test_controller_state_faults(shared_ur, make_arm, state, reason):
    ur = shared_ur
    arm = make_arm(limits=FAST)
    start_servoing(arm)
    t_fault = ur.set_state(**state)
    assert reason in (wait_fault(arm) or "")
    if "runtime_state" not in state:  # with the script stopped nothing can arrive anyway
        assert_stopped_after(ur, t_fault)
    assert reason in arm.state().fault


def test_stale_timestamps(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(limits=FAST, stale_after_s=0.04)
    start_servoing(arm)
    t_fault = ur.freeze_timestamp()
    assert "stale robot data" in (wait_fault(arm) or "")
    assert_stopped_after(ur, t_fault)


def test_stalled_control_loop_stops_streaming(shared_ur, make_arm):
    ur = shared_ur
    arm = make_arm(limits=FAST)
    start_servoing(arm)
    t_stall = ur.now_s() + arm._streamer.heartbeat_timeout_s  # 3 periods after the last sync()
    assert "control loop stalled" in (wait_fault(arm, 2.0) or "")
    assert_stopped_after(ur, t_stall)


def test_connection_dropped():
    """A dropped link faults the arm, names the link, and stop/close stay bounded.

    The scenario runs in a child pytest process (``test_connection_dropped_in_child``). ur_rtde 1.6.5 can die of
    a segmentation fault inside ``servoL`` while its own receive thread tears the dropped link down: seen once
    in about 25 full CI runs, in the vendor library, after our ``_live_fault`` check had passed, and never in
    35 reruns of this test alone. In-process, that crash ended the whole test run with no report. In a child,
    it is retried once with a warning, and a second crash fails this test with the child's output.
    """
    pytest.importorskip("rtde_control")
    node = f"{Path(__file__).resolve()}::test_connection_dropped_in_child"
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", node]
    env = {**os.environ, _CHILD_ENV: "1"}
    for attempt in (1, 2):
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120,
                              cwd=Path(__file__).resolve().parents[2])
        if proc.returncode != -signal.SIGSEGV:
            break
        warnings.warn(f"ur_rtde crashed (SIGSEGV) in the dropped-link scenario, attempt {attempt} of 2", stacklevel=1)
    report = (proc.stdout + proc.stderr)[-4000:]
    assert proc.returncode == 0, f"child pytest exited {proc.returncode}:\n{report}"
    assert "1 passed" in proc.stdout, f"the child did not run the scenario:\n{report}"


@pytest.mark.skipif(os.environ.get(_CHILD_ENV) != "1",
                    reason="runs in its own process, started by test_connection_dropped")
def test_connection_dropped_in_child(ur, make_arm_fresh):
    arm = make_arm_fresh(limits=FAST)
    start_servoing(arm)
    ur.drop_connections()
    # under load the servo thread may notice first ("servoL failed: Timeout connecting ..." or "... Connection
    # reset by peer"): every wording names the link
    assert "connect" in (wait_fault(arm) or "").lower()
    assert not arm._streamer.active
    assert "connect" in arm.state().fault.lower()
    with pytest.raises(HardwareError, match="(?i)connect"):
        arm.servo_tcp(arm.state().tcp_pose_base)
    t0 = time.monotonic()
    arm.stop()  # must not call into ur_rtde (its stop commands hang once the link is gone)
    assert time.monotonic() - t0 < 0.05
    t0 = time.monotonic()
    arm.close()
    assert time.monotonic() - t0 < 3.0


def test_silent_server_at_connect_is_bounded():
    pytest.importorskip("rtde_control")
    from grasptune_plugins.arms.ur5e_rtde import UR5eRTDEArm

    with FakeURController(silent=True, lifetime_s=30.0) as silent:
        t0 = time.monotonic()
        with pytest.raises(HardwareError, match="did not answer"):
            UR5eRTDEArm(silent.host, connect_timeout_s=0.3)
        assert time.monotonic() - t0 < 1.0


def test_nothing_listening_fails_fast():
    pytest.importorskip("rtde_control")
    from grasptune_plugins.arms.ur5e_rtde import UR5eRTDEArm

    t0 = time.monotonic()
    with pytest.raises(HardwareError, match="cannot connect"):
        UR5eRTDEArm("127.0.0.1", connect_timeout_s=0.3) if _port_closed("127.0.0.1") else pytest.skip("30004 in use")
    assert time.monotonic() - t0 < 1.0


def _port_closed(host: str) -> bool:
    import socket

    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex((host, 30004)) != 0
