"""The tactile read before and after issue 14, side by side on the same states: full native sensor vs pad-only.

One scripted episode per class on the oracle's proposal in the default (realistic) world. At every tactile read
both paths run on the same physics state, in alternating order: ``SimTactile.full_sensor_maps`` (one plain
``mj_forward`` with sensors on, the read before issue 14) and ``SimTactile._exact_maps`` (the finger links'
collisions off while the sensor runs, no taxel pass without pad contact, then a sensorless ``mj_forward``).
Prints the mean milliseconds per read of each, split by what touched the fingers, and checks that every map is
bit-identical (exit 1 otherwise).

    OMP_NUM_THREADS=1 python benchmarks/tactile_read.py
    python benchmarks/tactile_read.py --classes apple,banana
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

import sidebyside  # noqa: E402
from grasptune_sdk.controllers import ScriptedController  # noqa: E402
from grasptune_sdk.refiner import Refiner  # noqa: E402
from grasptune_sdk.sim import CATEGORIES, EpisodeSpec, SimWorld  # noqa: E402
from grasptune_sdk.sim.tactile import SimTactile  # noqa: E402


def contact_kind(world: SimWorld) -> str:
    """What touches the fingers now (from the contact set of the full model's last forward)."""
    d, ids = world.data, world.ids
    geoms = d.contact.geom[: d.ncon]
    if np.isin(geoms, ids.pad_geoms).any():
        return "pad contact"
    if np.isin(geoms, ids.finger_link_geoms).any():
        return "finger link only"
    return "no finger contact"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--classes", default="all", help="'all' or comma-separated categories")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    classes = list(CATEGORIES) if args.classes == "all" else args.classes.split(",")
    times: dict[str, dict[str, list[float]]] = defaultdict(lambda: {"full": [], "pad-only": []})
    mismatches, reads = 0, 0
    pad_only = SimTactile._exact_maps

    def timed_read(self: SimTactile):
        nonlocal mismatches, reads
        reads += 1
        order = ("full", "pad-only") if reads % 2 else ("pad-only", "full")
        out = {}
        for path in order:
            t = time.perf_counter()
            out[path] = self.full_sensor_maps() if path == "full" else pad_only(self)
            elapsed = time.perf_counter() - t
            if path == "full":
                kind = contact_kind(self._world)
            out[path + "_s"] = elapsed
        for path in ("full", "pad-only"):
            times[kind][path].append(out[path + "_s"])
        mismatches += sum(not np.array_equal(a.view(np.uint32), b.view(np.uint32))
                          for a, b in zip(out["full"], out["pad-only"]))
        return out["pad-only"]

    SimTactile._exact_maps = timed_read
    print(f"load average before: {sidebyside.load_average()}", flush=True)
    with SimWorld() as world:
        for i, category in enumerate(classes):
            scene = world.reset(EpisodeSpec(category, seed=args.seed * 1000 + i))
            try:
                proposal = world.oracle_proposal()
            except Exception as exc:  # e.g. the softball: no grasp fits the gripper
                print(f"  {category}: skipped ({type(exc).__name__})")
                continue
            Refiner(world.arm, world.tactile, ScriptedController(), world.camera, grip_force_n=scene.grip_force_n,
                    judge=world.judge_hold).execute(proposal)
    print(f"\n{len(classes)} scripted episodes, one read = both pads; ms per read, mean")
    print(f"  {'fingers touched by':20} {'reads':>6} {'full':>8} {'pad-only':>9}")
    total = {"full": 0.0, "pad-only": 0.0}
    for kind, t in sorted(times.items()):
        n = len(t["full"])
        print(f"  {kind:20} {n:6d} {np.mean(t['full']) * 1e3:8.2f} {np.mean(t['pad-only']) * 1e3:9.2f}")
        for path in total:
            total[path] += sum(t[path])
    n = sum(len(t["full"]) for t in times.values())
    print(f"  {'all':20} {n:6d} {total['full'] / n * 1e3:8.2f} {total['pad-only'] / n * 1e3:9.2f}"
          f"   pad-only / full: {total['pad-only'] / total['full']:.2f}")
    print(f"  maps bit-identical: {'yes' if mismatches == 0 else f'NO ({mismatches} differ)'}")
    print(f"load average after: {sidebyside.load_average()}")
    return 1 if mismatches else 0


if __name__ == "__main__":
    sys.exit(main())
