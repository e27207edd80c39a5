"""The world, change by change: raw and scripted after one generator in the ideal world, with each realistic
change alone, and in the realistic world (every change), on the same benchmark seeds.

    python benchmarks/world_changes.py --out runs/world_changes [--generator vgn] [--trials 3] [--workers 2]
        [--occlusion 0,0.4] [--worlds ideal,ideal+views,...] [--remove]

Each world is one `grasptune eval` run in OUT/<world> (resumable: a finished run is read, not rerun); the
table is printed as markdown and written to OUT/table.md. ``--remove`` adds the realistic world minus each
change. Changes: grasptune_sdk.world_config.CHANGES. No change was chosen for the rate it produces.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from grasptune_sdk.world_config import CHANGES


def run_world(world: str, out: Path, args) -> dict:
    run_dir = out / world.replace("+", "_plus_").replace("-", "_minus_")
    if not (run_dir / "summary.json").exists() or _pending(run_dir):
        cmd = [sys.executable, "-m", "grasptune_cli", "eval"]
        cmd += (["--resume", str(run_dir)] if (run_dir / "run.json").exists() else
                ["--world", world, "--generator", args.generator, "--controllers", "raw,scripted", "--classes", "all",
                 "--occlusion", args.occlusion, "--trials", str(args.trials), "--out", str(run_dir)])
        cmd += ["--workers", str(args.workers)]
        print(f"# {world}: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((run_dir / "summary.json").read_text())


def _pending(run_dir: Path) -> bool:
    summary = json.loads((run_dir / "summary.json").read_text())
    cfg = json.loads((run_dir / "run.json").read_text())
    expected = len(cfg["classes"]) * len(cfg["occlusions"]) * cfg["trials"] * len(cfg.get("generators", [1]))
    return summary["proposals"]["trials"] < expected


def cell(block: dict, controller: str) -> str:
    r = block["controllers"][controller]
    return f"{round(r['rate'] * r['n'])}/{r['n']}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--generator", default="vgn")
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--occlusion", default="0,0.4")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--worlds", default=None, help="comma-separated world names (default: ideal, each change, realistic)")
    ap.add_argument("--remove", action="store_true", help="also the realistic world minus each change")
    args = ap.parse_args()
    worlds = args.worlds.split(",") if args.worlds else (
        ["ideal", *[f"ideal+{c}" for c in CHANGES if c != "oracle" or args.generator == "oracle"], "realistic"]
        + ([f"realistic-{c}" for c in CHANGES] if args.remove else []))
    levels = [f"{float(x):g}" for x in args.occlusion.split(",")]
    head = ["world", *[f"raw {float(x) * 100:.0f} %" for x in levels], *[f"scripted {float(x) * 100:.0f} %" for x in levels],
            "raw pooled", "scripted pooled", "scripted - raw"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for world in worlds:
        s = run_world(world, args.out, args)
        occ = s["per_generator"][args.generator]["per_occlusion"]
        keys = {f"{float(k):g}": k for k in occ}
        d = s["comparisons"]["scripted-vs-raw"]
        row = [f"`{world}`", *[cell(occ[keys[x]], "raw") for x in levels], *[cell(occ[keys[x]], "scripted") for x in levels],
               f"{s['controllers']['raw']['rate'] * 100:.1f} %", f"{s['controllers']['scripted']['rate'] * 100:.1f} %",
               f"{d['diff'] * 100:+.1f} [{d['ci95'][0] * 100:+.1f}, {d['ci95'][1] * 100:+.1f}]"]
        lines.append("| " + " | ".join(row) + " |")
        print(lines[-1], flush=True)
    table = "\n".join(lines)
    (args.out / "table.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
