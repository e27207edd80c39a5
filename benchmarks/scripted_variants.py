"""Scripted-controller variants replayed on the admitted trials of a recorded ``grasptune eval`` run.

Each variant overrides ScriptedConfig fields (and ClosureConfig fields under "closure"); every variant runs on the
same admitted proposals and seeds as the run's raw rows, in the recorded run's world, tactile backend and
resolution (its run.json), two processes. Prints holds, and how many raw failures each variant fixes and raw
successes it breaks (a variant ``{}`` is the scripted controller itself and should match the run's scripted rows):

    python benchmarks/scripted_variants.py runs/f3_oracle25/results.jsonl \
        '{"base": {}, "no-depth": {"depth_max": 0.0}, "no-tactile": {"relieve_unilateral": 0, "relieve_strong": 0,
          "balance_gain": 0, "centre_gain": 0, "yaw_gain": 0}}'
"""
from __future__ import annotations

import collections
import dataclasses
import json
import multiprocessing as mp
import sys
from pathlib import Path

_WORKER = None  # one TrialWorker (the recorded run's world and tactile backend) per worker process


def _init_worker(config_json: dict, run_dir: str) -> None:
    global _WORKER
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.runner import TrialWorker

    _WORKER = TrialWorker(EvalConfig.from_json(config_json), run_dir)


def _run(job: tuple[str, dict, dict]) -> tuple[str, tuple[str, int], bool]:
    """Execute the recorded proposal of ``row`` with the scripted variant; (variant, trial key, held)."""
    from grasptune_sdk.closure import ClosureConfig
    from grasptune_sdk.controllers.scripted import ScriptedConfig, ScriptedController
    from grasptune_sdk.refiner import Refiner
    from grasptune_sdk.sim import EpisodeSpec
    from grasptune_sdk.types import GraspProposal

    name, overrides, row = job
    overrides = dict(overrides)
    closure = dataclasses.replace(ClosureConfig(), **overrides.pop("closure", {}))
    w = _WORKER
    scene = w.world.reset(EpisodeSpec(category=row["category"], seed=row["seed"], occlusion=row["occlusion"]))
    policy = ScriptedController(dataclasses.replace(ScriptedConfig(), **overrides))
    out = Refiner(w.world.arm, w.tactile, policy, w.world.camera, grip_force_n=scene.grip_force_n,
                  judge=w.world.judge_hold, timing=w.timing, closure=closure).execute(GraspProposal(**row["proposal"]))
    return name, (row["category"], row["seed"]), out.stable_hold


def main(results_path: str, variants: dict[str, dict]) -> None:
    rows = [json.loads(line) for line in open(results_path) if line.strip()]
    config = json.loads((Path(results_path).parent / "run.json").read_text())
    raw = {(r["category"], r["seed"]): r for r in rows if r["controller"] == "raw" and r["admitted"]}
    scripted = {(r["category"], r["seed"]): r["stable_hold"] for r in rows
                if r["controller"] == "scripted" and r["admitted"]}
    jobs = [(name, over, r) for name, over in variants.items() for r in raw.values()]
    held: dict[str, dict] = collections.defaultdict(dict)
    with mp.get_context("spawn").Pool(2, initializer=_init_worker,
                                      initargs=(config, str(Path(results_path).parent))) as pool:
        for name, key, ok in pool.imap_unordered(_run, jobs, chunksize=4):
            held[name][key] = ok
    print(f"world {config.get('world')}: raw {sum(r['stable_hold'] for r in raw.values())}/{len(raw)}"
          + (f", recorded scripted {sum(scripted.values())}/{len(scripted)}" if scripted else ""))
    for name in variants:
        h = held[name]
        fixed = sum(1 for k, ok in h.items() if ok and not raw[k]["stable_hold"])
        broken = sorted(k[0] for k, ok in h.items() if not ok and raw[k]["stable_hold"])
        vs = f"  vs scripted {sum(h.values()) - sum(scripted[k] for k in h):+d}" if scripted else ""
        print(f"{name:14s} {sum(h.values())}/{len(h)}{vs}  fixes {fixed} breaks {len(broken)}  broken: {broken}")


if __name__ == "__main__":
    main(sys.argv[1], json.loads(sys.argv[2]))
