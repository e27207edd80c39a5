"""Shared fixtures: one world per resolution per test module (compiling a 200x350 scene costs ~0.2 s).

These test the simulation's mechanics (frames, taxel layout, servo, screen geometry) on the **ideal** world,
whose sensors are exact and whose oracle has no error; the realistic world's draws, sensors and screen are
tested in test_realistic_world.py."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402

from grasptune_sdk.sim import SimWorld  # noqa: E402


@pytest.fixture(scope="module")
def world():
    with SimWorld(tactile_shape=(200, 350), world="ideal") as w:
        yield w


@pytest.fixture(scope="module")
def small_world():
    with SimWorld(tactile_shape=(100, 175), world="ideal") as w:
        yield w
