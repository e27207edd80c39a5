"""What the arm backend needs from a parallel gripper, and the status it reads back."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

from grasptune_sdk.types import GripperSpec


@dataclass(frozen=True)
class GripperStatus:
    """One status poll. Widths are finger openings in metres (calibrated); ``fault`` a reason or None."""

    width_m: float
    requested_width_m: float
    position_count: int
    active: bool
    moving: bool
    object_detected: bool
    fault: str | None = None


@runtime_checkable
class ParallelGripper(Protocol):
    """A parallel-jaw gripper: non-blocking position commands with a force limit, and status polling."""

    name: ClassVar[str]
    spec: GripperSpec

    def move(self, width_m: float, force_n: float, speed_m_s: float | None = None) -> None:
        """Start moving the fingers to ``width_m`` with at most ``force_n``; returns at once."""

    def status(self) -> GripperStatus: ...

    def close(self) -> None: ...
