"""CPU cost of the VGN adapter stages: TSDF fusion, network forward, post-processing.

Run from the repository root (weights from ../shared/models or $GRASPTUNE_MODELS)::

    OMP_NUM_THREADS=1 python benchmarks/vgn_cpu_time.py --repeats 10 --threads 1

The depth views are analytic (a table plane seen by VGN's six corl2020 cameras), so no renderer is
needed; the network cost does not depend on the scene.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
import torch

from grasptune_plugins.proposals.vgn.network import load_vgn, predict
from grasptune_plugins.proposals.vgn.postprocess import select_grasps
from grasptune_plugins.proposals.vgn.tsdf import check_views, integrate

K = np.array([[540.0, 0, 320], [0, 540.0, 240], [0, 0, 1]])
WIDTH, HEIGHT = 640, 480
TABLE_Z_M = 0.05  # task frame, as VGN expects


def camera_poses() -> np.ndarray:
    """Six OpenCV-axis cameras 0.6 m from the cube centre, 30 deg from vertical (task frame = world)."""
    target = np.array([0.15, 0.15, 0.0])
    poses = []
    for phi in np.arange(6) * 2 * math.pi / 6:
        eye = target + 0.6 * np.array([0.5 * math.cos(phi), 0.5 * math.sin(phi), math.cos(math.pi / 6)])
        z = (target - eye) / np.linalg.norm(target - eye)
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = eye
        poses.append(T)
    return np.stack(poses)


def plane_depth(T_world_camera: np.ndarray) -> np.ndarray:
    """z-depth (H, W) of the plane z = TABLE_Z_M seen by one camera."""
    u, v = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    rays_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)], axis=-1)
    rays_world = rays_cam @ T_world_camera[:3, :3].T
    t = (TABLE_Z_M - T_world_camera[2, 3]) / rays_world[..., 2]  # ray parameter = camera z-depth (dir z = 1)
    return np.where(t > 0, t, 0.0).astype(np.float32)


def timed(fn, repeats: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cams = camera_poses()
    views = check_views(np.stack([plane_depth(T) for T in cams]), K, cams, np.zeros(3))
    net = load_vgn()
    t_tsdf, grid = timed(lambda: integrate(views), args.repeats)
    t_net, out = timed(lambda: predict(net, grid.values), args.repeats)
    t_post, grasps = timed(lambda: select_grasps(out, grid.values), args.repeats)
    print(f"torch threads {args.threads}, median of {args.repeats}:")
    print(f"  TSDF fusion, 6 views {WIDTH}x{HEIGHT}: {t_tsdf * 1e3:.1f} ms")
    print(f"  network forward (1x1x40^3):       {t_net * 1e3:.1f} ms")
    print(f"  post-processing:                  {t_post * 1e3:.1f} ms ({len(grasps)} grasps on a bare table)")


if __name__ == "__main__":
    main()
