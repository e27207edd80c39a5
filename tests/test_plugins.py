"""Conformance over every registered plugin, and the plugin CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from grasptune_sdk.closure import ClosureSchedule
from grasptune_sdk.contact import features
from grasptune_sdk.geometry import make_pose, rot_x
from grasptune_sdk.observation import ObservationBuilder, STATE_DIM
from grasptune_sdk.plugins import KINDS, build_registry
from grasptune_sdk.types import GraspProposal

REGISTRY = build_registry()
COMPONENTS = REGISTRY.components()


def test_builtins_registered_through_entry_points():
    names = {(c.kind, c.name) for c in COMPONENTS}
    assert ("policy", "raw") in names and ("policy", "scripted") in names
    assert all(c.distribution.startswith("grasptune") for c in COMPONENTS if c.name in ("raw", "scripted"))


@pytest.mark.parametrize("info", COMPONENTS, ids=lambda c: f"{c.kind}:{c.name}")
def test_every_component_is_well_formed(info):
    assert info.kind in KINDS
    assert info.name == info.name.lower() and " " not in info.name
    assert info.cls.__doc__, "public components carry a docstring"


def _observation(left_px, right_px):
    rng = np.random.default_rng(0)
    left = np.zeros((200, 350), np.float32)
    right = np.zeros((200, 350), np.float32)
    left.flat[rng.choice(left.size, left_px, replace=False)] = 4e-4
    right.flat[rng.choice(right.size, right_px, replace=False)] = 4e-4
    f = features(left, right)
    sched = ClosureSchedule()
    builder = ObservationBuilder(0.116, sched.config)
    return builder.build(depth_m=np.full((64, 64), 0.12, np.float32), left_m=left, right_m=right, f=f,
                         decision=sched.update(f, 0), residual=np.zeros(4), opening_m=0.06, step=0)


POLICIES = [c for c in COMPONENTS if c.kind == "policy" and c.available]


@pytest.mark.parametrize("info", POLICIES, ids=lambda c: c.name)
def test_policy_conformance(info):
    try:
        policy = info.cls()
    except Exception as exc:  # e.g. a learned policy without a shipped checkpoint
        pytest.skip(f"{info.name} cannot be built with defaults: {exc}")
    policy.reset(GraspProposal(make_pose(rot_x(np.pi), [0.4, 0, 0.05]), 0.06))
    assert isinstance(policy.refines, bool)
    for lp, rp in [(0, 0), (300, 0), (0, 50), (400, 380)]:
        obs = _observation(lp, rp)
        assert obs.state.shape == (STATE_DIM,)
        out = policy.act(obs)
        a = np.asarray(out.action)
        assert a.shape == (4,) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)
        if out.cue is not None:
            assert np.asarray(out.cue).shape == (8,)


def test_plugins_cli_json_is_one_document():
    res = subprocess.run([sys.executable, "-m", "grasptune_cli", "plugins", "--json"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert {"name", "kind", "distribution", "available"} <= set(doc[0])
    assert {(d["kind"], d["name"]) for d in doc} == {(c.kind, c.name) for c in COMPONENTS}


def test_plugins_table_fits_an_80_column_terminal():
    import os

    env = dict(os.environ, COLUMNS="80")
    res = subprocess.run([sys.executable, "-m", "grasptune_cli", "plugins"], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert max(len(line) for line in lines) <= 80
    rows = [line for line in lines if line.split()[:1] and line.split()[0] in ("proposal", "policy", "arm", "tactile",
                                                                           "camera", "gripper")]
    names = {line.split()[1] for line in rows}
    assert {"vgn", "oracle", "raw", "scripted", "mujoco"} <= names
    assert len(rows) == len(json.loads(subprocess.run([sys.executable, "-m", "grasptune_cli", "plugins", "--json"],
                                                      capture_output=True, text=True).stdout))
