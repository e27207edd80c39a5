"""A fixed, open-loop grasp script for tests and benchmarks (not the Refiner: no tactile feedback).

Pre-grasp 5 cm back along the approach, approach in 0.3 s, settle, close in 0.5 s, lift 10 cm along world +z
in 1 s, hold 3 s, judge. Every phase is counted in 10 ms control ticks of :class:`~.arm.SimArm`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..geometry import translation
from ..types import BUILTIN_GRIPPER, GraspProposal, TactileFrame

if TYPE_CHECKING:  # pragma: no cover
    from .world import SimWorld

PREGRASP_BACKOFF_M = 0.05
APPROACH_TICKS, SETTLE_TICKS, CLOSE_TICKS, LIFT_TICKS, HOLD_TICKS = 30, 20, 50, 100, 300
LIFT_M = 0.10


@dataclass(frozen=True)
class ScriptedResult:
    """Verdict of one scripted grasp, with the tactile frame read right after closing."""

    held: bool
    reason: str
    closed_frame: TactileFrame


def scripted_grasp(world: "SimWorld", proposal: GraspProposal, grip_force_n: float | None = None,
                   on_tick: Callable[[str], None] | None = None) -> ScriptedResult:
    """Execute ``proposal`` open-loop and judge the 3 s hold; ``on_tick(phase)`` runs after every tick."""
    arm = world.arm
    force = world.grip_force_n if grip_force_n is None else grip_force_n
    T = np.asarray(proposal.pose)

    def tick(phase: str) -> None:
        arm.sync()
        if on_tick is not None:
            on_tick(phase)

    arm.command_fingers(BUILTIN_GRIPPER.max_opening_m, force)
    arm.move_free(T @ translation(0.0, 0.0, -PREGRASP_BACKOFF_M))
    for i in range(1, APPROACH_TICKS + 1):
        arm.servo_tcp(T @ translation(0.0, 0.0, -PREGRASP_BACKOFF_M * (1.0 - i / APPROACH_TICKS)))
        tick("approach")
    for _ in range(SETTLE_TICKS):
        tick("approach")
    arm.command_fingers(0.0, force)
    for _ in range(CLOSE_TICKS):
        tick("close")
    frame = world.tactile.read()
    for i in range(1, LIFT_TICKS + 1):
        target = T.copy()
        target[2, 3] += LIFT_M * i / LIFT_TICKS
        arm.servo_tcp(target)
        tick("lift")
    for _ in range(HOLD_TICKS):
        tick("hold")
    held, reason = world.judge_hold()
    return ScriptedResult(held, reason, frame)
