"""How many of the scripted controller's failures *any* aim inside the envelope would have held: a grid oracle.

    OMP_NUM_THREADS=1 python benchmarks/aim_bound.py runs/hard_scripted [--workers 2] [--grid-mm 7.5] \
        [--points 5] [--yaw-deg 0] [--luck-mm 0.25] [--gains] [--out FILE]

For every admitted trial the recorded run's scripted controller dropped, this replays (same world, tactile
settings, proposal and episode seed, the runner's own ``TrialWorker.execute``):

* the scripted controller itself (it must drop the trial again: the replay check);
* the search arm: ``AimedScripted`` (``grasptune_sdk/sim/teacher.py``) at every aim of a grid, lateral residual
  targets on ``--points`` x ``--points`` multiples of ``--grid-mm`` in x and y (clipped to the +-15 mm
  envelope) times the yaw targets ``--yaw-deg`` (clipped to +-5 deg), driven at full rate before the first
  touch, the scripted rules after; or, with ``--gains``, 26 variants of the scripted controller's after-contact
  gains (0.5, 1 and 2 times relieving, balancing and centring/turning);
* the luck control: the scripted controller on proposals moved by a 5 x 5 pattern at ``--luck-mm`` spacing
  (centre left out: 24 tries that should not matter; ``--luck-mm 0`` skips it). A chaotic episode sometimes
  holds on a retry for no reason; what the search rescues beyond what the control rescues is room a
  controller of that family could use.

The ceiling is the recorded scripted holds plus the failures some variant holds. The search reads sim truth
only through the outcome (an oracle over outcomes, choosing per trial), so it bounds every controller of the
family searched; it is not a policy. Prints the counts, how many each arm rescues per failure mode and, for a
run with several generators, the ceiling per generator; ``--out`` writes per-trial verdicts (JSON lines, each
naming its generator, class, occlusion, trial and seed).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import multiprocessing as mp
from pathlib import Path

import numpy as np

_WORKER = None  # one TrialWorker per process


def _aims(points: int) -> list[tuple[int, int]]:
    """A grid's integer coordinates: ``points`` x ``points`` centred on zero."""
    half = points // 2
    return [(i, j) for i in range(-half, half + 1) for j in range(-half, half + 1)]


_PATTERN = _aims(5)  # the luck control's shifts


def _init(config_json: dict, run_dir: str) -> None:
    global _WORKER
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.runner import TrialWorker

    _WORKER = TrialWorker(EvalConfig.from_json(config_json), run_dir)


def _shifted(proposal, dx_m: float, dy_m: float):
    """The proposal moved by (dx, dy) in its own TCP frame: ``geometry.apply_residual``'s transform, written as
    ``R @ d + t`` because its 4x4 products differ in the last bits for 36 of the 1,776 shifts the recorded
    runs18 luck controls used (so the control's recorded outcomes stay reproducible)."""
    from grasptune_sdk.types import GraspProposal

    pose = np.array(proposal.pose, dtype=np.float64).copy()
    pose[:3, 3] += pose[:3, :3] @ np.array([dx_m, dy_m, 0.0])
    return GraspProposal(**{**proposal.__dict__, "pose": pose})


def _gain_variants() -> dict[str, dict[str, float]]:
    """The ``--gains`` grid: the scripted controller's after-contact gains at 0.5, 1 and 2 times their values,
    in three groups (relieving a lone finger, balancing two, centring and turning on the pads), less the
    all-1 variant (the scripted controller itself, already the replay)."""
    from grasptune_sdk.controllers.scripted import ScriptedConfig

    c = ScriptedConfig()
    out = {}
    for r in (0.5, 1.0, 2.0):
        for b in (0.5, 1.0, 2.0):
            for k in (0.5, 1.0, 2.0):
                if (r, b, k) != (1.0, 1.0, 1.0):
                    out[f"relieve x{r:g}, balance x{b:g}, centre x{k:g}"] = {
                        "relieve_unilateral": min(1.0, r * c.relieve_unilateral),
                        "relieve_strong": min(1.0, r * c.relieve_strong), "balance_gain": b * c.balance_gain,
                        "centre_gain": k * c.centre_gain, "yaw_gain": k * c.yaw_gain}
    return out


