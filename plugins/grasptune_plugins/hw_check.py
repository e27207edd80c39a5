"""``grasptune hw check``: connect to each named device, report its state, disconnect. Moves nothing.

The arm is read through RTDE's receive interface only (no control script is uploaded); grippers are
polled without activation (activating a Robotiq cycles its fingers); the Xense pair and the RealSense
deliver one frame each. Exit status 1 when any device is unreachable or reports a fault. With
``--json`` exactly one JSON document goes to stdout; everything else, including what vendor C++
libraries print, goes to stderr.

    python -m grasptune_plugins.hw_check hw check --arm ur5e-rtde --robot-ip 192.168.1.10 --json
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from typing import Any, Callable, Iterator

import numpy as np
import typer

from grasptune_sdk.errors import GraspTuneError

Report = dict[str, Any]


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send file descriptor 1 (C++ ``std::cout`` included) and ``sys.stdout`` to stderr for a while."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def check_arm(robot_ip: str, timeout_s: float) -> Report:
    """Robot mode, safety mode and TCP pose exactly as ur_rtde returns them, plus the first fault."""
    from grasptune_plugins.arms.ur_connect import import_ur_rtde, probe_controller, release_interfaces
    from grasptune_plugins.arms.ur_faults import (RECEIVE_VARIABLES, ROBOT_MODES, RUNTIME_STATES, SAFETY_MODES,
                                                  StalenessMonitor, mode_name, receive_fault)

    rtde_receive, _ = import_ur_rtde()
    probe = probe_controller(robot_ip, timeout_s, control=False)
    try:
        recv = rtde_receive.RTDEReceiveInterface(robot_ip, -1.0, RECEIVE_VARIABLES)
    except RuntimeError as exc:
        raise GraspTuneError(f"RTDE receive interface at {robot_ip}: {exc}") from None
    try:
        staleness = StalenessMonitor(stale_after_s=0.05)
        staleness.update(recv.getTimestamp())
        time.sleep(0.08)  # long enough to see the 500 Hz timestamp move, or not
        fault = receive_fault(recv, staleness, robot_ip)
        robot_mode, safety_mode, runtime = recv.getRobotMode(), recv.getSafetyMode(), recv.getRuntimeState()
        report = {
            "name": "ur5e-rtde", "robot_ip": robot_ip, "ok": fault is None, "fault": fault,
            "controller_version": ".".join(map(str, probe.controller_version)),
            "robot_mode": robot_mode, "robot_mode_name": mode_name(ROBOT_MODES, robot_mode),
            "safety_mode": safety_mode, "safety_mode_name": mode_name(SAFETY_MODES, safety_mode),
            "tcp_pose": list(recv.getActualTCPPose()), "timestamp_s": recv.getTimestamp(),
            "runtime_state": runtime, "runtime_state_name": mode_name(RUNTIME_STATES, runtime),
            "speed_scaling": recv.getSpeedScalingCombined(),
        }
    finally:
        recv = release_interfaces(recv)[0]
    return report


def check_gripper(kind: str, *, host: str | None, port: int, serial_port: str | None, slave_id: int,
                  baudrate: int, timeout_s: float) -> Report:
    """Position, activation and fault, without activating (which would move the fingers)."""
    if kind == "robotiq":
        from grasptune_plugins.grippers.robotiq import RobotiqGripper

        if not host:
            raise GraspTuneError("--gripper robotiq needs --gripper-host (or --robot-ip)")
        gripper = RobotiqGripper(host, port, timeout_s=timeout_s, activate=False)
        where = f"{host}:{port}"
    else:
        from grasptune_plugins.grippers.jodell import JodellGripper

        if not serial_port:
            raise GraspTuneError("--gripper jodell needs --serial-port (e.g. /dev/ttyUSB0)")
        gripper = JodellGripper(serial_port, slave_id=slave_id, baudrate=baudrate, timeout_s=timeout_s, activate=False)
        where = f"{serial_port} slave {slave_id}"
    with gripper:
        active, s = gripper.is_active(), gripper.status()
    return {"name": kind, "at": where, "ok": s.fault is None, "fault": s.fault, "active": active,
            "width_m": s.width_m, "position_count": s.position_count, "object_detected": s.object_detected}


def check_tactile(left: str, right: str) -> Report:
    """One synchronised Difference pair: timestamps, their skew, image size and peak value."""
    from grasptune_plugins.tactile.xense import XenseTactile, parse_sensor_id

    with XenseTactile(parse_sensor_id(left), parse_sensor_id(right), baseline=None) as t:
        img_l, img_r, ts_l, ts_r = t.read_difference_pair()
    return {"name": "xense", "ok": True, "fault": None, "left": left, "right": right,
            "image_shape": list(img_l.shape), "timestamps_s": [ts_l, ts_r], "pair_skew_s": abs(ts_l - ts_r),
            "difference_max": [float(img_l.max()), float(img_r.max())]}


def check_camera(serial: str | None) -> Report:
    """One depth frame: size, intrinsics, fraction of pixels with a return and their median depth."""
    from grasptune_plugins.cameras.realsense import RealSenseCamera

    with RealSenseCamera(serial) as cam:
        f = cam.frame()
    valid = f.depth_m > 0
    return {"name": "realsense", "ok": bool(valid.any()), "fault": None if valid.any() else "no depth returns",
            "serial": cam.serial, "shape": list(f.depth_m.shape), "K": f.K.tolist(),
            "valid_fraction": float(valid.mean()), "median_depth_m": float(np.median(f.depth_m[valid])) if valid.any() else 0.0}


def _run(name: str, fn: Callable[[], Report]) -> Report:
    try:
        return fn()
    except GraspTuneError as exc:  # unreachable or refused: report, never a traceback
        return {"name": name, "ok": False, "fault": str(exc)}


def _describe(kind: str, r: Report) -> str:
    head = f"{kind} {r['name']}: {'OK' if r['ok'] else 'FAULT'}"
    if not r["ok"]:
        return f"{head}: {r['fault']}"
    if kind == "arm":
        return (f"{head}: robot mode {r['robot_mode']} {r['robot_mode_name']}, safety mode {r['safety_mode']} "
                f"{r['safety_mode_name']}, TCP pose {[round(v, 4) for v in r['tcp_pose']]}")
    if kind == "gripper":
        return f"{head}: {'active' if r['active'] else 'NOT activated'}, opening {r['width_m'] * 1e3:.1f} mm"
    if kind == "tactile":
        return f"{head}: images {r['image_shape']}, left/right skew {r['pair_skew_s'] * 1e3:.1f} ms"
    return f"{head}: {r['shape']}, {r['valid_fraction']:.0%} valid, median {r['median_depth_m']:.3f} m"


def add_hw_commands(app: typer.Typer) -> None:
    hw = typer.Typer(help="The real cell: check devices without moving anything.", no_args_is_help=True)

    @hw.command("check")
    def check(arm: str = typer.Option("", help="arm backend to check: ur5e-rtde"),
              robot_ip: str = typer.Option("", help="UR controller address"),
              gripper: str = typer.Option("", help="gripper to check: robotiq or jodell"),
              gripper_host: str = typer.Option("", help="Robotiq URCap host (default: --robot-ip)"),
              gripper_port: int = typer.Option(63352, help="Robotiq URCap port"),
              serial_port: str = typer.Option("", help="Jodell RS-485 device, e.g. /dev/ttyUSB0"),
              slave_id: int = typer.Option(9, help="Jodell Modbus slave id"),
              baudrate: int = typer.Option(115200, help="Jodell baud rate"),
              tactile: str = typer.Option("", help="tactile sensors to check: xense"),
              left: str = typer.Option("", help="left Xense serial or camera index"),
              right: str = typer.Option("", help="right Xense serial or camera index"),
              camera: str = typer.Option("", help="depth camera to check: realsense"),
              camera_serial: str = typer.Option("", help="RealSense serial (default: the only one)"),
              timeout_s: float = typer.Option(2.0, help="per-connection time limit, seconds"),
              as_json: bool = typer.Option(False, "--json", help="one JSON document on stdout")) -> None:
        """Connect to each named device, report its state, disconnect; exit 1 on any fault."""
        plan: list[tuple[str, str, Callable[[], Report]]] = []
        if arm:
            if arm != "ur5e-rtde" or not robot_ip:
                _usage("--arm ur5e-rtde needs --robot-ip" if arm == "ur5e-rtde" else f"unknown arm {arm!r}: ur5e-rtde")
            plan.append(("arm", arm, lambda: check_arm(robot_ip, timeout_s)))
        if gripper:
            if gripper not in ("robotiq", "jodell"):
                _usage(f"unknown gripper {gripper!r}: robotiq or jodell")
            plan.append(("gripper", gripper, lambda: check_gripper(
                gripper, host=gripper_host or robot_ip, port=gripper_port, serial_port=serial_port, slave_id=slave_id,
                baudrate=baudrate, timeout_s=min(timeout_s, 1.0))))
        if tactile:
            if tactile != "xense" or not (left and right):
                _usage("--tactile xense needs --left and --right" if tactile == "xense" else f"unknown tactile {tactile!r}")
            plan.append(("tactile", tactile, lambda: check_tactile(left, right)))
        if camera:
            if camera != "realsense":
                _usage(f"unknown camera {camera!r}: realsense")
            plan.append(("camera", camera, lambda: check_camera(camera_serial or None)))
        if not plan:
            _usage("name at least one device: --arm, --gripper, --tactile or --camera")
        with stdout_to_stderr() if as_json else contextlib.nullcontext():
            reports = {kind: _run(name, fn) for kind, name, fn in plan}
        ok = all(r["ok"] for r in reports.values())
        for kind, r in reports.items():
            typer.echo(_describe(kind, r), err=as_json or not r["ok"])
        if as_json:
            typer.echo(json.dumps({"ok": ok, **reports}))
        if not ok:
            raise typer.Exit(1)

    app.add_typer(hw, name="hw")


def _usage(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


if __name__ == "__main__":
    _app = typer.Typer(add_completion=False)
    add_hw_commands(_app)
    _app()
