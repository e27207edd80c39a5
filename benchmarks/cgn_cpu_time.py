"""CPU cost of the pure-PyTorch Contact-GraspNet on one 20000-point scene, per stage and end to end.

Run from the repository root (weights and fixture from ../shared or $GRASPTUNE_MODELS)::

    python benchmarks/cgn_cpu_time.py --repeats 5 --threads 1 2

The scene is the reference fixture's input cloud (cgn-pytorch scene 002330, 20000 points); the cost does
not depend on the content much, only on the point count. For each thread count it prints the median wall
time and the median process CPU time of: level-0 FPS, the network forward (SA, FP, heads), pose assembly,
and the whole adapter call ``from_points`` (centring, network, conversion to GraspProposals).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from grasptune_sdk.config import models_dir
from grasptune_plugins.proposals.contact_graspnet import ContactGraspNetAdapter
from grasptune_plugins.proposals.contact_graspnet.network import NUM_CANDIDATES, assemble_grasps
from grasptune_plugins.proposals.contact_graspnet.pointnet2 import farthest_point_sample


def timed(fn, repeats: int) -> tuple[float, float, object]:
    """(median wall s, median process CPU s, last result) over ``repeats`` calls."""
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()

    fixture = models_dir().parent / "fixtures" / "contact_graspnet" / "002330_reference.npz"
    with np.load(fixture) as f:
        cloud = f["input_points"]
    adapter = ContactGraspNetAdapter()
    model = adapter.network()
    points = torch.from_numpy(cloud)
    print(f"scene: {fixture.name}, {len(cloud)} points; torch {torch.__version__}; median of {args.repeats}")
    print(f"{'threads':>7}  {'stage':<12} {'wall s':>8} {'cpu s':>8}")
    for threads in args.threads:
        torch.set_num_threads(threads)
        with torch.inference_mode():
            adapter.from_points(cloud)  # warm-up: allocator, kernel selection
            fps = timed(lambda: farthest_point_sample(points, NUM_CANDIDATES), args.repeats)
            idx0 = fps[2]
            net = timed(lambda: model(points, idx0), args.repeats)
            poses = timed(lambda: assemble_grasps(net[2]), args.repeats)
        total = timed(lambda: adapter.from_points(cloud), args.repeats)
        for name, (wall, cpu, _) in (("fps", fps), ("network", net), ("poses", poses), ("from_points", total)):
            print(f"{threads:>7}  {name:<12} {wall:8.3f} {cpu:8.3f}")


if __name__ == "__main__":
    main()
