"""Two checkpoints of the same controller on the same trials: rates, their difference, and the discordant pairs.

    python benchmarks/paired_runs.py RUN_A RUN_B [--controller grasptune] [--controller-b scripted] [--classes a,b]

Both runs must have been made with the same generators, seeds and world (e.g. the final policy and its Stage III
warm start, `grasptune eval ... --checkpoint stage3_warm.pt`). Prints held / admitted for each, the difference
with the benchmark's normal-approximation interval (independent proportions, as every table here), the
trials only one of the two held, and the paired interval and exact McNemar p from those discordant trials
(`bench.stats.PairedDifference`: the sharper test, since both ran the same trials).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from grasptune_sdk.bench.stats import Difference, PairedDifference, Rate


def _held(run: Path, controller: str) -> dict[tuple, bool]:
    out = {}
    for line in (run / "results.jsonl").read_text().splitlines():
        r = json.loads(line) if line.strip() else None
        if r and r["controller"] == controller and r.get("admitted"):
            out[(r["generator"], r["category"], r["occlusion"], r["seed"])] = bool(r["stable_hold"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path)
    ap.add_argument("run_b", type=Path)
    ap.add_argument("--controller", default="grasptune")
    ap.add_argument("--controller-b", default=None, help="the controller of RUN_B (default: --controller)")
    ap.add_argument("--classes", default="", help="only these classes, comma-separated (default: all)")
    args = ap.parse_args()
    a, b = _held(args.run_a, args.controller), _held(args.run_b, args.controller_b or args.controller)
    if args.classes:
        keep = set(args.classes.split(","))
        a, b = ({k: v for k, v in held.items() if k[1] in keep} for held in (a, b))
    if set(a) != set(b):
        raise SystemExit(f"the runs' admitted trials differ ({len(a)} vs {len(b)}): not the same trials")
    ra, rb = Rate(len(a), sum(a.values())), Rate(len(b), sum(b.values()))
    d = Difference(ra, rb)
    only_a = sum(a[k] and not b[k] for k in a)
    only_b = sum(b[k] and not a[k] for k in a)
    print(f"{args.run_a}: {ra.successes}/{ra.n} = {ra.rate:.1%}")
    print(f"{args.run_b}: {rb.successes}/{rb.n} = {rb.rate:.1%}")
    lo, hi = d.ci95
    print(f"A - B: {d.diff * 100:+.1f} points [{lo * 100:+.1f}, {hi * 100:+.1f}]; held by A only {only_a}, "
          f"by B only {only_b}")
    pd = PairedDifference(len(a), only_a, only_b)
    plo, phi = pd.ci95
    print(f"paired: {pd.diff * 100:+.1f} points [{plo * 100:+.1f}, {phi * 100:+.1f}]; exact McNemar p = {pd.mcnemar_p:.3g}")


if __name__ == "__main__":
    main()
