"""Loopback test doubles that speak the real device protocols, shipped so plugins can be tested offline.

* :mod:`.rtde_server` -- a UR controller (RTDE 30004, dashboard 29999, script 30003) for ur_rtde.
* :mod:`.robotiq_server` -- the Robotiq 2F-85 URCap ASCII socket (63352).
* :mod:`.modbus_pty` -- a Modbus-RTU slave on a pseudo-terminal (Jodell grippers).
* :mod:`.fake_xensesdk` -- a stand-in for ``xensesdk`` 2.0.1, installed into ``sys.modules``.
* :mod:`.fake_pyrealsense2` -- a stand-in for ``pyrealsense2``, installed into ``sys.modules``.

Everything binds to loopback only, and every server is bounded in time.
"""
