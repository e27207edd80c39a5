"""Mapping between a gripper's 0-255 command counts and physical units, loadable from JSON.

Position counts map linearly to the finger opening between two calibrated points (``count_open`` at
``width_open_m``, ``count_closed`` at ``width_closed_m``); the direction follows from which count is
larger, so grippers whose wire position is inverted need no special case. Speed and force counts map
linearly over 0-255 to ``[speed_min_m_s, speed_max_m_s]`` and ``[force_min_n, force_max_n]``.
Measure the two width points on the real gripper (calipers at two commanded counts) and save them:

    {"count_open": 0, "width_open_m": 0.085, "count_closed": 230, "width_closed_m": 0.0,
     "speed_min_m_s": 0.02, "speed_max_m_s": 0.15, "force_min_n": 20, "force_max_n": 235}
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from grasptune_sdk.errors import InvalidInputError

COUNT_MAX = 255


@dataclass(frozen=True)
class GripperCalibration:
    """Counts <-> metres, metres/second and newtons for one gripper."""

    count_open: int = 0
    width_open_m: float = 0.085
    count_closed: int = 255
    width_closed_m: float = 0.0
    speed_min_m_s: float = 0.02
    speed_max_m_s: float = 0.15
    force_min_n: float = 20.0
    force_max_n: float = 235.0

    def __post_init__(self) -> None:
        for name in ("count_open", "count_closed"):
            v = getattr(self, name)
            if not (isinstance(v, int) and 0 <= v <= COUNT_MAX):
                raise InvalidInputError(name, v, f"an integer in [0, {COUNT_MAX}]")
        if self.count_open == self.count_closed:
            raise InvalidInputError("count_closed", self.count_closed, f"a count different from count_open={self.count_open}")
        if not (math.isfinite(self.width_open_m) and self.width_open_m > self.width_closed_m >= 0.0):
            raise InvalidInputError("width_open_m", self.width_open_m, f"> width_closed_m={self.width_closed_m} >= 0")
        for lo, hi in (("speed_min_m_s", "speed_max_m_s"), ("force_min_n", "force_max_n")):
            if not (0.0 <= getattr(self, lo) < getattr(self, hi)):
                raise InvalidInputError(hi, getattr(self, hi), f"> {lo}={getattr(self, lo)} >= 0")

    @property
    def max_width_m(self) -> float:
        return self.width_open_m

    def count_for_width(self, width_m: float) -> int:
        """Position count commanding ``width_m`` (clipped to the calibrated range)."""
        if not math.isfinite(width_m):
            raise InvalidInputError("width_m", width_m, f"[{self.width_closed_m}, {self.width_open_m}] metres")
        w = min(max(width_m, self.width_closed_m), self.width_open_m)
        s = (w - self.width_open_m) / (self.width_closed_m - self.width_open_m)
        return int(round(self.count_open + s * (self.count_closed - self.count_open)))

    def width_for_count(self, count: int) -> float:
        """Finger opening (metres) at position ``count``, clipped to the calibrated widths."""
        s = (count - self.count_open) / (self.count_closed - self.count_open)
        w = self.width_open_m + s * (self.width_closed_m - self.width_open_m)
        return float(min(max(w, self.width_closed_m), self.width_open_m))

    def count_for_speed(self, speed_m_s: float) -> int:
        return _linear_count(speed_m_s, self.speed_min_m_s, self.speed_max_m_s, "speed_m_s")

    def count_for_force(self, force_n: float) -> int:
        return _linear_count(force_n, self.force_min_n, self.force_max_n, "force_n")

    @classmethod
    def from_json(cls, path: str | Path) -> "GripperCalibration":
        """Load from a JSON object with (a subset of) the field names; unknown keys are an error."""
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            raise InvalidInputError("calibration", str(path), "a readable JSON file", hint=str(exc)) from None
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise InvalidInputError("calibration", sorted(unknown), f"keys among {sorted(known)}")
        return cls(**data)

    def to_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(asdict(self), indent=2) + "\n")


def _linear_count(value: float, lo: float, hi: float, field: str) -> int:
    if not (math.isfinite(value) and value >= 0.0):
        raise InvalidInputError(field, value, f"a finite value >= 0 (mapped onto [{lo}, {hi}])")
    s = (min(max(value, lo), hi) - lo) / (hi - lo)
    return int(round(s * COUNT_MAX))


# Robotiq 2F-85 as the robotiq2f library maps it: opening (mm) = (230 - count) x 0.39, clipped to 0-85 mm
# (count 12 is 85.0 mm); speed 20-150 mm/s and force 20-235 N over 0-255 [SRC-3P, shared/specs/hardware.md 3.2].
ROBOTIQ_2F85 = GripperCalibration(count_open=12, width_open_m=0.08502, count_closed=230, width_closed_m=0.0)

# Jodell: no published unit mapping was found (shared/specs/hardware.md 3.3); this placeholder assumes
# count 0 = fully open at 50 mm. Calibrate on the real gripper and load the result with from_json.
JODELL_DEFAULT = GripperCalibration(count_open=0, width_open_m=0.050, count_closed=255, width_closed_m=0.0,
                                    speed_min_m_s=0.0, speed_max_m_s=0.1, force_min_n=0.0, force_max_n=50.0)
