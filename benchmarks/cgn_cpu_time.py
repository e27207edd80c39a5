"""CPU cost of the pure-PyTorch Contact-GraspNet on one 20000-point scene: before / after, and per stage.

Run from the repository root (weights and fixture from ../shared or $GRASPTUNE_MODELS)::

    python benchmarks/cgn_cpu_time.py                       # baseline = main before issue 14, 1 thread
    python benchmarks/cgn_cpu_time.py --baseline HEAD~3 --repeats 9 --threads 1 2

The scene is the reference fixture's input cloud (cgn-pytorch scene 002330, 20000 points); the cost does
not depend on the content much, only on the point count. For each thread count:

* **side by side**: the whole adapter call ``from_points`` (centring, network, conversion to
  GraspProposals) in two processes, one running the ``--baseline`` revision's code (exported with
  ``git archive``) and one this checkout's, called alternately; median wall and process CPU time of each,
  the fastest wall time (the call least disturbed by other load), their ratio, and whether the two
  returned the same proposals (SHA-256 of every pose and score);
* **stages** of this checkout: level-0 FPS, the network forward (SA, FP, heads), pose assembly.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import time

import numpy as np
import torch

import sidebyside


def timed(fn, repeats: int) -> tuple[float, float, object]:
    """(median wall s, median process CPU s, last result) over ``repeats`` calls."""
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), result


def _cloud() -> np.ndarray:
    from grasptune_sdk.config import models_dir

    fixture = models_dir().parent / "fixtures" / "contact_graspnet" / "002330_reference.npz"
    with np.load(fixture) as f:
        return f["input_points"]


def serve_setup(threads: int):
    """Child side (see sidebyside.Worker): load the adapter once, then time one ``from_points`` per call."""
    from grasptune_plugins.proposals.contact_graspnet import ContactGraspNetAdapter

    torch.set_num_threads(threads)
    cloud, adapter = _cloud(), ContactGraspNetAdapter()
    adapter.from_points(cloud)  # warm-up: weights, allocator, kernel selection

    def once() -> dict:
        w0, c0 = time.perf_counter(), time.process_time()
        props = adapter.from_points(cloud)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        digest = hashlib.sha256()
        for p in props:
            digest.update(np.asarray(p.pose, dtype=np.float64).tobytes())
            digest.update(np.float64(p.score).tobytes())
        return {"wall_s": wall, "cpu_s": cpu, "n": len(props), "sha256": digest.hexdigest()[:16]}

    return once


def side_by_side(baseline: str, threads: int, repeats: int) -> None:
    env = {"OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
    old_root = sidebyside.export(baseline)
    with sidebyside.Worker(old_root, "cgn_cpu_time", {"threads": threads}, env) as old, \
            sidebyside.Worker(sidebyside.REPO, "cgn_cpu_time", {"threads": threads}, env) as new:
        runs: dict[str, list[dict]] = {"before": [], "after": []}
        for _ in range(repeats):
            runs["before"].append(old.call())
            runs["after"].append(new.call())
    med = {k: {m: statistics.median(r[m] for r in v) for m in ("wall_s", "cpu_s")} for k, v in runs.items()}
    best = {k: min(r["wall_s"] for r in v) for k, v in runs.items()}  # least disturbed by the machine's load
    same = {r["sha256"] for r in runs["before"] + runs["after"]}
    print(f"from_points, {threads} thread(s), median of {repeats} alternating calls; before = {baseline}, "
          "after = this checkout")
    print(f"  {'':8} {'wall s':>8} {'cpu s':>8} {'min wall':>9}")
    for k in ("before", "after"):
        print(f"  {k:8} {med[k]['wall_s']:8.3f} {med[k]['cpu_s']:8.3f} {best[k]:9.3f}")
    print(f"  after/before: wall {med['after']['wall_s'] / med['before']['wall_s']:.2f}, "
          f"cpu {med['after']['cpu_s'] / med['before']['cpu_s']:.2f}; proposals "
          + ("identical" if len(same) == 1 else f"DIFFER ({sorted(same)})")
          + f" ({runs['after'][0]['n']} proposals, sha256 {runs['after'][0]['sha256']})")


def stages(threads: int, repeats: int) -> None:
    from grasptune_plugins.proposals.contact_graspnet import ContactGraspNetAdapter
    from grasptune_plugins.proposals.contact_graspnet.network import NUM_CANDIDATES, assemble_grasps
    from grasptune_plugins.proposals.contact_graspnet.pointnet2 import farthest_point_sample

    torch.set_num_threads(threads)
    adapter = ContactGraspNetAdapter()
    model, points = adapter.network(), torch.from_numpy(_cloud())
    with torch.inference_mode():
        model(points, farthest_point_sample(points, NUM_CANDIDATES))  # warm-up
        fps = timed(lambda: farthest_point_sample(points, NUM_CANDIDATES), repeats)
        net = timed(lambda: model(points, fps[2]), repeats)
        poses = timed(lambda: assemble_grasps(net[2]), repeats)
    print(f"  stages of this checkout ({threads} thread(s), median of {repeats}):")
    for name, (wall, cpu, _) in (("fps", fps), ("network", net), ("poses", poses)):
        print(f"    {name:<10} wall {wall:6.3f} s  cpu {cpu:6.3f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=sidebyside.DEFAULT_BASELINE, help="git revision to compare with")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--threads", type=int, nargs="+", default=[1])
    args = parser.parse_args()
    print(f"scene 002330_reference.npz, 20000 points; torch {torch.__version__}; "
          f"load average {sidebyside.load_average()}")
    for threads in args.threads:
        side_by_side(args.baseline, threads, args.repeats)
        stages(threads, args.repeats)
    print(f"load average after: {sidebyside.load_average()}")


if __name__ == "__main__":
    main()
