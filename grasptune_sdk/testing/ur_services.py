"""The socket services of a fake UR controller, run in the current process.

RTDE (30004), the dashboard (29999) and the script port (30003) on one loopback address. ur_rtde
1.6.5 hard-codes 30004 and 30003, so instead of ephemeral ports each controller takes its own
address in 127.0.0.0/8 (all loopback on Linux). Tests of ur_rtde use
:class:`~grasptune_sdk.testing.rtde_server.FakeURController`, which runs these in a child process.
"""

from __future__ import annotations

import errno
import random
import select
import socket
import struct
import threading
import time

from . import rtde_wire as w
from .dashboard import DashboardSession
from .fake_ur_robot import FakeURRobot

RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORT = 30004, 29999, 30003


def _bind(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(8)
    sock.settimeout(0.1)
    return sock


def _bind_all(host: str | None, ports: tuple[int, ...]) -> tuple[str, list[socket.socket]]:
    """Bind every port on ``host``, or on the first free random 127.x.y.z address when host is None."""
    rng = random.Random()
    for _ in range(50):
        cand = host or f"127.{rng.randint(1, 254)}.{rng.randint(0, 255)}.{rng.randint(2, 254)}"
        socks: list[socket.socket] = []
        try:
            for port in ports:
                socks.append(_bind(cand, port))
            return cand, socks
        except OSError as exc:
            for s in socks:
                s.close()
            if host is not None or exc.errno != errno.EADDRINUSE:
                raise
    raise OSError("no free loopback address for a fake UR controller")


class URControllerServer:
    """RTDE + dashboard + script servers around one :class:`FakeURRobot` (``.robot``), in this process.

    Only for pure-Python clients: ur_rtde holds the GIL while it blocks, so it cannot talk to a server
    living in its own process; use :class:`FakeURController` (a child process) for ur_rtde.
    """

    def __init__(self, host: str | None = None, *, silent: bool = False, stream_hz: float = 250.0,
                 robot: FakeURRobot | None = None, lifetime_s: float = 600.0) -> None:
        self.robot = robot or FakeURRobot()
        self.silent = silent
        self.stream_hz = stream_hz
        self.host, socks = _bind_all(host, (RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORT))
        self._listeners = dict(zip(("rtde", "dashboard", "script"), socks))
        self._clients: list[socket.socket] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._deadline = time.monotonic() + lifetime_s  # a forgotten server still goes away
        self._threads = [threading.Thread(target=self._accept_loop, args=(k,), daemon=True, name=f"fake-ur-{k}")
                         for k in self._listeners]
        for t in self._threads:
            t.start()

    # ---------------------------------------------------------------- lifecycle and faults
    def __enter__(self) -> "URControllerServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop every service and close every socket (safe twice)."""
        self._stop.set()
        self.drop_connections()
        for t in self._threads:
            t.join(timeout=1.0)

    def drop_connections(self, refuse_new: bool = True) -> None:
        """The robot disappears: close every client socket, and (by default) stop listening."""
        with self._lock:
            if refuse_new:
                for s in self._listeners.values():
                    s.close()
            for c in self._clients:
                try:
                    c.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                c.close()
            self._clients.clear()
        if refuse_new:
            self._stop.set()

    def protective_stop(self, stop_program: bool = True) -> None:
        self.robot.protective_stop(stop_program=stop_program)

    def freeze_timestamp(self, frozen: bool = True) -> None:
        self.robot.freeze_timestamp(frozen)

    # ---------------------------------------------------------------- connection handling
    def _accept_loop(self, kind: str) -> None:
        listener = self._listeners[kind]
        while not self._stop.is_set() and time.monotonic() < self._deadline:
            try:
                conn, _ = listener.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._clients.append(conn)
            target = {"rtde": self._serve_rtde, "dashboard": self._serve_dashboard, "script": self._serve_script}[kind]
            if self.silent:
                target = self._serve_silent
            threading.Thread(target=self._guard, args=(target, conn), daemon=True).start()

    def _guard(self, target, conn: socket.socket) -> None:
        try:
            target(conn)
        except (OSError, ConnectionError):
            pass  # the client went away, or drop_connections closed the socket
        except Exception:  # a bug in the fake: say so loudly, the client only sees a dropped link
            import traceback

            traceback.print_exc()
        finally:
            with self._lock:
                if conn in self._clients:
                    self._clients.remove(conn)
            conn.close()

    def _serve_silent(self, conn: socket.socket) -> None:
        """Accept and read, never answer: what makes an unguarded ur_rtde constructor block forever."""
        conn.settimeout(0.2)
        while not self._stop.is_set():
            try:
                if not conn.recv(4096):
                    return
            except socket.timeout:
                continue

    def _serve_dashboard(self, conn: socket.socket) -> None:
        DashboardSession(conn, self.robot, self._stop).run()

    def _serve_script(self, conn: socket.socket) -> None:
        """Collect URScript; a program ending in ``end`` after a quiet 20 ms is complete and starts."""
        conn.settimeout(0.02)
        buf = b""
        while not self._stop.is_set():
            try:
                chunk = conn.recv(65536)
                if not chunk:
                    return
                buf += chunk
                continue
            except socket.timeout:
                pass
            text = buf.decode("utf-8", "replace")
            if text.rstrip().endswith("end") and "def " in text:
                self.robot.script_received(text)
                buf = b""

    def _serve_rtde(self, conn: socket.socket) -> None:
        session = _RTDESession(conn, self)
        session.run()


class _RTDESession:
    """One RTDE client: recipes, start/pause, and a sender thread streaming output packages."""

    def __init__(self, conn: socket.socket, server: URControllerServer) -> None:
        self.conn, self.server, self.robot = conn, server, server.robot
        self.outputs: w.Recipe | None = None
        self.output_hz = 125.0
        self.inputs: dict[int, w.Recipe] = {}
        self.owns_command_register = False  # the control client: the one the RTDE watchdog watches
        self.streaming = threading.Event()
        self.send_lock = threading.Lock()

    def send(self, ptype: int, payload: bytes) -> None:
        with self.send_lock:
            self.conn.sendall(w.packet(ptype, payload))

    def run(self) -> None:
        sender = threading.Thread(target=self._stream, daemon=True)
        sender.start()
        try:
            while not self.server._stop.is_set():
                period = self.robot.watchdog_period_s if self.owns_command_register else None
                ready, _, _ = select.select([self.conn], [], [], period or 0.2)
                if not ready:
                    if period is not None:
                        self.robot.input_silence()
                    continue
                ptype, payload = w.read_packet(self.conn)
                self._handle(ptype, payload)
        finally:
            self.streaming.clear()

    def _handle(self, ptype: int, payload: bytes) -> None:
        if ptype == w.REQUEST_PROTOCOL_VERSION:
            (version,) = struct.unpack(">H", payload[:2])
            self.send(ptype, struct.pack(">B", 1 if version in (1, 2) else 0))
        elif ptype == w.GET_URCONTROL_VERSION:
            self.send(ptype, struct.pack(">IIII", *self.robot.controller_version))
        elif ptype == w.CONTROL_PACKAGE_SETUP_OUTPUTS:
            (self.output_hz,) = struct.unpack(">d", payload[:8])
            self.outputs = self._recipe(1, w.split_names(payload[8:]))
            self.send(ptype, struct.pack(">B", 1) + self._types_reply(self.outputs))
        elif ptype == w.CONTROL_PACKAGE_SETUP_INPUTS:
            recipe = self._recipe(len(self.inputs) + 1, w.split_names(payload))
            self.inputs[recipe.recipe_id] = recipe
            self.owns_command_register |= "input_int_register_0" in recipe.names
            self.send(ptype, struct.pack(">B", recipe.recipe_id) + self._types_reply(recipe))
        elif ptype == w.CONTROL_PACKAGE_START:
            self.streaming.set()
            self.send(ptype, struct.pack(">B", 1))
        elif ptype == w.CONTROL_PACKAGE_PAUSE:
            self.streaming.clear()
            self.send(ptype, struct.pack(">B", 1))
        elif ptype == w.DATA_PACKAGE:
            recipe = self.inputs.get(payload[0])
            if recipe is not None:
                values = recipe.unpack(payload[1:])
                if self.robot.trace_inputs:
                    self.robot.events.append(f"U recipe {recipe.recipe_id} {recipe.names[:3]} {list(values.values())[:2]}")
                self.robot.on_input(values)

    @staticmethod
    def _recipe(recipe_id: int, names: tuple[str, ...]) -> w.Recipe:
        return w.Recipe(recipe_id, names, tuple(w.variable_type(n) or "NOT_FOUND" for n in names))

    @staticmethod
    def _types_reply(recipe: w.Recipe) -> bytes:
        return ",".join(recipe.types).encode("ascii")

    def _stream(self) -> None:
        while not self.server._stop.is_set():
            if not self.streaming.wait(0.1) or self.outputs is None or "NOT_FOUND" in self.outputs.types:
                continue
            period = 1.0 / max(1.0, min(self.output_hz, self.server.stream_hz))
            values = self.robot.snapshot(self.outputs.names)
            try:
                self.send(w.DATA_PACKAGE, struct.pack(">B", self.outputs.recipe_id) + self.outputs.pack(values))
            except OSError:
                return
            time.sleep(period)
