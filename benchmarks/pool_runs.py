"""Pool the controllers' counts of several finished runs (for example the four held-out folds, each its own run).

    python benchmarks/pool_runs.py runs15/heldout_A runs15/heldout_B runs15/heldout_C runs15/heldout_D
    python benchmarks/pool_runs.py runs15/hard_heldout_{A,B,C,D} --against scripted

Per run and pooled, it prints each controller's held / admitted with the Wilson interval, and every other
controller minus ``--against`` (default raw) with the benchmark's interval for a difference of independent
proportions (``bench.stats.Difference``), the one every report uses. The runs' trials must be disjoint (the
folds' classes are), so their counts add.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from grasptune_sdk.bench.stats import Difference, Rate


def controller_rates(run: Path) -> dict[str, Rate]:
    """Each controller's admitted trials and holds, from ``run/summary.json``."""
    summary = json.loads((run / "summary.json").read_text())
    return {name: Rate(n=c["n"], successes=c["successes"]) for name, c in summary["controllers"].items()}


def pooled(rates: list[dict[str, Rate]]) -> dict[str, Rate]:
    """Summed counts of the controllers every run has."""
    names = [n for n in rates[0] if all(n in r for r in rates)]
    return {n: Rate(n=sum(r[n].n for r in rates), successes=sum(r[n].successes for r in rates)) for n in names}


def _pts(x: float) -> str:
    return f"{100 * x:+.1f}"


def line(label: str, rates: dict[str, Rate], against: str) -> str:
    cells = [f"{n} {r.successes}/{r.n}" for n, r in rates.items()]
    if against in rates:
        for n, r in rates.items():
            if n != against:
                d = Difference(r, rates[against])
                lo, hi = d.ci95
                cells.append(f"{n}-{against} {_pts(d.diff)} [{_pts(lo)}, {_pts(hi)}]")
    return f"{label:24s} " + " | ".join(cells)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="finished run folders (each with summary.json)")
    ap.add_argument("--against", default="raw", help="the controller the others are compared with")
    args = ap.parse_args()
    per_run = [controller_rates(r) for r in args.runs]
    for run, rates in zip(args.runs, per_run):
        print(line(run.name, rates, args.against))
    print(line("pooled", pooled(per_run), args.against))


if __name__ == "__main__":
    main()
