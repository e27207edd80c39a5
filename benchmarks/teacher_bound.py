"""How much an envelope-bounded controller that knows where the object is could hold: the truth-centred teacher
against the scripted controller, replayed on the admitted trials of a recorded ``grasptune eval`` run.

    OMP_NUM_THREADS=1 python benchmarks/teacher_bound.py runs11/hard_r1 [--workers 2] [--limit N]
    OMP_NUM_THREADS=1 python benchmarks/teacher_bound.py runs11/hard_r1 --lateral-mm 25   # a wider envelope

Both controllers run in this process pool, on the recorded run's world and tactile settings, on the same
admitted proposals and episode seeds (the runner's own ``TrialWorker.execute``). The teacher
(``grasptune_sdk.sim.teacher``) is the scripted controller with its pre-contact centring aimed by sim truth and
held to the same +-15 mm envelope, so its rate is what better pre-contact centring alone can reach under the
paper's envelope. Prints both rates, the paired difference, the discordant trials and the holds by how far the
true object lies from the proposal (the teacher's target before the envelope clips it, largest lateral
component); ``--out FILE`` writes the per-trial verdicts (JSON lines). ``--lateral-mm`` gives both controllers
(and the teacher's clip) another lateral envelope than the paper's 15 mm, to measure what a spec change would
allow; the recorded scripted column is then the paper-envelope reference.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
from pathlib import Path

_WORKER = None  # one TrialWorker per process
_LATERAL_M = 0.015  # the envelope's lateral limit both controllers run under


def _init(config_json: dict, run_dir: str, lateral_m: float) -> None:
    global _WORKER, _LATERAL_M
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.runner import TrialWorker

    _WORKER = TrialWorker(EvalConfig.from_json(config_json), run_dir)
    _LATERAL_M = lateral_m


def _run(row: dict) -> dict:
    from grasptune_sdk.bench.plan import Trial
    from grasptune_sdk.controllers import ScriptedController
    from grasptune_sdk.envelope import EnvelopeBounds
    from grasptune_sdk.sim import EpisodeSpec
    from grasptune_sdk.sim.teacher import TruthCentredTeacher, lateral_target_m
    from grasptune_sdk.types import GraspProposal

    w = _WORKER
    trial = Trial(row["generator"], row["category"], row["occlusion"], row["trial"], row["seed"])
    proposal = GraspProposal(**row["proposal"])
    w.world.reset(EpisodeSpec(category=trial.category, seed=trial.seed, occlusion=trial.occlusion))
    offset = lateral_target_m(w.world.object_points_base(), proposal, w.world.gripper.spec,
                              EnvelopeBounds(lateral_m=float("inf")))  # unclipped: how far the object truly is
    out = {"category": row["category"], "occlusion": row["occlusion"], "seed": row["seed"],
           "recorded_scripted": row["stable_hold"],
           "true_offset_mm": None if offset is None else [float(v) * 1e3 for v in offset]}
    bounds = EnvelopeBounds(lateral_m=_LATERAL_M)
    for name, policy in (("scripted", ScriptedController()), ("teacher", TruthCentredTeacher(w.world, bounds=bounds))):
        o = w.execute(trial, policy, proposal, bounds=bounds)
        out[name], out[f"{name}_reason"] = bool(o.stable_hold), o.reason
    return out


def main() -> None:
    from grasptune_sdk.bench.stats import Difference, PairedDifference, Rate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a grasptune eval run folder (run.json, results.jsonl)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limit", type=int, default=0, help="only the first N admitted trials (0: all)")
    ap.add_argument("--out", type=Path, default=None, help="write per-trial verdicts here (JSON lines)")
    ap.add_argument("--lateral-mm", type=float, default=15.0,
                    help="lateral envelope limit for both controllers, mm (the paper's: 15)")
    args = ap.parse_args()
    if not args.lateral_mm > 0:
        ap.error(f"--lateral-mm must be a positive number of millimetres, got {args.lateral_mm}")
    config = json.loads((args.run / "run.json").read_text())
    rows = [json.loads(l) for l in (args.run / "results.jsonl").read_text().splitlines() if l.strip()]
    rows = [r for r in rows if r["controller"] == "scripted" and r.get("admitted") and not r.get("error")]
    if args.limit:
        rows = rows[:args.limit]
    from rich.progress import track

    init_args = (config, str(args.run), args.lateral_mm / 1e3)
    with mp.get_context("spawn").Pool(args.workers, initializer=_init, initargs=init_args) as pool:
        res = list(track(pool.imap_unordered(_run, rows, chunksize=2), total=len(rows), description="trials"))
    if args.out:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in res))
    n = len(res)
    s, t = sum(r["scripted"] for r in res), sum(r["teacher"] for r in res)
    mismatch = sum(r["scripted"] != r["recorded_scripted"] for r in res)
    d = Difference(Rate(n, t), Rate(n, s))
    lo, hi = d.ci95
    rec = sum(r["recorded_scripted"] for r in res)
    print(f"world {config.get('world')}, {n} admitted trials of {args.run}, lateral envelope +-{args.lateral_mm:g} mm")
    what = "replayed rows differing from the recorded run" if args.lateral_mm == 15.0 else \
        "trials whose outcome differs from the recorded +-15 mm run"
    print(f"scripted  {s}/{n} ({100 * s / n:.1f} %)   {what}: {mismatch}")
    print(f"teacher   {t}/{n} ({100 * t / n:.1f} %)")
    if args.lateral_mm != 15.0:
        for name, k in (("scripted", s), ("teacher", t)):
            dd = Difference(Rate(n, k), Rate(n, rec))
            a, b = dd.ci95
            print(f"{name} at +-{args.lateral_mm:g} mm - recorded scripted at +-15 mm ({rec}/{n}): "
                  f"{100 * dd.diff:+.1f} pts [{100 * a:+.1f}, {100 * b:+.1f}]")
    only_t = sum(r["teacher"] and not r["scripted"] for r in res)
    only_s = sum(r["scripted"] and not r["teacher"] for r in res)
    print(f"teacher - scripted {100 * d.diff:+.1f} pts [{100 * lo:+.1f}, {100 * hi:+.1f}]; "
          f"teacher only {only_t}, scripted only {only_s}")
    pd = PairedDifference(n, only_t, only_s)  # both ran the same trials: the sharper test
    plo, phi = pd.ci95
    print(f"paired: {100 * pd.diff:+.1f} pts [{100 * plo:+.1f}, {100 * phi:+.1f}]; exact McNemar p = {pd.mcnemar_p:.3g}")
    print("true lateral offset (largest component)   trials   scripted   teacher")
    for label, lo_mm, hi_mm in (("within 15 mm", -1.0, 15.0), ("15-20 mm", 15.0, 20.0), ("20-25 mm", 20.0, 25.0),
                                ("past 25 mm", 25.0, float("inf"))):
        cell = [r for r in res if r["true_offset_mm"] is not None
                and lo_mm < max(map(abs, r["true_offset_mm"])) <= hi_mm]
        print(f"{label:40s} {len(cell):7d} {sum(r['scripted'] for r in cell):10d} {sum(r['teacher'] for r in cell):9d}")
    print(f"no true surface across the pads         {sum(r['true_offset_mm'] is None for r in res):7d}")


if __name__ == "__main__":
    main()
