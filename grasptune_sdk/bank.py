"""The proposal bank: which of a generator's proposals are admitted to execution, and why the others are not.

One function, :func:`select`, is used by every site that chooses a proposal: the eval runner, demonstration
collection (and so the RL env), ``grasptune propose --scene`` and ``grasptune run``. It keeps the generator's
order (adapters return proposals best first; :func:`rank_by_score` orders a saved output that is not), asks
``screen`` about each, and returns a typed :class:`Selection`. The screen is the caller's: the simulated
world's collision/reachability check (which uses the Refiner's own :class:`~grasptune_sdk.execution.ExecutionTiming`)
or, on a real cell without a scene model, :func:`width_screen`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

from .types import GraspProposal, GripperSpec


@dataclass(frozen=True)
class ScreenResult:
    """Whether a proposal is admitted to execution, and why not when it is not."""

    admitted: bool
    reason: str


Screen = Callable[[GraspProposal], ScreenResult]


@dataclass(frozen=True)
class Selection:
    """The screened proposals: ``admitted`` in the generator's order, ``n`` produced, ``reasons`` one per rejected one."""

    admitted: tuple[GraspProposal, ...]
    n: int
    n_admitted: int
    reasons: tuple[str, ...]

    @property
    def best(self) -> GraspProposal | None:
        """The proposal to execute: the first admitted one (None when none was)."""
        return self.admitted[0] if self.admitted else None

    @property
    def rejection(self) -> str:
        """Why nothing was admitted (the first proposal's reason); "" when something was or none was produced."""
        return self.reasons[0] if (self.reasons and not self.admitted) else ""


def select(proposals: Iterable[GraspProposal], screen: Screen) -> Selection:
    """Screen every proposal, in order, with ``screen``; none is dropped without a reason."""
    proposals = list(proposals)
    admitted, reasons = [], []
    for p in proposals:
        verdict = screen(p)
        if verdict.admitted:
            admitted.append(p)
        else:
            reasons.append(verdict.reason)
    return Selection(tuple(admitted), len(proposals), len(admitted), tuple(reasons))


def rank_by_score(proposals: Iterable[GraspProposal]) -> list[GraspProposal]:
    """Best score first (stable: equal scores keep their order), for saved outputs in file order."""
    return sorted(proposals, key=lambda p: -p.score)


def width_screen(gripper: GripperSpec) -> Screen:
    """The screen of a cell with no scene model: the proposal's width must fit ``gripper``'s opening (metres)."""

    def screen(p: GraspProposal) -> ScreenResult:
        if p.width_m > gripper.max_opening_m:
            return ScreenResult(False, f"width {p.width_m:.3f} m exceeds the {gripper.max_opening_m} m opening")
        return ScreenResult(True, "admitted")

    return screen
