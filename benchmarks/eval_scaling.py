"""Episodes per hour of ``grasptune eval`` with 1 and 2 local worker processes, measured side by side.

Both runs execute the same plan (same generator, classes, seeds) into fresh temporary result folders, in
alternating order (1, 2, 2, 1, ... with ``--repeats``) so drifting background load hits both alike. Two
rates are printed per run: *end to end* (episodes / wall time including worker start-up) and *steady*
(episodes after the first finished trial / time from that trial to the last, i.e. without start-up).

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

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from grasptune_sdk.bench import evaluate  # noqa: E402
from grasptune_sdk.bench.config import EvalConfig  # noqa: E402
from grasptune_sdk.bench.results import ResultsStore  # noqa: E402


@dataclass(frozen=True)
class Measurement:
    workers: int
    episodes: int
    wall_s: float
    steady_eps_per_h: float

    @property
    def eps_per_h(self) -> float:
        return self.episodes / self.wall_s * 3600


def measure(config: EvalConfig, workers: int) -> Measurement:
    """One full run of ``config`` with ``workers`` local processes into a fresh folder."""
    stamps: list[tuple[float, int]] = []
    with tempfile.TemporaryDirectory(prefix=f"scaling-w{workers}-") as tmp:
        store = ResultsStore(tmp)
        store.open_run(config.to_json(), resume=False)
        t0 = time.perf_counter()
        evaluate.run(config, store, evaluate.Execution(workers=workers),
                     on_rows=lambda rows: stamps.append((time.perf_counter(), len(rows))), log=lambda m: None)
        wall = time.perf_counter() - t0
    episodes = sum(n for _, n in stamps)
    span = stamps[-1][0] - stamps[0][0]
    steady = (episodes - stamps[0][1]) / span * 3600 if span > 0 else float("nan")
    return Measurement(workers, episodes, wall, steady)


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
    ap.add_argument("--repeats", type=int, default=1, help="pairs of (1-worker, 2-worker) runs, order alternating")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from grasptune_sdk.sim import CATEGORIES

    rows, cols = (int(v) for v in args.tactile_res.split("x"))
    classes = tuple(CATEGORIES) if args.classes == "all" else tuple(args.classes.split(","))
    config = EvalConfig(generators=tuple(args.generator.split(",")), controllers=tuple(args.controllers.split(",")),
                        classes=classes, occlusions=tuple(float(v) for v in args.occlusion.split(",")),
                        trials=args.trials, noise_mm=args.noise_mm, tactile_shape=(rows, cols))
    results: dict[int, list[Measurement]] = {1: [], 2: []}
    for rep in range(args.repeats):
        for workers in ((1, 2) if rep % 2 == 0 else (2, 1)):
            results[workers].append(measure(config, workers))
    report = {w: {"episodes": ms[0].episodes, "wall_s": [m.wall_s for m in ms],
                  "eps_per_h": statistics.fmean(m.eps_per_h for m in ms),
                  "steady_eps_per_h": statistics.fmean(m.steady_eps_per_h for m in ms)} for w, ms in results.items()}
    report["ratio_2_over_1"] = report[2]["eps_per_h"] / report[1]["eps_per_h"]
    report["steady_ratio_2_over_1"] = report[2]["steady_eps_per_h"] / report[1]["steady_eps_per_h"]
    report["cpus"] = os.cpu_count()
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"plan: {args.generator} x {len(config.classes)} classes x occlusion {args.occlusion} x {args.trials} trial(s) "
          f"x {len(config.controllers)} controllers = {report[1]['episodes']} episodes per run, tactile "
          f"{args.tactile_res}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at the end")
    print(f"{'workers':>8}{'episodes/h':>14}{'steady eps/h':>15}{'wall s':>12}")
    for w in (1, 2):
        r = report[w]
        print(f"{w:>8}{r['eps_per_h']:>14.0f}{r['steady_eps_per_h']:>15.0f}{statistics.fmean(r['wall_s']):>12.1f}")
    print(f"ratio 2/1: {report['ratio_2_over_1']:.2f} end to end, {report['steady_ratio_2_over_1']:.2f} steady")


if __name__ == "__main__":
    main()
