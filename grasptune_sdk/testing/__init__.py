"""Shipped for plugin authors: conformance checkers, and loopback test doubles of the real devices.

* :mod:`.conformance` -- :func:`check_proposal_adapter`, :func:`check_tactile_backend`,
  :func:`check_arm_backend`, :func:`check_policy` (raise :class:`ConformanceError` naming the broken rule).
* :mod:`.entry_points` -- make a plugin discoverable through a ``*.dist-info`` entry point without pip.

* :mod:`.rtde_server` -- :class:`~.rtde_server.FakeURController`, a UR controller (RTDE 30004, dashboard
  29999, script 30003) in a child process, for the real ur_rtde client; built from :mod:`.rtde_wire`,
  :mod:`.fake_ur_robot`, :mod:`.dashboard` and :mod:`.ur_services`.
* :mod:`.robotiq_server` -- the Robotiq 2F-85 URCap ASCII socket (63352).
* :mod:`.modbus_pty` -- a Modbus-RTU slave on a pseudo-terminal, and a Jodell gripper model.
* :mod:`.fake_xensesdk` -- a stand-in for ``xensesdk`` 2.0.1, installed into ``sys.modules``.
* :mod:`.fake_pyrealsense2` -- a stand-in for ``pyrealsense2``, installed into ``sys.modules``.

Everything binds to loopback only, and every server is bounded in time.
"""

from .conformance import (  # noqa: E402
    ConformanceError, check_arm_backend, check_policy, check_proposal_adapter, check_tactile_backend,
    sample_observation, sample_proposal,
)

__all__ = ["ConformanceError", "check_arm_backend", "check_policy", "check_proposal_adapter",
           "check_tactile_backend", "sample_observation", "sample_proposal"]
