"""A loopback Robotiq 2F-85 URCap socket (the ASCII protocol of port 63352), with fault injection.

Simulates activation, finger travel at a speed set by ``SPE`` and an optional object at
``object_count`` that stops the fingers when closing (``OBJ 2``). Faults: ``silent = True`` (reads,
never answers: a hung gripper), :meth:`drop_connections`, :meth:`set_fault`. Runs in this process on
127.0.0.1 and an ephemeral port; every request line is kept in ``lines``.
"""

from __future__ import annotations

import socket
import threading
import time


class FakeRobotiq:
    """``host``/``port`` to connect to; ``position``, ``requested`` and ``lines`` to inspect."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, activation_s: float = 0.05,
                 counts_per_s: float = 2000.0, object_count: int | None = None, lifetime_s: float = 120.0) -> None:
        self._listener = socket.create_server((host, port))
        self._listener.settimeout(0.1)
        self.host, self.port = self._listener.getsockname()[:2]
        self.activation_s, self.counts_per_s, self.object_count = activation_s, counts_per_s, object_count
        self.silent = False
        self.lines: list[str] = []
        self._vars = {"ACT": 0, "GTO": 0, "ATR": 0, "ADR": 0, "POS": 0, "SPE": 255, "FOR": 150, "STA": 0,
                      "PRE": 0, "OBJ": 3, "FLT": 0}
        self.position = 0.0
        self._activated_at: float | None = None
        self._last = time.monotonic()
        self._lock = threading.Lock()
        self._clients: list[socket.socket] = []
        self._stop = threading.Event()
        self._deadline = time.monotonic() + lifetime_s
        self._thread = threading.Thread(target=self._accept, daemon=True, name="fake-robotiq")
        self._thread.start()

    # ------------------------------------------------------------------ faults and lifecycle
    def set_fault(self, code: int) -> None:
        with self._lock:
            self._vars["FLT"] = code

    def drop_connections(self) -> None:
        with self._lock:
            for c in self._clients:
                c.close()
            self._clients.clear()

    def close(self) -> None:
        self._stop.set()
        self.drop_connections()
        self._listener.close()
        self._thread.join(timeout=1.0)

    def __enter__(self) -> "FakeRobotiq":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def requested(self) -> int:
        return self._vars["PRE"]

    # ------------------------------------------------------------------ simulation
    def _advance(self) -> None:
        now = time.monotonic()
        dt, self._last = now - self._last, now
        v = self._vars
        if self._activated_at is not None and now - self._activated_at >= self.activation_s:
            v["STA"], self._activated_at = 3, None
        if v["STA"] != 3 or not v["GTO"]:
            return
        target = float(v["PRE"])
        step = self.counts_per_s * (0.2 + 0.8 * v["SPE"] / 255.0) * dt
        if self.object_count is not None and target > self.object_count >= self.position:
            if self.position + step >= self.object_count:
                self.position, v["OBJ"] = float(self.object_count), 2
                return
        if abs(target - self.position) <= step:
            self.position, v["OBJ"] = target, 3
        else:
            self.position += step if target > self.position else -step
            v["OBJ"] = 0

    def _answer(self, line: str) -> str:
        parts = line.split()
        with self._lock:
            self._advance()
            v = self._vars
            if len(parts) == 2 and parts[0] == "GET" and parts[1] in v:
                value = int(round(self.position)) if parts[1] == "POS" else v[parts[1]]
                return f"{parts[1]} {value}"
            if parts[:1] == ["SET"] and len(parts) % 2 == 1:
                for name, value in zip(parts[1::2], parts[2::2]):
                    self._set(name, int(value))
                return "ack"
        return "?"  # what a real URCap answers here is not documented

    def _set(self, name: str, value: int) -> None:
        v = self._vars
        v[name] = value
        if name == "ACT":
            if value == 1 and v["STA"] != 3:
                v["STA"], self._activated_at = 1, time.monotonic()
            elif value == 0:
                v["STA"], v["GTO"], self._activated_at = 0, 0, None
        if name == "POS":
            v["PRE"] = value
        if name in ("GTO", "POS") and v["GTO"]:
            v["OBJ"] = 0

    # ------------------------------------------------------------------ sockets
    def _accept(self) -> None:
        while not self._stop.is_set() and time.monotonic() < self._deadline:
            try:
                conn, _ = self._listener.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            with self._lock:
                self._clients.append(conn)
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        conn.settimeout(0.2)
        buf = b""
        try:
            while not self._stop.is_set():
                try:
                    chunk = conn.recv(1024)
                except socket.timeout:
                    continue
                if not chunk:
                    return
                buf += chunk
                while b"\n" in buf:
                    raw, buf = buf.split(b"\n", 1)
                    line = raw.decode("ascii", "replace").strip()
                    self.lines.append(line)
                    if not self.silent:
                        conn.sendall(self._answer(line).encode("ascii"))  # "ack" exactly: no newline
        except OSError:
            return
        finally:
            conn.close()
