"""Bounded connection set-up for ur_rtde.

ur_rtde 1.6.5 blocks forever in native code, holding the GIL, when a port accepts and never answers
(shared/specs/hardware.md section 2.3), so no Python-side deadline can interrupt its constructors.
Before constructing an interface we therefore probe every port it will use with a pure-Python
handshake under a timeout: the RTDE protocol-version and controller-version requests on 30004, the
dashboard greeting plus one query on 29999, and a TCP connect on 30003. Calls made after set-up do
release the GIL, so :func:`call_bounded` can put a deadline on them.
"""

from __future__ import annotations

import socket
import struct
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

from grasptune_sdk.errors import HardwareError, MissingDependencyError

RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORT = 30004, 29999, 30003  # 30004/30003 are fixed inside ur_rtde
_HEADER = struct.Struct(">HB")


@dataclass(frozen=True)
class ControllerProbe:
    """What the probe learned: controller version ``(major, minor, bugfix, build)`` and the dashboard banner."""

    host: str
    controller_version: tuple[int, int, int, int]
    dashboard_banner: str | None
    elapsed_s: float


def import_ur_rtde() -> tuple[Any, Any]:
    """``(rtde_receive, rtde_control)``, or a MissingDependencyError saying what to install."""
    try:
        import rtde_control
        import rtde_receive
    except ImportError:
        raise MissingDependencyError("ur_rtde", "hardware", "the ur5e-rtde arm") from None
    return rtde_receive, rtde_control


def _connect(host: str, port: int, timeout_s: float, what: str) -> socket.socket:
    try:
        return socket.create_connection((host, port), timeout=timeout_s)
    except socket.timeout:
        raise HardwareError(f"{what} at {host}:{port}: no TCP connection within {timeout_s:g} s "
                            "(check the robot IP, the network cable and that the controller is booted)") from None
    except OSError as exc:
        raise HardwareError(f"{what} at {host}:{port}: cannot connect ({exc.strerror or exc}); "
                            "check the robot IP and that the controller is on") from None


def _rtde_request(sock: socket.socket, ptype: int, payload: bytes) -> bytes:
    sock.sendall(_HEADER.pack(len(payload) + _HEADER.size, ptype) + payload)
    while True:  # skip unrelated packets (text messages) until the reply of this type
        header = _recv_exact(sock, _HEADER.size)
        size, rtype = _HEADER.unpack(header)
        body = _recv_exact(sock, size - _HEADER.size)
        if rtype == ptype:
            return body


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("closed by the controller")
        buf += chunk
    return buf


def probe_rtde(host: str, timeout_s: float, port: int = RTDE_PORT) -> tuple[int, int, int, int]:
    """RTDE handshake (protocol version 2, controller version) with a deadline; returns the version."""
    sock = _connect(host, port, timeout_s, "RTDE")
    try:
        sock.settimeout(timeout_s)
        accepted = _rtde_request(sock, ord("V"), struct.pack(">H", 2))
        if not accepted or accepted[0] != 1:
            raise HardwareError(f"RTDE at {host}:{port} refused protocol version 2 (controller older than 3.4?)")
        version = struct.unpack(">IIII", _rtde_request(sock, ord("v"), b"")[:16])
        return version  # type: ignore[return-value]
    except socket.timeout:
        raise HardwareError(f"RTDE at {host}:{port} accepted the connection but did not answer the handshake "
                            f"within {timeout_s:g} s (silent server: is this really a UR controller?)") from None
    except (ConnectionError, struct.error) as exc:
        raise HardwareError(f"RTDE at {host}:{port} closed the connection during the handshake ({exc})") from None
    finally:
        sock.close()


def probe_dashboard(host: str, timeout_s: float, port: int = DASHBOARD_PORT) -> str:
    """Dashboard greeting and one ``robotmode`` round trip; returns the greeting line."""
    sock = _connect(host, port, timeout_s, "dashboard server")
    try:
        sock.settimeout(timeout_s)
        f = sock.makefile("rwb", buffering=0)
        banner = f.readline().decode("ascii", "replace").strip()
        f.write(b"robotmode\n")
        if not banner or not f.readline():
            raise HardwareError(f"dashboard server at {host}:{port} closed the connection without answering")
        return banner
    except socket.timeout:
        raise HardwareError(f"dashboard server at {host}:{port} accepted the connection but did not answer "
                            f"within {timeout_s:g} s") from None
    finally:
        sock.close()


def probe_controller(host: str, timeout_s: float, *, control: bool,
                     dashboard_port: int = DASHBOARD_PORT) -> ControllerProbe:
    """Probe what a receive (``control=False``) or control interface needs, each step under ``timeout_s``."""
    t0 = time.monotonic()
    version = probe_rtde(host, timeout_s)
    banner = None
    if control:
        banner = probe_dashboard(host, timeout_s, dashboard_port)
        _connect(host, SCRIPT_PORT, timeout_s, "script interface").close()
    return ControllerProbe(host, version, banner, time.monotonic() - t0)


def call_bounded(fn: Callable[[], Any], timeout_s: float, what: str) -> Any:
    """Run ``fn`` in a worker with a deadline; HardwareError naming ``what`` when it does not return.

    A call that overruns stays blocked in its daemon thread (ur_rtde offers no way to cancel it);
    the caller must treat the connection as lost.
    """
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # re-raised in the caller's thread
            box["error"] = exc

    worker = threading.Thread(target=run, daemon=True, name=f"ur-call-{what}")
    worker.start()
    worker.join(timeout_s)
    if worker.is_alive():
        raise HardwareError(f"{what} did not return within {timeout_s:g} s (connection to the robot lost?)")
    if "error" in box:
        raise box["error"]
    return box.get("value")


_LEAKED: list[Any] = []  # interfaces whose threads hung: never destroyed (see release_interfaces)


def release_interfaces(*interfaces: Any) -> tuple[None, ...]:
    """Disconnect and destroy ur_rtde interfaces now, at a known point; returns Nones to assign back.

    ur_rtde's destructors sleep 0.5 s each while holding the GIL, so leaving them to the garbage
    collector freezes every Python thread at some random later moment (a stalled servo loop, a
    missed watchdog). Healthy links are destroyed here (about 0.5 s per interface). When the link is
    gone the disconnects run in workers under a deadline; an interface whose disconnect hangs would
    hang its destructor with the GIL held, so it is deliberately leaked instead.
    """
    healthy = all(_connected(i) for i in interfaces)
    if not healthy:
        workers = [threading.Thread(target=_quiet, args=(i.disconnect,), daemon=True) for i in interfaces]
        for w in workers:
            w.start()
        for w in workers:
            w.join(timeout=2.0)
        for w, iface in zip(workers, interfaces):
            if w.is_alive():
                _LEAKED.append(iface)
                import ctypes

                ctypes.pythonapi.Py_IncRef(ctypes.py_object(iface))  # not even interpreter exit frees it
    count = len(interfaces)
    del interfaces  # the caller drops the last references by assigning the Nones: destructors run then
    return (None,) * count


def _connected(iface: Any) -> bool:
    try:
        return bool(iface.isConnected())
    except RuntimeError:
        return False


def _quiet(fn: Callable[[], Any]) -> None:
    try:
        fn()
    except RuntimeError:
        pass  # already disconnected