def _controllers(grid_m: float, points: int, yaws_rad: tuple[float, ...], gains: bool, scale) -> dict:
    """name -> a fresh controller, for the search arm (aims, or with ``gains`` the after-contact gain grid)."""
    from grasptune_sdk.controllers import ScriptedController
    from grasptune_sdk.controllers.scripted import ScriptedConfig
    from grasptune_sdk.sim.teacher import AimedScripted

    if gains:
        return {k: ScriptedController(ScriptedConfig(**v)) for k, v in _gain_variants().items()}
    return {f"{i * grid_m * 1e3:+.1f},{j * grid_m * 1e3:+.1f},{math.degrees(yaw):+.0f}":
            AimedScripted(i * grid_m, j * grid_m, yaw, scale) for yaw in yaws_rad for i, j in _aims(points)}


def _run(job: tuple[dict, float, int, tuple[float, ...], float, bool]) -> dict:
    from grasptune_sdk.bench.failures import failure_mode
    from grasptune_sdk.bench.plan import Trial
    from grasptune_sdk.controllers import ScriptedController
    from grasptune_sdk.types import GraspProposal

    row, grid_m, points, yaws_rad, luck_m, gains = job
    w = _WORKER
    trial = Trial(row["generator"], row["category"], row["occlusion"], row["trial"], row["seed"])
    proposal = GraspProposal(**row["proposal"])
    replay = w.execute(trial, ScriptedController(), proposal)
    aims = {name: bool(w.execute(trial, policy, proposal).stable_hold)
            for name, policy in _controllers(grid_m, points, yaws_rad, gains, w.world.arm.action_scale).items()}
    luck = {}
    for i, j in _PATTERN if luck_m > 0 else ():
        if (i, j) != (0, 0):
            o = w.execute(trial, ScriptedController(), _shifted(proposal, i * luck_m, j * luck_m))
            luck[f"{i * luck_m * 1e3:+.2f},{j * luck_m * 1e3:+.2f}"] = bool(o.stable_hold)
    return {"generator": row["generator"], "category": row["category"], "occlusion": row["occlusion"],
            "trial": row["trial"], "seed": row["seed"],
            "recorded_reason": row.get("reason"), "mode": failure_mode(row),
            "replay_held": bool(replay.stable_hold), "aims": aims, "luck": luck}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a grasptune eval run folder with scripted rows (run.json, results.jsonl)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--grid-mm", type=float, default=7.5, help="aim grid spacing, mm")
    ap.add_argument("--points", type=int, default=5, choices=(3, 5, 7), help="aim grid points per axis")
    ap.add_argument("--yaw-deg", default="0", help="comma-separated yaw aims, deg (clipped to +-5)")
    ap.add_argument("--luck-mm", type=float, default=0.25,
                    help="luck control's proposal shift spacing, mm (0: no luck control)")
    ap.add_argument("--gains", action="store_true",
                    help="search the scripted controller's after-contact gains (26 variants) instead of aims")
    ap.add_argument("--limit", type=int, default=0, help="only the first N failures (0: all)")
    ap.add_argument("--out", type=Path, default=None, help="write per-trial verdicts here (JSON lines)")
    args = ap.parse_args()
    if not args.grid_mm > 0 or not args.luck_mm >= 0:
        ap.error("--grid-mm must be a positive and --luck-mm a non-negative number of millimetres")
    try:
        yaws = tuple(math.radians(float(v)) for v in args.yaw_deg.split(","))
    except ValueError:
        ap.error(f"--yaw-deg must be comma-separated degrees, got {args.yaw_deg!r}")
    config = json.loads((args.run / "run.json").read_text())
    rows = [json.loads(l) for l in (args.run / "results.jsonl").read_text().splitlines() if l.strip()]
    scripted = [r for r in rows if r["controller"] == "scripted" and r.get("admitted") and not r.get("error")]
    if not scripted:
        ap.error(f"{args.run} has no admitted scripted rows")
    failed = [r for r in scripted if not r["stable_hold"]]
    if args.limit:
        failed = failed[:args.limit]
    from rich.progress import track

    jobs = [(r, args.grid_mm / 1e3, args.points, yaws, args.luck_mm / 1e3, args.gains) for r in failed]
    searched = len(_gain_variants()) if args.gains else args.points ** 2 * len(yaws)
    per_trial = 1 + searched + (len(_PATTERN) - 1 if args.luck_mm > 0 else 0)
    print(f"{len(failed)} scripted failures of {len(scripted)} admitted trials; {per_trial} episodes each")
    with mp.get_context("spawn").Pool(args.workers, initializer=_init, initargs=(config, str(args.run))) as pool:
        res = list(track(pool.imap_unordered(_run, jobs), total=len(jobs), description="failures"))
    if args.out:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in res))
    _report(res, len(scripted), sum(r["stable_hold"] for r in scripted), config.get("world"), args)
    _per_generator(res, scripted)


