"""Built-in hardware components and commands, registered like any third-party plugin.

Components: arm ``ur5e-rtde``, grippers ``robotiq`` and ``jodell``, tactile ``xense``, camera
``realsense``; vendor SDKs are imported only when a component is built. Commands:
``grasptune run`` (one refined grasp on the real cell), ``grasptune xense calibrate`` and ``grasptune hw check``.
"""

from grasptune_sdk import hookimpl


@hookimpl
def grasptune_register(registry):
    from .arms.ur5e_rtde import UR5eRTDEArm
    from .cameras.realsense import RealSenseCamera
    from .grippers.jodell import JodellGripper
    from .grippers.robotiq import RobotiqGripper
    from .tactile.xense import XenseTactile

    registry.add("arm", UR5eRTDEArm)
    registry.add("gripper", RobotiqGripper)
    registry.add("gripper", JodellGripper)
    registry.add("tactile", XenseTactile)
    registry.add("camera", RealSenseCamera)


@hookimpl
def grasptune_add_commands(app):
    from .hw_check import add_hw_commands
    from .hw_run import run
    from .tactile.xense_calibrate import add_xense_commands

    app.command("run")(run)
    add_xense_commands(app)
    add_hw_commands(app)
