"""Binomial statistics used in every report.

A single rate ``p = k / n`` gets the Wilson score 95 % interval

    (p + z^2 / 2n  +-  z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n),

which stays inside [0, 1] and is not degenerate at k = 0 or k = n (the normal approximation's
``p +- z sqrt(p (1 - p) / n)`` gives "100 [100, 100]" for 1 of 1). The difference of two independent
proportions keeps the paper's normal approximation ``(pa - pb) +- z sqrt(pa (1 - pa) / na + pb (1 - pb) / nb)``,
unclipped, so gains compare with the paper's; cells where either side has fewer than :data:`SMALL_N`
trials are flagged ``small_n`` (the reports mark them), since that interval is unreliable there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Z95 = 1.959963984540054
SMALL_N = 10  # fewer admitted trials than this: the report marks the cell


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of ``successes`` out of ``n`` (NaNs for n = 0)."""
    if not n:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # exact ends at k = 0 and k = n (the formula gives them up to rounding)
    return (0.0 if successes == 0 else lo, 1.0 if successes == n else hi)


@dataclass(frozen=True)
class Rate:
    """``successes`` of ``n`` with its Wilson 95 % interval (``ci95 = (low, high)``)."""

    n: int
    successes: int

    @property
    def rate(self) -> float:
        return self.successes / self.n if self.n else float("nan")

    @property
    def ci95(self) -> tuple[float, float]:
        return wilson(self.successes, self.n)

    @property
    def small_n(self) -> bool:
        return self.n < SMALL_N

    def to_json(self) -> dict:
        return {"n": self.n, "successes": self.successes, "rate": self.rate, "ci95": list(self.ci95),
                "interval": "wilson", "small_n": self.small_n}


@dataclass(frozen=True)
class Difference:
    """``a.rate - b.rate`` with the normal-approximation interval for independent binomial proportions."""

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

    @property
    def small_n(self) -> bool:
        return min(self.a.n, self.b.n) < SMALL_N

    def to_json(self) -> dict:
        return {"diff": self.diff, "ci95": list(self.ci95), "interval": "normal", "n_a": self.a.n, "n_b": self.b.n,
                "small_n": self.small_n}


@dataclass(frozen=True)
class PairedDifference:
    """The difference of two controllers' hold rates on the *same* ``n`` trials, from the discordant pairs.

    ``only_a`` trials were held by A alone, ``only_b`` by B alone. The difference is ``(only_a - only_b) / n``;
    its 95 % interval is the normal approximation for paired proportions,
    ``+- z sqrt(only_a + only_b - (only_a - only_b)^2 / n) / n``, which is much narrower than
    :class:`Difference`'s when the two agree on most trials. ``mcnemar_p`` is the exact two-sided McNemar test
    (a binomial test of ``only_a`` among the discordant trials at one half).
    """

    n: int
    only_a: int
    only_b: int

    @property
    def diff(self) -> float:
        return (self.only_a - self.only_b) / self.n if self.n else float("nan")

    @property
    def ci95(self) -> tuple[float, float]:
        if not self.n:
            return (float("nan"), float("nan"))
        d = self.only_a - self.only_b
        h = Z95 * math.sqrt(max(0.0, self.only_a + self.only_b - d * d / self.n)) / self.n
        return (self.diff - h, self.diff + h)

    @property
    def mcnemar_p(self) -> float:
        m, k = self.only_a + self.only_b, min(self.only_a, self.only_b)
        if not m:
            return 1.0
        tail = sum(math.comb(m, i) for i in range(k + 1)) / 2.0**m
        return min(1.0, 2.0 * tail)