def _report(res: list[dict], n_admitted: int, held: int, world: str | None, args) -> None:
    n = len(res)
    replay_held = sum(r["replay_held"] for r in res)
    by_aim = sum(any(r["aims"].values()) for r in res)
    by_luck = sum(any(r["luck"].values()) for r in res)
    robust = sum(sum(r["aims"].values()) >= 2 for r in res)
    print(f"world {world}, {args.run}: scripted held "
          f"{held}/{n_admitted}; {n} failures replayed ({replay_held} held on replay: should be 0)")
    reach = (args.points // 2) * args.grid_mm
    arm = "after-contact gain variant (26)" if args.gains else \
        f"aim of the grid ({args.points} x {args.points} to +-{reach:g} mm, yaw {args.yaw_deg} deg)"
    print(f"rescued by some {arm}: {by_aim}/{n} "
          f"(by two or more tries: {robust})")
    if args.luck_mm > 0:
        print(f"rescued by the luck control (24 proposals moved <= {2 * args.luck_mm:g} mm): {by_luck}/{n}")
    else:
        print("luck control not run (--luck-mm 0)")
    print(f"ceiling for the searched family: {held + by_aim}/{n_admitted} "
          f"({100 * (held + by_aim) / n_admitted:.1f} % vs scripted {100 * held / n_admitted:.1f} %); "
          f"beyond luck: {by_aim - by_luck:+d} trials ({100 * (by_aim - by_luck) / n_admitted:+.1f} points)")
    print("failure mode      failures   some try   luck control   mean tries holding (of rescued)")
    by_mode: dict[str, list[dict]] = collections.defaultdict(list)
    for r in res:
        by_mode[r["mode"]].append(r)
    for mode, cell in sorted(by_mode.items(), key=lambda kv: -len(kv[1])):
        rescued = [r for r in cell if any(r["aims"].values())]
        mean = np.mean([sum(r["aims"].values()) for r in rescued]) if rescued else 0.0
        print(f"{mode:16s} {len(cell):9d} {len(rescued):10d} {sum(any(r['luck'].values()) for r in cell):14d} "
              f"{mean:10.1f}")
    counts = collections.Counter(k for r in res for k, v in r["aims"].items() if v)
    print("variants that hold most often (aims: x mm, y mm, yaw deg; failures held):",
          ", ".join(f"{k}: {v}" for k, v in counts.most_common(6)))


def _per_generator(res: list[dict], scripted: list[dict]) -> None:
    """With more than one generator in the run: scripted holds and the ceiling per generator."""
    generators = sorted({r["generator"] for r in scripted})
    if len(generators) < 2:
        return
    for g in generators:
        rows = [r for r in scripted if r["generator"] == g]
        rescued = sum(any(r["aims"].values()) for r in res if r["generator"] == g)
        held = sum(r["stable_hold"] for r in rows)
        print(f"{g:18s} scripted {held}/{len(rows)}, ceiling {held + rescued}/{len(rows)} (+{rescued})")


if __name__ == "__main__":
    main()
