"""Binomial statistics used in every report (paper: normal-approximation intervals).

For a rate ``p = k / n`` the 95 % interval is ``p +- 1.96 sqrt(p (1 - p) / n)``; for the difference of two
independent proportions it is ``(pa - pb) +- 1.96 sqrt(pa (1 - pa) / na + pb (1 - pb) / nb)``, unclipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Z95 = 1.959963984540054


@dataclass(frozen=True)
class Rate:
    """``successes`` of ``n`` with its normal-approximation 95 % interval (``ci95 = (low, high)``)."""

    n: int
    successes: int

    @property
    def rate(self) -> float:
        return self.successes / self.n if self.n else float("nan")

    @property
    def ci95(self) -> tuple[float, float]:
        if not self.n:
            return (float("nan"), float("nan"))
        p = self.rate
        h = Z95 * math.sqrt(p * (1 - p) / self.n)
        return (p - h, p + h)

    def to_json(self) -> dict:
        return {"n": self.n, "successes": self.successes, "rate": self.rate, "ci95": list(self.ci95)}


@dataclass(frozen=True)
class Difference:
    """``a.rate - b.rate`` with the interval for a difference of independent binomial proportions."""

    a: Rate
    b: Rate

    @property
    def diff(self) -> float:
        return self.a.rate - self.b.rate

    @property
    def ci95(self) -> tuple[float, float]:
        if not (self.a.n and self.b.n):
            return (float("nan"), float("nan"))
        pa, pb = self.a.rate, self.b.rate
        h = Z95 * math.sqrt(pa * (1 - pa) / self.a.n + pb * (1 - pb) / self.b.n)
        return (self.diff - h, self.diff + h)

    def to_json(self) -> dict:
        return {"diff": self.diff, "ci95": list(self.ci95)}
