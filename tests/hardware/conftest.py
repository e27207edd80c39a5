"""Fixtures for the hardware backends: loopback fakes that speak the real protocols.

Starting a fake UR controller costs a child Python process (about 1 s here), so benign tests share one
per module (``shared_ur``, reset before each test) and destructive fault tests take a fresh ``ur``.
"""

from __future__ import annotations

import pytest

from grasptune_sdk.testing.rtde_server import FakeURController


def _need_ur_rtde() -> None:
    pytest.importorskip("rtde_control", reason="ur_rtde is not installed (pip install 'grasptune[hardware]')")


@pytest.fixture(scope="module")
def _module_ur():
    _need_ur_rtde()
    with FakeURController(lifetime_s=300.0) as controller:
        yield controller


@pytest.fixture
def shared_ur(_module_ur):
    """The module's fake controller, healthy and with empty records."""
    _module_ur.reset_faults()
    _module_ur.clear_records()
    return _module_ur


@pytest.fixture
def ur():
    """A fresh fake UR controller (child process) on its own 127.x.y.z address."""
    _need_ur_rtde()
    with FakeURController(lifetime_s=120.0) as controller:
        yield controller


def _arm_factory(controller):
    from grasptune_plugins.arms.ur5e_rtde import UR5eRTDEArm

    arms = []

    def make(**kwargs):
        kwargs.setdefault("connect_timeout_s", 1.0)
        arm = UR5eRTDEArm(controller.host, **kwargs)
        arms.append(arm)
        return arm

    return make, arms


@pytest.fixture
def make_arm(shared_ur):
    """Build UR5eRTDEArm instances against ``shared_ur``; each is closed after the test."""
    make, arms = _arm_factory(shared_ur)
    yield make
    for arm in arms:
        arm.close()


@pytest.fixture
def make_arm_fresh(ur):
    """Like ``make_arm`` but against the test's own controller ``ur``."""
    make, arms = _arm_factory(ur)
    yield make
    for arm in arms:
        arm.close()
