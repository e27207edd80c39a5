"""Per-class rates and why episodes failed (Table V, with failure modes), from a run's results.jsonl.

    python benchmarks/failure_table.py RUN_DIR [--controllers raw,scripted] [--generator vgn]

Modes (grasptune_sdk/bench/failures.py): push-out, one-sided, slip, rotation about the grasp axis, error.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from grasptune_sdk.bench.failures import MODES, failure_mode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--controllers", default="raw,scripted")
    ap.add_argument("--generator", default=None, help="only this generator's rows (default: all)")
    args = ap.parse_args()
    rows = [json.loads(l) for l in (args.run_dir / "results.jsonl").read_text().splitlines() if l.strip()]
    if args.generator:
        rows = [r for r in rows if r["generator"] == args.generator]
    ctrls = args.controllers.split(",")
    classes = sorted({r["category"] for r in rows})
    print("| class | " + " | ".join(f"{c} held" for c in ctrls) + " | " + " | ".join(f"{c} failures" for c in ctrls) + " |")
    print("|---|" + "---|" * (2 * len(ctrls)))
    totals = {c: Counter() for c in ctrls}
    for cat in classes:
        held, modes = [], []
        for c in ctrls:
            rs = [r for r in rows if r["category"] == cat and r["controller"] == c and r.get("admitted")]
            held.append(f"{sum(bool(r['stable_hold']) for r in rs)}/{len(rs)}")
            m = Counter(failure_mode(r) for r in rs if failure_mode(r))
            totals[c].update(m)
            modes.append(", ".join(f"{k} {v}" for k, v in m.most_common()) or "-")
        print(f"| {cat} | " + " | ".join(held) + " | " + " | ".join(modes) + " |")
    for c in ctrls:
        print(f"{c}: " + ", ".join(f"{m} {totals[c][m]}" for m in MODES if totals[c][m]))


if __name__ == "__main__":
    main()
