"""How well the learned policy's pre-contact actions follow its scripted teacher's, on the policy's own states.

    OMP_NUM_THREADS=1 python benchmarks/precontact_agreement.py RUN [--n 40] [--policy-run RUN_B] [--checkpoint PT]

``RUN`` is a ``grasptune eval`` run with the ``scripted`` and ``grasptune`` controllers. On the first ``--n``
trials that only scripted holds ("lost") and ``--n`` held by both (``policy_probe.py``'s sample), the run's
policy drives each episode while the scripted controller is asked for its action on every observation. Every
tick before a pad first touches logs both x and y actions. Per group and axis the script prints the
least-squares slope of policy on teacher, the correlation, and how often the two signs agree where the
teacher's |a| > 0.1. ``--policy-run`` takes the GraspTune rows (and so the checkpoint) from a run of
``grasptune`` alone on the same seeds; ``--checkpoint`` drives the same groups' trials with another policy.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from policy_probe import Shadowed, discordant, load_rows  # this folder is on sys.path when the script runs


def main() -> None:
    from grasptune_sdk.bench.config import EvalConfig
    from grasptune_sdk.bench.plan import Trial
    from grasptune_sdk.bench.runner import TrialWorker
    from grasptune_sdk.learn.policy import GraspTunePolicy
    from grasptune_sdk.types import GraspProposal

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--n", type=int, default=40, help="trials per group")
    ap.add_argument("--policy-run", type=Path, default=None,
                    help="a run of grasptune alone (same seeds) whose rows replace RUN's grasptune rows")
    ap.add_argument("--checkpoint", default=None, help="drive with this checkpoint instead of the rows' policy")
    args = ap.parse_args()
    config = json.loads((args.run / "run.json").read_text())
    worker = TrialWorker(EvalConfig.from_json(config), str(args.run))
    rows = load_rows(args.run, args.policy_run)
    groups = discordant(rows, args.n)
    policy = None
    for group in ("lost", "both"):
        pairs = []
        for row in groups[group][:args.n]:
            policy = policy or GraspTunePolicy(args.checkpoint or row.get("checkpoint"))
            shadowed = Shadowed(policy)
            trial = Trial(row["generator"], row["category"], row["occlusion"], row["trial"], row["seed"])
            worker.execute(trial, shadowed, GraspProposal(**row["proposal"]))
            pairs += shadowed.pairs
        p = np.array(pairs)
        for axis, (i, j) in (("y", (0, 1)), ("x", (2, 3))):
            a, b = p[:, i], p[:, j]
            big = np.abs(b) > 0.1
            print(f"{group:5s} {axis}: {len(p)} pre-contact ticks; teacher |a| > 0.1 on {big.mean():.2f}; "
                  f"slope {np.sum(a * b) / np.sum(b * b):.2f}; corr {np.corrcoef(a, b)[0, 1]:.2f}; "
                  f"sign agreement where teacher |a| > 0.1: {(np.sign(a) == np.sign(b))[big].mean():.2f}; "
                  f"median |a| policy {np.median(np.abs(a)):.2f}, teacher {np.median(np.abs(b)):.2f}")


if __name__ == "__main__":
    main()
