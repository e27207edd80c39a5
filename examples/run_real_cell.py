"""One refined grasp on the real cell: UR5e + Robotiq 2F-85 + two Xense sensors + wrist RealSense.

Before: `grasptune hw check --arm ur5e-rtde --robot-ip IP --gripper robotiq --tactile xense --left L
--right R --camera realsense` passes, and `grasptune xense calibrate --left L --right R` wrote the
baseline with nothing touching the gels. This moves the robot: clear the workspace, e-stop at hand.

    python examples/run_real_cell.py 192.168.1.10 OG000018 OG000019 proposal.json
"""

import json
import sys

import numpy as np

from grasptune_plugins.arms.ur5e_rtde import UR5eRTDEArm
from grasptune_plugins.cameras.realsense import RealSenseCamera
from grasptune_plugins.grippers.robotiq import RobotiqGripper
from grasptune_plugins.tactile.xense import XenseTactile
from grasptune_sdk import GraspProposal
from grasptune_sdk.plugins import build_registry
from grasptune_sdk.refiner import Refiner

robot_ip, left, right, proposal_file = sys.argv[1:5]
data = json.loads(open(proposal_file).read())  # {"pose": 4x4 T_base_tcp, "width_m": ...}
proposal = GraspProposal(np.array(data["pose"]), data["width_m"], source=data.get("source", "file"))

policy = build_registry().make("policy", "scripted")  # or ("policy", "grasptune", {"checkpoint_path": ...})
gripper = RobotiqGripper(robot_ip)  # the URCap socket on the controller, port 63352

with UR5eRTDEArm(robot_ip, gripper=gripper) as arm, \
        XenseTactile(left, right, baseline="xense_baseline.npz") as tactile, \
        RealSenseCamera(hand_eye="hand_eye.npy") as camera:
    state = arm.state()
    if state.fault:
        sys.exit(f"arm not ready: {state.fault}")
    outcome = Refiner(arm, tactile, policy, camera).execute(proposal)

print(f"stable hold: {outcome.stable_hold} ({outcome.reason}); {outcome.refinement_steps} refinement ticks")
if outcome.final_residual is not None:
    dx, dy, dz, dyaw = outcome.final_residual
    print(f"final residual: dx {dx * 1e3:.1f} mm, dy {dy * 1e3:.1f} mm, dz {dz * 1e3:.1f} mm, "
          f"yaw {np.degrees(dyaw):.1f} deg")
