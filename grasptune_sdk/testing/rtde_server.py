"""A loopback UR controller for ur_rtde, in a child process, with fault injection.

ur_rtde (1.6.5) holds the GIL while it blocks in native code, so a server sharing its process
would deadlock; :class:`FakeURController` therefore runs :class:`~.ur_services.URControllerServer`
in a child Python process and talks to it over the child's stdin/stdout (one JSON line each way).
The child exits when the parent closes it, when the parent dies (stdin EOF) or after
``lifetime_s``. It binds RTDE 30004, dashboard 29999 and script 30003 on its own 127.x.y.z.

    with FakeURController() as ur:
        r = rtde_receive.RTDEReceiveInterface(ur.host)
        ur.protective_stop()
        assert r.isProtectiveStopped()

Faults: :meth:`drop_connections` (the robot disappears), :meth:`protective_stop`,
:meth:`freeze_timestamp` (stale data), ``silent=True`` (accepts and never answers), and
:meth:`set_state` for robot mode, safety mode, runtime state or speed scaling.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
from dataclasses import asdict
from typing import Any, Callable

from .fake_ur_robot import CommandRecord

_START_TIMEOUT_S = 20.0


class FakeURController:
    """Proxy to a fake UR controller process; ``host`` is the loopback address it serves."""

    def __init__(self, host: str | None = None, *, silent: bool = False, stream_hz: float = 250.0,
                 lifetime_s: float = 300.0) -> None:
        argv = [sys.executable, "-m", __name__, "--stream-hz", str(stream_hz), "--lifetime-s", str(lifetime_s)]
        if host:
            argv += ["--host", host]
        if silent:
            argv.append("--silent")
        self._proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self._lock = threading.Lock()
        self._closed = False
        hello = self._read_line(_START_TIMEOUT_S)
        self.host: str = hello["host"]

    def _read_line(self, timeout_s: float) -> dict[str, Any]:
        result: list[str] = []
        reader = threading.Thread(target=lambda: result.append(self._proc.stdout.readline()), daemon=True)
        reader.start()
        reader.join(timeout_s)
        if not result or not result[0]:
            self._proc.kill()
            raise RuntimeError("fake UR controller process did not answer")
        return json.loads(result[0])

    def _call(self, op: str, **args: Any) -> Any:
        with self._lock:
            if self._closed:
                raise RuntimeError("fake UR controller is closed")
            self._proc.stdin.write(json.dumps({"op": op, "args": args}) + "\n")
            self._proc.stdin.flush()
            reply = self._read_line(10.0)
        if "error" in reply:
            raise RuntimeError(reply["error"])
        return reply["ok"]

    # ---------------------------------------------------------------- queries
    def commands(self) -> list[CommandRecord]:
        """Every command received so far, in order (see :class:`CommandRecord`)."""
        return [CommandRecord(**{**c, "doubles": tuple(c["doubles"]), "ints": tuple(c["ints"])})
                for c in self._call("commands")]

    def command_names(self) -> list[str]:
        return [c.name for c in self.commands()]

    def events(self) -> list[str]:
        """Fault and dashboard events (``"protective stop"``, ``"dashboard: stop"``, ...)."""
        return self._call("events")

    def scripts(self) -> list[str]:
        """Every URScript program uploaded on port 30003."""
        return self._call("scripts")

    def now_s(self) -> float:
        """The fake controller's clock (the ``time_s`` of :class:`CommandRecord` and ``timestamp``)."""
        return self._call("now_s")

    def clear_records(self) -> None:
        """Forget recorded commands and events."""
        self._call("clear_records")

    def reset_faults(self) -> None:
        """Healthy robot again: modes 7/1, no stop bits, speed scaling 1, timestamp live."""
        self._call("reset_faults")

    def get_state(self, name: str) -> Any:
        """Current value of one RTDE output variable, e.g. ``"actual_TCP_pose"``."""
        return self._call("get", name=name)

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float = 2.0, poll_s: float = 0.005) -> bool:
        """Poll ``predicate()`` until true or ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(poll_s)
        return bool(predicate())

    # ---------------------------------------------------------------- faults
    # Each fault returns the fake's clock at injection, to time the reaction against CommandRecord.time_s.
    def set_state(self, **values: Any) -> float:
        """Overwrite output variables, e.g. ``set_state(robot_mode=5)``, ``set_state(speed_scaling=0.0)``."""
        return self._call("set", values=values)

    def protective_stop(self, stop_program: bool = True) -> float:
        return self._call("protective_stop", stop_program=stop_program)

    def freeze_timestamp(self, frozen: bool = True) -> float:
        return self._call("freeze_timestamp", frozen=frozen)

    def drop_connections(self, refuse_new: bool = True) -> float:
        return self._call("drop_connections", refuse_new=refuse_new)

    # ---------------------------------------------------------------- lifecycle
    def close(self) -> None:
        """Stop the child process (safe twice)."""
        if self._closed:
            return
        try:
            self._call("close")
        except (RuntimeError, OSError, ValueError):
            pass
        self._closed = True
        try:
            self._proc.stdin.close()
            self._proc.wait(timeout=3.0)
        except (OSError, subprocess.TimeoutExpired):
            self._proc.kill()
            self._proc.wait(timeout=3.0)
        if self._proc.stdout:
            self._proc.stdout.close()

    def __enter__(self) -> "FakeURController":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _serve(args: argparse.Namespace) -> None:
    from .ur_services import URControllerServer

    server = URControllerServer(args.host, silent=args.silent, stream_hz=args.stream_hz, lifetime_s=args.lifetime_s)
    robot = server.robot
    ops: dict[str, Callable[..., Any]] = {
        "commands": lambda: [asdict(c) for c in list(robot.commands)],
        "events": lambda: list(robot.events),
        "scripts": lambda: list(robot.scripts),
        "get": lambda name: robot.get(name),
        "set": lambda values: robot.set(**values),
        "protective_stop": robot.protective_stop,
        "freeze_timestamp": robot.freeze_timestamp,
        "drop_connections": lambda refuse_new: (server.drop_connections(refuse_new), robot.now_s())[1],
        "now_s": robot.now_s,
        "clear_records": robot.clear_records,
        "reset_faults": robot.reset_faults,
        "close": server.close,
    }
    print(json.dumps({"host": server.host}), flush=True)
    timer = threading.Timer(args.lifetime_s, server.close)
    timer.daemon = True
    timer.start()
    for line in sys.stdin:  # EOF: the parent is gone
        req = json.loads(line)
        try:
            out = {"ok": ops[req["op"]](**req["args"])}
        except Exception as exc:  # reported to the parent, which raises it
            out = {"error": repr(exc)}
        print(json.dumps(out), flush=True)
        if req["op"] == "close":
            break
    server.close()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host")
    parser.add_argument("--silent", action="store_true")
    parser.add_argument("--stream-hz", type=float, default=250.0)
    parser.add_argument("--lifetime-s", type=float, default=300.0)
    _serve(parser.parse_args())
