"""Observer hooks go through pluggy wherever the Refiner runs, see read-only descriptions, and cannot break
an episode. The example third-party plugin is installed for discovery as a real distribution would be."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from grasptune_sdk import Refiner, hookimpl
from grasptune_sdk.controllers import ScriptedController
from grasptune_sdk.observers import Observers, RunInfo, TickInfo
from grasptune_sdk.plugins import get_plugin_manager
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.testing.entry_points import fake_distribution

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_DIR = ROOT / "examples" / "thirdparty_plugin"


def example_paths(tmp_path: Path) -> list[str]:
    """sys.path entries under which the example plugin is a discoverable ``grasptune`` distribution."""
    dist = fake_distribution(tmp_path / "site", "grasptune-example-plugin",
                             {"example": "grasptune_example_plugin.plugin"})
    return [str(dist), str(EXAMPLE_DIR)]


def episodes(log: Path) -> list[list[dict]]:
    """The example observer's log split into episodes (start ... end)."""
    out: list[list[dict]] = []
    for line in log.read_text().splitlines():
        ev = json.loads(line)
        if ev["event"] == "start":
            out.append([])
        out[-1].append(ev)
    return out


@pytest.fixture(scope="module")
def world():
    with SimWorld(tactile_shape=(100, 175), world="ideal") as w:
        yield w


def _proposal(world, noise_mm=6.0, seed=0):
    world.reset(EpisodeSpec(category="apple", seed=seed))
    return world.oracle_proposal(noise_mm, 0.0, rng=np.random.default_rng(seed))


def test_example_observer_is_called_once_per_tick_in_eval(tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1", GRASPTUNE_EXAMPLE_LOG=str(tmp_path / "events.jsonl"),
               PYTHONPATH=os.pathsep.join(example_paths(tmp_path) + [os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run([sys.executable, "-m", "grasptune_cli", "eval", "--generator", "oracle", "--controllers",
                          "raw,scripted", "--classes", "lemon", "--trials", "1", "--noise-mm", "6", "--world", "ideal",
                          "--tactile-res", "100x175", "--workers", "1", "--out", str(tmp_path / "run"), "--json"],
                         capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert res.returncode == 0, res.stderr
    rows = [json.loads(l) for l in (tmp_path / "run" / "results.jsonl").read_text().splitlines()]
    eps = episodes(tmp_path / "events.jsonl")
    assert len(eps) == len(rows) == 2
    for ep, row in zip(eps, rows):  # the worker runs the trial's controllers in order
        start, end = ep[0], ep[-1]
        assert start["policy"] == row["controller"] and start["tactile"] == "sim-indentation"
        steps = [e for e in ep if e["event"] == "step"]
        ticks = [e["tick"] for e in ep if e["event"] == "tick"]
        assert end["event"] == "end" and len(steps) == end["refinement_steps"] == row["refinement_steps"]
        assert ticks == list(range(1, len(ticks) + 1)) and len(ticks) > len(steps)
    assert eps[1][-1]["refinement_steps"] > 0  # the scripted controller refined


def test_observers_get_a_read_only_run_description_not_the_refiner(world):
    seen: dict = {}

    class Spy:
        @hookimpl
        def grasptune_episode_start(self, proposal, run):
            seen["run"] = run

        @hookimpl
        def grasptune_tick(self, tick):
            seen.setdefault("ticks", []).append(tick)

    Refiner(world.arm, world.tactile, ScriptedController(), world.camera, judge=world.judge_hold,
            observers=Observers(get_plugin_manager(extra_plugins=[Spy()]))).execute(_proposal(world))
    run = seen["run"]
    assert isinstance(run, RunInfo) and not hasattr(run, "arm_backend") and run.arm == "mujoco"
    assert run.policy == "scripted" and run.max_opening_m == world.arm.gripper_spec.max_opening_m
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.proposal = None
    assert all(isinstance(t, TickInfo) for t in seen["ticks"])
    assert not any(hasattr(t, "envelope") or hasattr(t, "arm") for t in seen["ticks"])


def test_a_raising_observer_cannot_break_an_episode(world, caplog):
    class Broken:
        @hookimpl
        def grasptune_step(self, record):
            raise RuntimeError("observer bug")

        @hookimpl
        def grasptune_tick(self, tick):
            raise ValueError("tick bug")

    calls = {"step": 0}

    class Healthy:
        @hookimpl
        def grasptune_step(self, record):
            calls["step"] += 1

    def run(observers):
        return Refiner(world.arm, world.tactile, ScriptedController(), world.camera, judge=world.judge_hold,
                       observers=observers).execute(_proposal(world))

    clean = run(Observers(get_plugin_manager()))
    broken = Observers(get_plugin_manager(extra_plugins=[Broken(), Healthy()]))
    out = run(broken)
    assert (out.stable_hold, out.phase, out.refinement_steps, out.reason) == \
        (clean.stable_hold, clean.phase, clean.refinement_steps, clean.reason)
    np.testing.assert_array_equal(out.final_residual, clean.final_residual)
    assert calls["step"] == out.refinement_steps > 0  # the healthy observer saw every tick
    assert [(h, e) for _, h, e in broken.failures] == [("grasptune_tick", "ValueError('tick bug')"),
                                                       ("grasptune_step", "RuntimeError('observer bug')")]
    assert "observer bug" in caplog.text


def test_collect_and_the_rl_env_report_to_observer_plugins(tmp_path, monkeypatch, world):
    from grasptune_sdk.collect import CollectConfig, collect
    from grasptune_sdk.refine_env import RefineEnv

    for path in reversed(example_paths(tmp_path)):
        monkeypatch.syspath_prepend(path)
    log = tmp_path / "events.jsonl"
    monkeypatch.setenv("GRASPTUNE_EXAMPLE_LOG", str(log))
    (report,) = collect(CollectConfig(classes=("lemon",), per_class=1, tactile_shape=(100, 175), world="ideal"),
                        tmp_path / "demos")
    attempts = [json.loads(l) for l in (tmp_path / "demos" / "attempts" / "lemon.jsonl").read_text().splitlines()]
    eps = episodes(log)
    assert len(eps) == report.attempts == len(attempts) >= 1
    assert [sum(e["event"] == "step" for e in ep) for ep in eps] == [a["n_steps"] for a in attempts]
    log.unlink()
    env = RefineEnv(world, ("lemon",), seed=0)
    obs, n = env.reset(), 0
    while obs is not None:
        obs, _, _ = env.step(np.zeros(4))
        n += 1
    (ep,) = episodes(log)
    assert ep[0]["policy"] == "external" and ep[-1]["refinement_steps"] == n == sum(e["event"] == "step" for e in ep)
