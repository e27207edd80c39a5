"""Trials per core-hour of ``grasptune eval`` before and after, side by side, with every row compared.

The workload is issue 14's: generators vgn and oracle; controllers raw, scripted and grasptune; all 20 classes;
occlusion 0 and 0.4; one trial per cell (80 trials, 240 episodes); the default world; one process with
``OMP_NUM_THREADS=1``. Each side is a long-lived child process whose code is one tree (``sidebyside.Worker``):
"before" a git revision exported with ``git archive``, "after" this checkout. Each child runs the run's
trials in the order its own tree's ``grasptune eval`` would (``evaluate.pending``) on one trial worker that
lives as long as the child, as an eval run's worker does, and the two sides alternate slices of that list
(before 0-7, after 0-7, after 8-15, before 8-15, ...) so drifting background load falls on both alike. Both children warm up first (one lemon trial: weights, imports, GL)
outside the timing.

Printed per side: wall and process CPU time, trials per core-hour from each (CPU time is what a core spent on
this process, so it is the steadier figure on a shared machine), the ratio after/before, and the row
comparison: every field of every (trial, controller) row except the timing fields must be identical.

    OMP_NUM_THREADS=1 python benchmarks/eval_throughput.py                       # all 20 classes
    python benchmarks/eval_throughput.py --classes apple,banana --baseline 83068c7
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import sidebyside  # noqa: E402

# main just before the issue-14 throughput work (pad-only tactile reads, one GL upload per model,
# scene-major trial order)
DEFAULT_BASELINE = "83068c7"
WORKLOAD = dict(generators=("vgn", "oracle"), controllers=("raw", "scripted", "grasptune"),
                occlusions=(0.0, 0.4), trials=1)


def serve_setup(world: str | None = None, classes: list[str] | None = None):
    """Child side: the run's trials in the order this tree's ``grasptune eval`` runs them, executed by one
    trial worker (one world, its model cache) that lives as long as the child; each call runs a slice."""
    from grasptune_sdk.bench import evaluate, runner
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.plan import Trial
    from grasptune_sdk.bench.results import ResultsStore
    from grasptune_sdk.sim import CATEGORIES

    config = EvalConfig(**WORKLOAD, classes=tuple(classes or CATEGORIES), **({"world": world} if world else {}))
    out = tempfile.mkdtemp(prefix="gt-throughput-")
    store = ResultsStore(out)
    store.open_run(config.to_json(), resume=False)
    tasks = evaluate.pending(config, store)  # this tree's execution order
    worker = runner.TrialWorker(config, out)
    warm = Trial("oracle", "lemon", 0.0, 0, 12345)  # not timed: weights, imports, the GL context
    worker.run_trial(warm, list(config.controllers))

    def run_slice(start: int, stop: int) -> dict:
        w0, c0 = time.perf_counter(), time.process_time()
        rows = [r for trial, controllers, recorded in tasks[start:stop]
                for r in worker.run_trial(trial, controllers, recorded)]
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        return {"trials": len(tasks[start:stop]), "total": len(tasks), "wall_s": wall, "cpu_s": cpu,
                "rows": [r.to_json() for r in rows]}

    return run_slice


def compare(before: list[dict], after: list[dict]) -> list[str]:
    """Differences between two sets of rows (every field except timing), one line each."""
    import compare_rows  # here, not at the top: the "before" child imports this module in an older tree

    keyed = [{tuple(r.get(k) for k in compare_rows.KEY): r for r in rows} for rows in (before, after)]
    missing, diffs = compare_rows.differences(*keyed)
    return [f"only in one side: {k}" for k in missing] + [f"{k} {f}: {a!r} != {b!r}" for k, f, a, b in diffs]


def main() -> int:
    from grasptune_sdk.sim import CATEGORIES

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", default=DEFAULT_BASELINE, help="git revision to compare with")
    parser.add_argument("--classes", default="all", help="'all' or comma-separated categories")
    parser.add_argument("--world", default=None, help="world of both sides (default: each tree's default)")
    parser.add_argument("--slice", type=int, default=8, help="trials per alternating call")
    args = parser.parse_args()
    classes = list(CATEGORIES) if args.classes == "all" else args.classes.split(",")
    print(f"load average before: {sidebyside.load_average()}", flush=True)
    setup = {"world": args.world}
    old_root = sidebyside.export(args.baseline)
    totals = {side: {"trials": 0, "wall_s": 0.0, "cpu_s": 0.0, "rows": []} for side in ("before", "after")}
    setup["classes"] = classes
    with sidebyside.Worker(old_root, "eval_throughput", setup) as old, \
            sidebyside.Worker(sidebyside.REPO, "eval_throughput", setup) as new:
        sides = {"before": old, "after": new}
        n_trials = len(classes) * len(WORKLOAD["generators"]) * len(WORKLOAD["occlusions"]) * WORKLOAD["trials"]
        for i, start in enumerate(range(0, n_trials, args.slice)):
            order = ("before", "after") if i % 2 == 0 else ("after", "before")
            for side in order:
                r = sides[side].call(start=start, stop=start + args.slice)
                t = totals[side]
                t["trials"] += r["trials"]
                t["wall_s"] += r["wall_s"]
                t["cpu_s"] += r["cpu_s"]
                t["rows"] += r["rows"]
            print(f"  trials {start:3d}-{min(start + args.slice, n_trials) - 1:3d}: cumulative CPU before "
                  f"{totals['before']['cpu_s']:7.1f} s, after {totals['after']['cpu_s']:7.1f} s", flush=True)
    print(f"\nissue-14 workload, {len(classes)} classes, before = {args.baseline}, after = this checkout; "
          "one process each, OMP_NUM_THREADS=1")
    print(f"  {'':8} {'trials':>6} {'wall s':>8} {'cpu s':>8} {'trials/core-h (wall)':>21} {'(cpu)':>7}")
    rate = {}
    for side in ("before", "after"):
        t = totals[side]
        rate[side] = (t["trials"] / t["wall_s"] * 3600, t["trials"] / t["cpu_s"] * 3600)
        print(f"  {side:8} {t['trials']:6d} {t['wall_s']:8.1f} {t['cpu_s']:8.1f} "
              f"{rate[side][0]:21.0f} {rate[side][1]:7.0f}")
    print(f"  after/before: {rate['after'][0] / rate['before'][0]:.2f}x (wall), "
          f"{rate['after'][1] / rate['before'][1]:.2f}x (cpu)")
    diffs = compare(totals["before"]["rows"], totals["after"]["rows"])
    n = len(totals["after"]["rows"])
    print(f"  rows: {n} after, {len(totals['before']['rows'])} before; "
          + ("identical on every field except timing" if not diffs else f"{len(diffs)} DIFFERENCES:"))
    for line in diffs[:40]:
        print("    " + line)
    print(f"load average after: {sidebyside.load_average()}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
