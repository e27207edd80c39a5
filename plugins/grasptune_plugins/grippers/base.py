"""What the arm backend needs from a parallel gripper, and the status it reads back."""

from __future__ import annotations

import time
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


class GripperBase:
    """Shared behaviour of the built-in grippers: waiting for the fingers to stop, and the context manager.

    Subclasses implement ``status()`` and an idempotent ``close()``.
    """

    def status(self) -> GripperStatus:  # pragma: no cover - provided by subclasses
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - provided by subclasses
        raise NotImplementedError

    def wait_until_stopped(self, timeout_s: float = 5.0) -> GripperStatus:
        """Block until the fingers stop (at the target or on an object), or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        while True:
            s = self.status()
            if not s.moving or time.monotonic() > deadline:
                return s
            time.sleep(0.01)

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
