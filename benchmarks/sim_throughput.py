"""Simulated trials per hour per core, with the time split between physics, tactile, depth and control.

Per-trial structure (shared/specs/simulation.md section 4): reset; approach 0.3 s; refinement 200 ticks of
5 x 2 ms physics steps with both tactile maps and a 64x64 wrist depth image every tick, and a placeholder
zero-action controller (resize both maps to 64x64, count contact areas, servo the unchanged pose); closure
0.5 s; lift 10 cm in 1 s; hold 3 s; judge. The fingers close from the first refinement tick so that most
ticks are in contact, which is what makes the tactile sensor cost what it does in a real episode.

    OMP_NUM_THREADS=1 python benchmarks/sim_throughput.py                  # 20 classes x 1 trial, both grids
    python benchmarks/sim_throughput.py --trials 3 --shapes 100x175 --categories apple banana
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from grasptune_sdk.geometry import translation  # noqa: E402
from grasptune_sdk.sim import CATEGORIES, EpisodeSpec, SimWorld  # noqa: E402

APPROACH_TICKS, REFINE_TICKS, CLOSE_TICKS, LIFT_TICKS, HOLD_TICKS = 30, 200, 50, 100, 300
PHASES = ("reset", "physics", "tactile", "depth", "control")


class Clock:
    """Accumulates wall time per phase."""

    def __init__(self) -> None:
        self.s: dict[str, float] = defaultdict(float)

    def time(self, phase: str, fn, *args):
        t = time.perf_counter()
        out = fn(*args)
        self.s[phase] += time.perf_counter() - t
        return out


def placeholder_control(frame, nominal) -> np.ndarray:
    """What a policy's preprocessing costs without the network: 64x64 maps, areas, peaks, a zero action."""
    maps = [cv2.resize(m, (64, 64), interpolation=cv2.INTER_AREA) for m in (frame.left_m, frame.right_m)]
    _areas = [(m > 1e-4).sum() for m in (frame.left_m, frame.right_m)]
    _peaks = [m.max() for m in maps]
    return nominal


def trial(world: SimWorld, category: str, seed: int, clock: Clock) -> bool:
    clock.time("reset", world.reset, EpisodeSpec(category, seed=seed))
    p = world.oracle_proposal()
    arm, T = world.arm, p.pose
    arm.command_fingers(0.116, world.grip_force_n)
    clock.time("physics", arm.move_free, T @ translation(0, 0, -0.05))
    for i in range(1, APPROACH_TICKS + 1):
        arm.servo_tcp(T @ translation(0, 0, -0.05 * (1 - i / APPROACH_TICKS)))
        clock.time("physics", arm.sync)
    arm.command_fingers(0.0, world.grip_force_n)
    for _ in range(REFINE_TICKS):
        frame = clock.time("tactile", world.tactile.read)
        clock.time("depth", world.camera.local_depth)
        target = clock.time("control", placeholder_control, frame, T)
        arm.servo_tcp(target)
        clock.time("physics", arm.sync)
    for _ in range(CLOSE_TICKS):
        clock.time("physics", arm.sync)
    for i in range(1, LIFT_TICKS + 1):
        lifted = T.copy()
        lifted[2, 3] += 0.10 * i / LIFT_TICKS
        arm.servo_tcp(lifted)
        clock.time("physics", arm.sync)
    for _ in range(HOLD_TICKS):
        clock.time("physics", arm.sync)
    return world.judge_hold()[0]


def run(shape: tuple[int, int], categories: list[str], trials: int) -> None:
    clock, held, n = Clock(), 0, 0
    t0 = time.perf_counter()
    with SimWorld(tactile_shape=shape) as world:
        for category in categories:
            for seed in range(trials):
                held += trial(world, category, seed, clock)
                n += 1
    wall = time.perf_counter() - t0
    per = {k: clock.s[k] / n for k in PHASES}
    episode = sum(per[k] for k in PHASES if k != "reset")
    print(f"\n{shape[0]}x{shape[1]} taxels/pad: {n} trials ({len(categories)} classes x {trials}), {held}/{n} held, "
          f"wall {wall:.1f} s")
    for k in PHASES:
        extra = f"  ({per[k] / REFINE_TICKS * 1000:.2f} ms/tick)" if k in ("tactile", "depth", "control") else ""
        print(f"  {k:8s} {per[k]:.3f} s/trial{extra}")
    print(f"  episode  {episode:.3f} s/trial -> {3600 / episode:,.0f} trials/h/core "
          f"({3600 / (episode + per['reset']):,.0f} including reset)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1, help="trials per class (seeds 0..n-1)")
    ap.add_argument("--shapes", nargs="+", default=["200x350", "100x175"])
    ap.add_argument("--categories", nargs="+", default=list(CATEGORIES))
    args = ap.parse_args()
    for s in args.shapes:
        r, c = (int(v) for v in s.split("x"))
        run((r, c), args.categories, args.trials)


if __name__ == "__main__":
    main()
