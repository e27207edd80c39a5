"""Latency of the 10 Hz hardware loop: the Refiner's own ticks on the real backends, per stage, p50 / p99.

Every device is the real backend class talking its real protocol to a loopback fake: ur5e-rtde over
ur_rtde to the fake UR controller (child process), robotiq over the URCap socket, xense over the fake
xensesdk module, realsense over the fake pyrealsense2 module. The split comes from the Refiner's
StepRecord.latency_s: tactile acquisition, depth, preprocessing (contact features, closure schedule,
arm/gripper state, observation), policy inference, command (envelope, servo target, gripper command),
and sync (waiting out the 0.1 s period). What it measures is this software on this machine; the fakes
answer in microseconds where a real Xense, RealSense or URCap takes milliseconds.

    OMP_NUM_THREADS=1 python benchmarks/hw_loop_latency.py --ticks 100 [--policy scripted] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

STAGES = ("tactile_s", "depth_s", "preprocess_s", "policy_s", "command_s", "sync_s")


def build_policy(kind: str, checkpoint: str | None):
    from grasptune_sdk.plugins import build_registry

    registry = build_registry()
    if kind != "grasptune":
        return registry.make("policy", kind)
    if checkpoint is None:  # inference cost does not depend on the weights
        from grasptune_sdk.learn.latency import untrained_checkpoint

        checkpoint = str(untrained_checkpoint(Path(tempfile.mkdtemp()) / "untrained.pt"))
    return registry.make("policy", "grasptune", {"checkpoint_path": checkpoint, "num_threads": 1})


def run(ticks: int, policy_kind: str, checkpoint: str | None) -> dict:
    from grasptune_sdk.geometry import translation
    from grasptune_sdk.refiner import Refiner
    from grasptune_sdk.testing.fake_pyrealsense2 import FakeRealSense
    from grasptune_sdk.testing.fake_xensesdk import FakeXenseBus
    from grasptune_sdk.testing.robotiq_server import FakeRobotiq
    from grasptune_sdk.testing.rtde_server import FakeURController
    from grasptune_sdk.types import GraspProposal
    from grasptune_plugins.arms.ur5e_rtde import UR5eRTDEArm
    from grasptune_plugins.cameras.realsense import RealSenseCamera
    from grasptune_plugins.grippers.robotiq import RobotiqGripper
    from grasptune_plugins.tactile.xense import XenseTactile

    bus = FakeXenseBus()
    bus.attach("OG000018", cam_id=0, fps=30.0)
    bus.attach("OG000019", cam_id=2, fps=30.0, phase_s=0.01)
    cams = FakeRealSense()
    cams.attach("555", lambda t: np.full((480, 640), 300, np.uint16))
    sys.modules["xensesdk"], sys.modules["pyrealsense2"] = bus.module(), cams.module()
    policy = build_policy(policy_kind, checkpoint)
    records, periods = [], []
    with FakeURController() as ur, FakeRobotiq(object_count=120) as fake_gripper:
        arm = UR5eRTDEArm(ur.host, gripper=RobotiqGripper(fake_gripper.host, fake_gripper.port))
        with arm, XenseTactile("OG000018", "OG000019") as tactile, RealSenseCamera("555") as camera:
            refiner = Refiner(arm, tactile, policy, camera)
            # a grasp 5 cm below the TCP: the pre-grasp is where the arm already is
            proposal = GraspProposal(arm.state().tcp_pose_base @ translation(0.0, 0.0, 0.05), 0.04)
            while len(records) < ticks:
                if refiner.begin(proposal) is None:
                    break
                last = time.perf_counter()
                while not refiner.done and len(records) < ticks:
                    result = refiner.step()
                    now = time.perf_counter()
                    periods.append(now - last)
                    last = now
                    records.append(result.record.latency_s)
                arm.stop()
    return summarise(records, periods, policy_kind)


def summarise(records: list[dict], periods: list[float], policy_kind: str) -> dict:
    out = {"policy": policy_kind, "ticks": len(records), "stages_ms": {}}
    for stage in STAGES:
        values = np.array([r.get(stage, np.nan) for r in records]) * 1e3
        values = values[np.isfinite(values)]
        if values.size:
            out["stages_ms"][stage[:-2]] = {"p50": float(np.percentile(values, 50)), "p99": float(np.percentile(values, 99))}
    compute = np.array([sum(r.get(s, 0.0) for s in STAGES if s != "sync_s") for r in records]) * 1e3
    out["compute_ms"] = {"p50": float(np.percentile(compute, 50)), "p99": float(np.percentile(compute, 99))}
    tick = np.array(periods[1:]) * 1e3
    out["tick_period_ms"] = {"p50": float(np.percentile(tick, 50)), "p99": float(np.percentile(tick, 99))} if tick.size else {}
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=100)
    parser.add_argument("--policy", default="grasptune", choices=("grasptune", "scripted"))
    parser.add_argument("--checkpoint", default=None, help="grasptune policy checkpoint (default: untrained weights)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    result = run(args.ticks, args.policy, args.checkpoint)
    if args.json:
        print(json.dumps(result))
        return
    print(f"{result['ticks']} ticks, policy {result['policy']}")
    for stage, v in {**result["stages_ms"], "compute (all but sync)": result["compute_ms"],
                     "tick period": result["tick_period_ms"]}.items():
        print(f"  {stage:24s} p50 {v['p50']:8.2f} ms   p99 {v['p99']:8.2f} ms")


if __name__ == "__main__":
    main()
