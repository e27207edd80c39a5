"""Execution timing of one grasp and the default (sensor-only) hold judge.

The timing follows the paper and the simulation spec: pre-grasp 5 cm back along the approach, a 0.3 s
approach, refinement ticks, 0.5 s final closure, a 10 cm lift over 1 s and a 3 s hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ExecutionTiming:
    """Durations in seconds and distances in metres for the scripted parts of an episode."""

    pregrasp_back_m: float = 0.05
    approach_s: float = 0.3
    # None: approach fully open. A narrow pre-grasp opening (width + 10 mm was tried) lands a finger on the
    # object whenever the lateral error exceeds half the margin: the screen must then reject the proposal
    # (oracle 18 mm: 16 of 100 admitted) or the approach pushes the object (docs/results.md).
    opening_margin_m: float | None = None
    final_close_s: float = 0.5
    lift_m: float = 0.10
    lift_s: float = 1.0
    hold_s: float = 3.0

    def approach_opening_m(self, width_m: float, max_opening_m: float) -> float:
        """The finger opening (metres) for the pre-grasp and approach of a proposal ``width_m`` wide."""
        if self.opening_margin_m is None:
            return float(max_opening_m)
        return float(min(width_m + self.opening_margin_m, max_opening_m))


def default_judge(arm, min_width_m: float = 0.002) -> tuple[bool, str]:
    """Judge a hold from the arm's own state: the fingers still stand apart on something.

    Real-cell outcomes are confirmed by the operator in the trial log; this is the automatic guess.
    """
    state = arm.state()
    if state.fault:
        return False, f"arm fault at end of hold: {state.fault}"
    if not math.isfinite(state.finger_width_m):
        return False, "no finger width reported: the operator must confirm the outcome"
    if state.finger_width_m <= min_width_m:
        return False, f"fingers closed on nothing (opening {state.finger_width_m * 1e3:.1f} mm)"
    return True, "held"
