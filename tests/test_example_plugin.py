"""The third-party plugin example registers and runs through the same hooks as the built-ins, and its own
tests (the shipped conformance checkers) pass."""

import importlib.util
import os
import pathlib
import subprocess
import sys

import numpy as np

from grasptune_sdk.plugins import build_registry, get_plugin_manager

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "thirdparty_plugin" / "grasptune_example_plugin" / "plugin.py"


def _load_example():
    spec = importlib.util.spec_from_file_location("grasptune_example_plugin_under_test", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_plugin_registers_and_acts():
    mod = _load_example()
    reg = build_registry(get_plugin_manager(extra_plugins=[mod]))
    policy = reg.make("policy", "centring")
    assert reg.get("proposal", "jittered-oracle") is mod.JitteredOracle

    from tests.test_plugins import _observation

    out = policy.act(_observation(300, 0))
    assert np.allclose(out.action, [0, -0.3, 0, 0])


def test_the_examples_own_conformance_tests_pass():
    root = EXAMPLE.parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
               OMP_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(root / "tests")],
                         capture_output=True, text=True, env=env, cwd=root, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "3 passed" in res.stdout
