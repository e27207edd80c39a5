"""Where the learned policy loses to its scripted teacher: replay a recorded run's discordant trials with the
policy as is and with one part of it swapped for the teacher's.

    OMP_NUM_THREADS=1 python benchmarks/policy_probe.py RUN [--both 100] [--workers 2] [--out FILE] [--policy-run RUN_B]

``RUN`` is a ``grasptune eval`` run with the ``scripted`` and ``grasptune`` controllers. The trials replayed are
every admitted trial held by scripted only ("lost"), by GraspTune only ("won"), and ``--both`` trials held by
both (a fixed random sample, seed 0). Each runs three controllers on the recorded proposal and seed, through
the runner's own ``TrialWorker.execute``:

* ``grasptune``: the run's policy (a replay check: it must give the recorded outcome);
* ``no-yaw``: the policy with its yaw action set to 0 on every tick;
* ``scripted-y``: the policy, except that until a pad first touches, its y action (the closing axis, where
  the pre-contact depth centring acts) is the scripted controller's on the same observation.

Prints held counts per group and arm; ``--out`` writes the per-trial verdicts (JSON lines). The swapped arms
are measuring instruments, not policies.
"""

from __future__ import annotations

import argparse
import collections
import json
import multiprocessing as mp
import random
from pathlib import Path

import numpy as np

_WORKER = None  # one TrialWorker per process
_POLICY = None  # the run's GraspTune policy, loaded once per process


def _init(config_json: dict, run_dir: str) -> None:
    global _WORKER
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.runner import TrialWorker

    _WORKER = TrialWorker(EvalConfig.from_json(config_json), run_dir)


class _NoYaw:
    """The policy with its yaw action zeroed."""

    name, refines, requires = "grasptune-no-yaw", True, ("torch",)

    def __init__(self, policy) -> None:
        self.policy = policy

    def reset(self, proposal) -> None:
        self.policy.reset(proposal)

    def act(self, obs):
        from grasptune_sdk.protocols import PolicyOutput

        action = np.array(self.policy.act(obs).action, dtype=np.float32)
        action[3] = 0.0
        return PolicyOutput(action)


class Shadowed:
    """The policy in control, the scripted controller asked for its action on every observation.

    Before a pad first touches it logs both x and y actions (``pairs``: policy y, teacher y, policy x, teacher x)
    and, with ``swap_y``, sends the teacher's y instead of the policy's."""

    name, refines, requires = "grasptune-shadowed", True, ("torch",)

    def __init__(self, policy, swap_y: bool = False) -> None:
        from grasptune_sdk.controllers import ScriptedController

        self.policy, self.teacher, self.swap_y, self.touched = policy, ScriptedController(), swap_y, False
        self.pairs: list[tuple[float, float, float, float]] = []

    def reset(self, proposal) -> None:
        self.policy.reset(proposal)
        self.teacher.reset(proposal)
        self.touched = False

    def act(self, obs):
        from grasptune_sdk.protocols import PolicyOutput

        action = np.array(self.policy.act(obs).action, dtype=np.float32)
        teacher = self.teacher.act(obs).action  # every tick, so its state follows the episode
        self.touched = self.touched or obs.features.total_px > 0
        if not self.touched:
            self.pairs.append((action[1], teacher[1], action[0], teacher[0]))
            if self.swap_y:
                action[1] = teacher[1]
        return PolicyOutput(action)


def _run(item: tuple[str, dict]) -> dict:
    global _POLICY
    from grasptune_sdk.bench.plan import Trial
    from grasptune_sdk.learn.policy import GraspTunePolicy
    from grasptune_sdk.types import GraspProposal

    group, row = item
    if _POLICY is None:
        _POLICY = GraspTunePolicy(row.get("checkpoint"))
    trial = Trial(row["generator"], row["category"], row["occlusion"], row["trial"], row["seed"])
    proposal = GraspProposal(**row["proposal"])
    out = {"group": group, "category": row["category"], "occlusion": row["occlusion"], "trial": row["trial"]}
    for name, policy in (("grasptune", _POLICY), ("no-yaw", _NoYaw(_POLICY)), ("scripted-y", Shadowed(_POLICY, swap_y=True))):
        out[name] = bool(_WORKER.execute(trial, policy, proposal).stable_hold)
    return out


def load_rows(run: Path, policy_run: Path | None = None) -> list[dict]:
    """``run``'s result rows; with ``policy_run`` (a run of the ``grasptune`` controller alone, same seeds and
    world, for example another checkpoint) its GraspTune rows replace ``run``'s."""
    def rows_of(d: Path) -> list[dict]:
        return [json.loads(line) for line in (d / "results.jsonl").read_text().splitlines() if line.strip()]

    rows = rows_of(run)
    if policy_run is None:
        return rows
    return [r for r in rows if r["controller"] != "grasptune"] + [
        r for r in rows_of(policy_run) if r["controller"] == "grasptune"]


def discordant(rows: list[dict], n_both: int) -> dict[str, list[dict]]:
    """The GraspTune rows of the admitted trials, grouped lost / won / both (``n_both`` sampled, seed 0)."""
    by = collections.defaultdict(dict)
    for r in rows:
        if r.get("admitted") and not r.get("error"):
            by[(r["generator"], r["category"], r["occlusion"], r["trial"])][r["controller"]] = r
    groups: dict[str, list[dict]] = {"lost": [], "won": [], "both": []}
    group_of = {(True, False): "lost", (False, True): "won", (True, True): "both"}  # (scripted, grasptune) held
    for v in by.values():
        if "scripted" in v and "grasptune" in v:
            group = group_of.get((v["scripted"]["stable_hold"], v["grasptune"]["stable_hold"]))
            if group:
                groups[group].append(v["grasptune"])
    random.Random(0).shuffle(groups["both"])
    groups["both"] = groups["both"][:n_both]
    return groups


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--both", type=int, default=100, help="trials held by both to replay as a control")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--policy-run", type=Path, default=None,
                    help="a run of grasptune alone (same seeds) whose rows replace RUN's grasptune rows")
    args = ap.parse_args()
    config = json.loads((args.run / "run.json").read_text())
    rows = load_rows(args.run, args.policy_run)
    groups = discordant(rows, args.both)
    items = [(g, r) for g, rs in groups.items() for r in rs]
    print(f"{args.run}: " + ", ".join(f"{g} {len(rs)}" for g, rs in groups.items()), flush=True)
    with mp.get_context("spawn").Pool(args.workers, initializer=_init, initargs=(config, str(args.run))) as pool:
        out = list(pool.imap_unordered(_run, items, chunksize=2))
    if args.out:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in out))
    arms = ("grasptune", "no-yaw", "scripted-y")
    print(f"{'group':6s} {'trials':>6s} " + " ".join(f"{a:>11s}" for a in arms))
    for g in groups:
        rs = [r for r in out if r["group"] == g]
        print(f"{g:6s} {len(rs):6d} " + " ".join(f"{sum(r[a] for r in rs):11d}" for a in arms))


if __name__ == "__main__":
    main()
