"""What the gap between two policy steps costs: the shipped policy's ``act()`` timed back to back, and one step
per period with the time between spent asleep or spinning, in rounds that alternate the modes.

    OMP_NUM_THREADS=1 python benchmarks/policy_gap.py                    # 100 ms (the UR5e loop's 10 Hz), 2 rounds
    OMP_NUM_THREADS=1 python benchmarks/policy_gap.py --period-ms 10     # the simulated loop's 100 Hz

``sleep`` is what the UR5e loop does between ticks (``time.sleep`` to an absolute deadline); ``spin`` waits
for the same deadline in a busy loop, so the core never idles; ``back-to-back`` has no gap. What ``spin``
saves against ``sleep`` is the cost of the core waking up; what both lose against ``back-to-back`` beyond that
is the step's data (its ~3.9 MB of weights) having left the caches during the gap. Prints p50 / p99 in ms per mode and round, and the load average.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")


def timed(policy, obs, n: int, period_s: float, wait: str) -> np.ndarray:
    """``n`` step times (ms); before each step wait for the next deadline of a fixed schedule."""
    times, deadline = np.empty(n), time.perf_counter()
    for i in range(n):
        deadline += period_s
        if wait == "sleep":
            time.sleep(max(0.0, deadline - time.perf_counter()))
        elif wait == "spin":
            while time.perf_counter() < deadline:
                pass
        t0 = time.perf_counter_ns()
        policy.act(obs)
        times[i] = (time.perf_counter_ns() - t0) / 1e6
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", default=None, help="policy checkpoint (default: the shipped policy)")
    ap.add_argument("--period-ms", type=float, default=100.0, help="the schedule's period for sleep and spin")
    ap.add_argument("-n", type=int, default=300, help="timed steps per mode and round")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    if not 0.0 < args.period_ms <= 1000.0:
        ap.error(f"--period-ms must be in (0, 1000] milliseconds, got {args.period_ms}")
    if args.n < 100:
        ap.error(f"-n must be at least 100 (a p99 needs 100 samples), got {args.n}")
    import torch

    from grasptune_sdk.learn.latency import synthetic_observation
    from grasptune_sdk.learn.policy import GraspTunePolicy

    torch.set_num_threads(1)
    policy, obs = GraspTunePolicy(args.checkpoint, num_threads=1), synthetic_observation()
    for _ in range(100):
        policy.act(obs)
    print(f"load average before: {os.getloadavg()[0]:.2f}; period {args.period_ms:g} ms, n = {args.n}")
    for r in range(args.rounds):
        for wait in ("sleep", "spin", "back-to-back"):
            t = timed(policy, obs, args.n, args.period_ms / 1e3 if wait != "back-to-back" else 0.0, wait)
            print(f"round {r + 1}  {wait:13s} p50 {np.percentile(t, 50):.2f} ms  p99 {np.percentile(t, 99):.2f} ms")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
