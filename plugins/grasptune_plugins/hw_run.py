"""``grasptune run``: one refined grasp on the real cell (UR5e + gripper + Xense pair + RealSense).

The proposal comes either as a GraspProposal JSON (``{"pose": 4x4 base frame, "width_m": ...}``) or as a
generator's saved output converted by a proposal adapter with the camera's base-frame pose from the
hand-eye calibration. Components are built through the plugin registry, so third-party arms, grippers
or sensors work the same way. Nothing moves without ``--yes``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

from grasptune_sdk.errors import GraspTuneError
from grasptune_sdk.types import GraspProposal


def hardware_registry():
    """The registry, with the built-in hardware plugin even before its entry point is installed."""
    from grasptune_sdk.plugins import build_registry, get_plugin_manager

    from . import hardware

    pm = get_plugin_manager()
    if not pm.is_registered(hardware) and "ur5e-rtde" not in build_registry(pm).names("arm"):
        pm.register(hardware)
    return build_registry(pm)


def load_proposal(path: Path, adapter: str, camera, arm, registry) -> GraspProposal:
    """The best proposal from ``path``: a GraspProposal JSON, or a generator output read by ``adapter``."""
    if not adapter:
        data = json.loads(path.read_text())
        return GraspProposal(np.array(data["pose"]), data["width_m"], data.get("score", 1.0), data.get("source", "file"))
    camera_pose = camera.camera_pose_base(arm.state().tcp_pose_base) if camera is not None else None
    proposals = registry.create("proposal", adapter).from_file(str(path), camera_pose=camera_pose)
    if not proposals:
        raise GraspTuneError(f"{adapter} found no proposal in {path}")
    return max(proposals, key=lambda p: p.score)


def run(proposal: Path = typer.Option(..., help="GraspProposal JSON, or a generator output with --adapter"),
        adapter: str = typer.Option("", help="proposal adapter for a generator output (graspnet, vgn, ...)"),
        robot_ip: str = typer.Option(..., help="UR controller address"),
        gripper: str = typer.Option("robotiq", help="robotiq or jodell"),
        gripper_port: int = typer.Option(63352, help="Robotiq URCap port on the robot"),
        serial_port: str = typer.Option("", help="Jodell RS-485 device"),
        gripper_calibration: str = typer.Option("", help="gripper calibration JSON"),
        left: str = typer.Option(..., help="left Xense serial"), right: str = typer.Option(..., help="right Xense serial"),
        baseline: Path = typer.Option(Path("xense_baseline.npz"), help="from 'grasptune xense calibrate'"),
        camera_serial: str = typer.Option("", help="RealSense serial (default: the only one)"),
        hand_eye: str = typer.Option("", help="hand-eye calibration .npy/.json (T_tcp_camera)"),
        policy: str = typer.Option("grasptune", help="policy name (grasptune, scripted, raw)"),
        checkpoint: str = typer.Option("", help="checkpoint for the grasptune policy"),
        grip_force_n: float = typer.Option(10.0, help="grip force limit, newtons"),
        yes: bool = typer.Option(False, "--yes", help="really move the robot")) -> None:
    """Execute one refined grasp on the real cell and print its outcome as JSON."""
    from grasptune_sdk.refiner import Refiner

    if not yes:
        typer.echo("error: this moves the robot; clear the workspace, keep the e-stop at hand and pass --yes", err=True)
        raise typer.Exit(2)
    reg = hardware_registry()
    try:
        grip_kwargs = {"calibration": gripper_calibration or None}
        grip = (reg.create("gripper", "jodell", port=serial_port, **grip_kwargs) if gripper == "jodell"
                else reg.create("gripper", "robotiq", host=robot_ip, port=gripper_port, **grip_kwargs))
        with reg.create("arm", "ur5e-rtde", robot_ip=robot_ip, gripper=grip) as arm, \
             reg.create("tactile", "xense", left=left, right=right, baseline=baseline) as tactile, \
             reg.create("camera", "realsense", serial=camera_serial or None, hand_eye=hand_eye or None) as camera:
            pol = reg.create("policy", policy, **({"checkpoint_path": checkpoint} if checkpoint else {}))
            target = load_proposal(proposal, adapter, camera, arm, reg)
            outcome = Refiner(arm, tactile, pol, camera, grip_force_n=grip_force_n).execute(target)
    except GraspTuneError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1)
    typer.echo(json.dumps({"stable_hold": outcome.stable_hold, "reason": outcome.reason, "phase": outcome.phase.value,
                           "refinement_steps": outcome.refinement_steps, "final_residual":
                           None if outcome.final_residual is None else outcome.final_residual.tolist(),
                           "final_close_trigger": outcome.final_close_trigger}))
