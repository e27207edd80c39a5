"""The UR dashboard server (port 29999) as ur_rtde's DashboardClient and RTDEControlInterface use it.

ASCII, one command per ``\\n``-terminated line, one reply line each, a greeting on connect. ur_rtde
compares some replies literally (``stop`` -> ``Stopped``, unlock -> ``Protective stop releasing``).
"""

from __future__ import annotations

import socket
import threading

from .fake_ur_robot import FakeURRobot

ROBOT_MODES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING", 3: "POWER_OFF",
               4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING", 8: "UPDATING_FIRMWARE"}
SAFETY_MODES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY", 5: "SAFEGUARD_STOP",
                6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP", 8: "VIOLATION", 9: "FAULT"}
GREETING = "Connected: Universal Robots Dashboard Server"


class DashboardSession:
    """Answers one dashboard client until it disconnects or the server stops."""

    def __init__(self, conn: socket.socket, robot: FakeURRobot, stop: threading.Event) -> None:
        self.conn, self.robot, self.stop = conn, robot, stop
        self.commands: list[str] = []

    def run(self) -> None:
        self.conn.sendall((GREETING + "\n").encode())
        self.conn.settimeout(0.2)
        buf = b""
        while not self.stop.is_set():
            try:
                chunk = self.conn.recv(4096)
            except socket.timeout:
                continue
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                reply = self.reply(line.decode("ascii", "replace").strip())
                self.conn.sendall((reply + "\n").encode())

    def reply(self, cmd: str) -> str:
        self.robot.events.append(f"dashboard: {cmd}")
        r = self.robot
        running = r.program_running
        fixed = {
            "PolyscopeVersion": "URSoftware 5.15.0.0 (Jan 01 2024)",
            "get serial number": "20235500001",
            "get robot model": "UR5",
            "is in remote control": "true",
            "running": f"Program running: {'true' if running else 'false'}",
            "programState": f"{'PLAYING' if running else 'STOPPED'} <unnamed>",
            "robotmode": f"Robotmode: {ROBOT_MODES.get(int(r.get('robot_mode')), 'UNKNOWN')}",
            "safetymode": f"Safetymode: {SAFETY_MODES.get(int(r.get('safety_mode')), 'UNKNOWN')}",
            "safetystatus": f"Safetystatus: {SAFETY_MODES.get(int(r.get('safety_mode')), 'UNKNOWN')}",
            "stop": "Stopped",
            "close safety popup": "closing safety popup",
            "power on": "Powering on",
            "brake release": "Brake releasing",
        }
        if cmd in fixed:
            return fixed[cmd]
        if cmd == "unlock protective stop":
            r.set(safety_mode=1, safety_status_bits=1)
            return "Protective stop releasing"
        if cmd.startswith("popup") or cmd == "close popup":
            return "showing popup" if cmd.startswith("popup") else "closing popup"
        return f"could not understand: '{cmd}'"
