"""Policy-step latency through the same ``act()`` code path the Refiner calls.

``measure_latency(policy)`` times ``n`` (>= 100, default 1000) calls of ``policy.act(obs)`` after a warm-up,
on one thread (torch intra-op threads = 1), with ``time.perf_counter_ns``; it reports p50 / p99 / max.

    python -m grasptune_sdk.learn.latency [checkpoint.pt] [--jit] [-n 1000]

Without a checkpoint it times an untrained policy of the default sizes (the cost does not depend on the
weights).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..closure import ClosureSchedule
from ..contact import features
from ..errors import InvalidInputError
from ..observation import HISTORY_DIM, HISTORY_LEN, LEGACY_STATE_DIM, POLICY_GRID, STATE_DIM, Observation


@dataclass(frozen=True)
class LatencyResult:
    n: int
    p50_ms: float
    p99_ms: float
    mean_ms: float
    max_ms: float
    threads: int


def synthetic_observation(seed: int = 0) -> Observation:
    """A plausible observation (two contact blobs, random state) for timing and tests."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:POLICY_GRID[0], 0:POLICY_GRID[1]]
    blob = np.exp(-((rows - 30) ** 2 + (cols - 34) ** 2) / 40.0).astype(np.float32)
    left, right = 1.2e-3 * blob, 0.8e-3 * np.roll(blob, 5, axis=0)
    f = features(left, right)
    decision = ClosureSchedule().update(f, 0)  # the real schedule, so the decision is always well formed
    depth = (0.25 + 0.01 * rng.standard_normal(POLICY_GRID)).astype(np.float32)
    state = rng.uniform(0, 1, LEGACY_STATE_DIM).astype(np.float32)
    history = rng.uniform(0, 1, (HISTORY_LEN, HISTORY_DIM)).astype(np.float32)
    # the entries appended later are drawn last, so the earlier draws stay what they were before them
    state = np.concatenate([state, rng.uniform(0, 1, STATE_DIM - LEGACY_STATE_DIM).astype(np.float32)])
    return Observation(depth, left, right, state, history, f, decision, 0)


def measure_latency(policy, obs: Observation | None = None, n: int = 1000, warmup: int = 100,
                    period_s: float = 0.0) -> LatencyResult:
    """p50/p99 of ``policy.act(obs)`` in milliseconds over ``n`` calls after ``warmup`` calls, one thread.

    ``period_s`` 0 (the default) times the calls back to back. A positive ``period_s`` starts one call per
    period on a fixed schedule and sleeps in between, as the UR5e arm's loop does between ticks (``0.1``: its
    10 Hz). The paced step is the slower one: after a gap of a few milliseconds its data is no longer in the
    caches (on the 2-vCPU development VM, p50 ~1.5 ms back to back and ~3 ms at 10-100 ms periods;
    docs/results.md).
    """
    if n < 100:
        raise InvalidInputError("n", n, "an integer >= 100 (a p99 needs at least 100 samples)")
    if not (0.0 <= period_s <= 1.0):
        raise InvalidInputError("period_s", period_s, "[0, 1] seconds (0: back to back)")
    obs = obs or synthetic_observation()
    torch.set_num_threads(1)
    for _ in range(warmup):
        policy.act(obs)
    times = np.empty(n)
    period_ns, next_ns = int(period_s * 1e9), time.perf_counter_ns()
    for i in range(n):
        if period_ns:  # an absolute schedule, so a late call does not shift the ones after it
            next_ns += period_ns
            time.sleep(max(0.0, (next_ns - time.perf_counter_ns()) / 1e9))
        t0 = time.perf_counter_ns()
        policy.act(obs)
        times[i] = (time.perf_counter_ns() - t0) / 1e6
    return LatencyResult(n, float(np.percentile(times, 50)), float(np.percentile(times, 99)), float(times.mean()),
                         float(times.max()), torch.get_num_threads())


def untrained_checkpoint(path: str | Path, encoder_config=None) -> Path:
    """Write an untrained ``actor`` checkpoint of the given (default) sizes, for timing."""
    from .actor import ActorConfig, ActorCritic
    from .checkpoint import save_checkpoint
    from .encoder import ContactSemanticEncoder

    enc = ContactSemanticEncoder(encoder_config)
    return save_checkpoint(path, "actor", {"encoder": enc, "actor": ActorCritic(ActorConfig(z_dim=enc.config.z_dim))},
                           {"note": "untrained, for latency measurement"})


def main(argv: list[str] | None = None) -> None:
    from .policy import GraspTunePolicy

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", nargs="?")
    ap.add_argument("--jit", action="store_true")
    ap.add_argument("-n", type=int, default=1000)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        ckpt = args.checkpoint or untrained_checkpoint(Path(tmp) / "untrained.pt")
        policy = GraspTunePolicy(ckpt, jit=args.jit)
        r = measure_latency(policy, n=args.n)
    print(f"policy step ({'jit' if args.jit else 'eager'}, {r.threads} thread): n={r.n} p50 {r.p50_ms:.3f} ms "
          f"p99 {r.p99_ms:.3f} ms mean {r.mean_ms:.3f} ms max {r.max_ms:.3f} ms")


if __name__ == "__main__":
    main()
