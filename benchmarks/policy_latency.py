"""Policy-step latency before / after, side by side: ``GraspTunePolicy.act`` eager, one thread, p50 / p99.

    python benchmarks/policy_latency.py                      # baseline = main before issue 14
    python benchmarks/policy_latency.py --busy 2             # and two CPU-bound spinners running meanwhile

Two processes, one running the ``--baseline`` revision's code (exported with ``git archive``) and one this
checkout's, each with the shipped policy and the same synthetic observation, time ``--blocks`` blocks of
``-n`` ``act()`` calls each, alternately (``--warmup`` untimed calls start every block, as
``grasptune bench latency`` does once), so both sides see the same machine load. Per side it prints
p50 / p99 / mean / max over all timed calls and the action (which must be equal). The load average is
printed before and after: on a shared machine that is what the p99 depends on most. ``--busy K`` starts
K spinning processes (nice 0) for the duration, a reproducible load on top of whatever else runs.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

import numpy as np

import sidebyside


def serve_setup(checkpoint: str | None = None):
    """Child side (see sidebyside.Worker): the policy once, then one timed block of ``act`` per call."""
    import torch

    from grasptune_sdk.learn.latency import synthetic_observation
    from grasptune_sdk.learn.policy import GraspTunePolicy

    policy = GraspTunePolicy(checkpoint, num_threads=1)
    obs = synthetic_observation()
    torch.set_num_threads(1)

    def block(n: int, warmup: int) -> dict:
        for _ in range(warmup):
            policy.act(obs)
        times = np.empty(n)
        for i in range(n):
            t0 = time.perf_counter_ns()
            action = policy.act(obs).action
            times[i] = (time.perf_counter_ns() - t0) / 1e6
        return {"ms": times.tolist(), "action": action.tolist()}

    return block


def _spin() -> None:
    while True:
        pass


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=sidebyside.DEFAULT_BASELINE, help="git revision to compare with")
    ap.add_argument("--checkpoint", default=None, help="policy checkpoint (default: the shipped policy)")
    ap.add_argument("-n", type=int, default=250, help="timed calls per block")
    ap.add_argument("--blocks", type=int, default=8, help="blocks per side, alternating")
    ap.add_argument("--warmup", type=int, default=50, help="untimed calls at the start of every block")
    ap.add_argument("--busy", type=int, default=0, help="CPU-bound spinner processes to run meanwhile")
    args = ap.parse_args()
    env = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    setup = {"checkpoint": args.checkpoint}
    spinners = [mp.get_context("spawn").Process(target=_spin, daemon=True) for _ in range(args.busy)]
    with sidebyside.Worker(sidebyside.export(args.baseline), "policy_latency", setup, env) as old, \
            sidebyside.Worker(sidebyside.REPO, "policy_latency", setup, env) as new:
        for p in spinners:
            p.start()
        time.sleep(1.0 if spinners else 0.0)
        load_before = sidebyside.load_average()
        runs: dict[str, list[dict]] = {"before": [], "after": []}
        try:
            for _ in range(args.blocks):
                runs["before"].append(old.call(n=args.n, warmup=args.warmup))
                runs["after"].append(new.call(n=args.n, warmup=args.warmup))
        finally:
            for p in spinners:
                p.terminate()
        load_after = sidebyside.load_average()
    print(f"policy step, eager, 1 thread, {args.blocks} x {args.n} calls per side (alternating blocks, "
          f"{args.warmup} warm-up calls each); before = {args.baseline}, after = this checkout; "
          f"{args.busy} spinner(s)")
    print(f"load average before {load_before}, after {load_after}")
    print(f"  {'':8} {'p50 ms':>8} {'p99 ms':>8} {'mean ms':>8} {'max ms':>8}")
    actions = set()
    for side, blocks in runs.items():
        ms = np.concatenate([b["ms"] for b in blocks])
        actions.update(tuple(b["action"]) for b in blocks)
        print(f"  {side:8} {np.percentile(ms, 50):8.3f} {np.percentile(ms, 99):8.3f} {ms.mean():8.3f} {ms.max():8.3f}")
    print("  actions " + ("identical" if len(actions) == 1 else f"DIFFER: {sorted(actions)}")
          + f": {list(next(iter(actions)))}")


if __name__ == "__main__":
    main()
