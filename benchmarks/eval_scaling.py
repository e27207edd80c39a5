"""Episodes per hour of ``grasptune eval`` with 1 and 2 local worker processes, measured side by side.

Three arms execute the same plan (same generator, classes, seeds) into fresh temporary result folders:
1 worker, 2 workers with the pool's class-affinity dispatch (``grasptune_sdk.bench.dispatch``), and 2 workers
with the dispatch before it (trials in plan order to whichever worker is free; swapped in here, in the
parent, where dispatch happens), in alternating order (1, 2, 2-plan, then reversed, ... with ``--repeats``)
so drifting background load hits all alike. Two rates are printed per arm: *end to end* (episodes / wall
time including worker start-up) and *steady* (episodes after the first finished trial / time from that
trial to the last, i.e. without start-up), and the *class switches*: how often a worker ran a trial of
another class than its previous one (each a model compile and GL upload, unless the class is still in the
worker's 4-model cache).

    OMP_NUM_THREADS=1 python benchmarks/eval_scaling.py                 # issue 14's workload: 80 trials
    OMP_NUM_THREADS=1 python benchmarks/eval_scaling.py --generator oracle --classes golf_ball,lemon --trials 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from grasptune_sdk.bench import dispatch, evaluate, pool, runner  # noqa: E402
from grasptune_sdk.bench.config import EvalConfig  # noqa: E402
from grasptune_sdk.bench.results import ResultsStore  # noqa: E402


LOG_ENV = "GRASPTUNE_SCALING_LOG"  # where each worker appends "pid class" per trial


def logged_run(trial, controllers, recorded):
    """``runner.run_trial`` that also records which worker ran which class (module level: workers import it)."""
    with open(os.environ[LOG_ENV], "a") as f:
        f.write(f"{os.getpid()} {trial.category}\n")
    return runner.run_trial(trial, controllers, recorded)


class PlanOrderQueue(dispatch.ClassQueue):
    """The dispatch before class affinity: the first pending trial in plan order, whoever is free."""

    def take(self, last_class, busy_classes):
        return super().take(None, set())


def class_switches(log: Path) -> int:
    last: dict[str, str] = {}
    switches = 0
    for line in log.read_text().splitlines():
        pid, cls = line.split()
        switches += last.get(pid) != cls
        last[pid] = cls
    return switches


@dataclass(frozen=True)
class Measurement:
    arm: str
    episodes: int
    wall_s: float
    steady_eps_per_h: float
    class_switches: int

    @property
    def eps_per_h(self) -> float:
        return self.episodes / self.wall_s * 3600


ARMS = {"1": (1, dispatch.ClassQueue), "2": (2, dispatch.ClassQueue), "2-plan": (2, PlanOrderQueue)}


def measure(config: EvalConfig, arm: str) -> Measurement:
    """One full run of ``config`` with the arm's worker count and dispatch into a fresh folder."""
    workers, queue_type = ARMS[arm]
    stamps: list[tuple[float, int]] = []
    with tempfile.TemporaryDirectory(prefix=f"scaling-{arm}-") as tmp:
        store = ResultsStore(Path(tmp) / "run")
        store.open_run(config.to_json(), resume=False)
        os.environ[LOG_ENV] = str(Path(tmp) / "classes.log")
        pool.ClassQueue = queue_type  # the parent picks each next trial, so swapping the queue here is enough
        try:
            t0 = time.perf_counter()
            evaluate.run(config, store, evaluate.Execution(workers=workers),
                         on_rows=lambda rows: stamps.append((time.perf_counter(), len(rows))), log=lambda m: None,
                         fns=pool.WorkerFns(run=logged_run))
            wall = time.perf_counter() - t0
        finally:
            pool.ClassQueue = dispatch.ClassQueue
        switches = class_switches(Path(os.environ[LOG_ENV]))
    episodes = sum(n for _, n in stamps)
    span = stamps[-1][0] - stamps[0][0]
    steady = (episodes - stamps[0][1]) / span * 3600 if span > 0 else float("nan")
    return Measurement(arm, episodes, wall, steady, switches)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # default: issue 14's workload (benchmarks/eval_throughput.py), long enough that worker start-up
    # (~4 s of imports, first compile and weights per process) is a small part of the run
    ap.add_argument("--generator", default="vgn,oracle", help="comma-separated proposal sources")
    ap.add_argument("--controllers", default="raw,scripted,grasptune")
    ap.add_argument("--classes", default="all", help="'all' or comma-separated categories")
    ap.add_argument("--occlusion", default="0,0.4", help="comma-separated occlusion levels")
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--noise-mm", type=float, default=0.0)
    ap.add_argument("--tactile-res", default="200x350")
    ap.add_argument("--repeats", type=int, default=1, help="rounds of the three arms, order alternating")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from grasptune_sdk.sim import CATEGORIES

    rows, cols = (int(v) for v in args.tactile_res.split("x"))
    classes = tuple(CATEGORIES) if args.classes == "all" else tuple(args.classes.split(","))
    config = EvalConfig(generators=tuple(args.generator.split(",")), controllers=tuple(args.controllers.split(",")),
                        classes=classes, occlusions=tuple(float(v) for v in args.occlusion.split(",")),
                        trials=args.trials, noise_mm=args.noise_mm, tactile_shape=(rows, cols))
    results: dict[str, list[Measurement]] = {arm: [] for arm in ARMS}
    for rep in range(args.repeats):
        for arm in (list(ARMS) if rep % 2 == 0 else list(reversed(ARMS))):
            results[arm].append(measure(config, arm))
    report: dict = {arm: {"episodes": ms[0].episodes, "wall_s": [m.wall_s for m in ms],
                          "eps_per_h": statistics.fmean(m.eps_per_h for m in ms),
                          "steady_eps_per_h": statistics.fmean(m.steady_eps_per_h for m in ms),
                          "class_switches": [m.class_switches for m in ms]} for arm, ms in results.items()}
    for arm in ("2", "2-plan"):
        report[f"ratio_{arm}_over_1"] = report[arm]["eps_per_h"] / report["1"]["eps_per_h"]
        report[f"steady_ratio_{arm}_over_1"] = report[arm]["steady_eps_per_h"] / report["1"]["steady_eps_per_h"]
    report["cpus"] = os.cpu_count()
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"plan: {args.generator} x {len(config.classes)} classes x occlusion {args.occlusion} x {args.trials} "
          f"trial(s) x {len(config.controllers)} controllers = {report['1']['episodes']} episodes per run, tactile "
          f"{args.tactile_res}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at the end")
    print(f"{'arm':>8}{'episodes/h':>14}{'steady eps/h':>15}{'wall s':>12}{'class switches':>18}")
    for arm in ARMS:
        r = report[arm]
        print(f"{arm:>8}{r['eps_per_h']:>14.0f}{r['steady_eps_per_h']:>15.0f}{statistics.fmean(r['wall_s']):>12.1f}"
              f"{'/'.join(map(str, r['class_switches'])):>18}")
    for arm in ("2", "2-plan"):
        print(f"ratio {arm}/1: {report[f'ratio_{arm}_over_1']:.2f} end to end, "
              f"{report[f'steady_ratio_{arm}_over_1']:.2f} steady")


if __name__ == "__main__":
    main()
