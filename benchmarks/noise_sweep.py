"""Stable-hold rate against oracle proposal error: where refinement starts to matter in this world.

Runs ``grasptune eval --generator oracle`` once per error level (lateral offset in mm, yaw error scaled with
it) on the same classes and seeds, each level into its own resumable folder under ``--out``, then prints one
table and writes ``noise_sweep.png`` (rate with 95 % whiskers per controller) and ``noise_sweep.json``.

    python benchmarks/noise_sweep.py --levels 0,8,14,18,22,25,30 --trials 3 --out runs/noise_sweep
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path


def yaw_for(mm: float) -> float:
    """The yaw error (degrees) paired with a lateral error: 15 deg at 25 mm, proportional, at most 15."""
    return round(min(15.0, 0.6 * mm), 1)


def run_level(mm: float, args: argparse.Namespace) -> dict:
    out = Path(args.out) / f"{mm:g}mm"
    cmd = ["grasptune", "eval", "--generator", "oracle", "--controllers", args.controllers, "--classes", args.classes,
           "--trials", str(args.trials), "--noise-mm", f"{mm:g}", "--noise-deg", f"{yaw_for(mm):g}",
           "--workers", str(args.workers), "--json"]
    if args.checkpoint:
        cmd += ["--checkpoint", args.checkpoint]
    if (out / "run.json").exists():
        cmd = ["grasptune", "eval", "--resume", str(out), "--workers", str(args.workers), "--json"]
    else:
        cmd += ["--out", str(out)]
    done = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(done.stdout)


def plot(levels: list[float], summaries: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for name in summaries[0]["controllers"]:
        rates = [100 * s["controllers"][name]["rate"] for s in summaries]
        lo = [r - 100 * s["controllers"][name]["ci95"][0] for r, s in zip(rates, summaries)]
        hi = [100 * s["controllers"][name]["ci95"][1] - r for r, s in zip(rates, summaries)]
        ax.errorbar(levels, rates, yerr=[lo, hi], marker="o", capsize=3, label=name)
    ax.set_xlabel("oracle lateral error (mm); yaw error = min(15, 0.6 x mm) deg")
    ax.set_ylabel("P(stable hold | admitted) (%)")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="0,8,14,18,22,25,30", help="lateral errors in mm, comma-separated")
    ap.add_argument("--controllers", default="raw,scripted,grasptune")
    ap.add_argument("--classes", default="all")
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--checkpoint", default=None, help="policy checkpoint for grasptune (default: the shipped one)")
    ap.add_argument("--out", default="runs/noise_sweep")
    args = ap.parse_args()
    levels = [float(v) for v in args.levels.split(",")]
    Path(args.out).mkdir(parents=True, exist_ok=True)
    summaries = []
    for mm in levels:
        s = run_level(mm, args)
        summaries.append(s)
        cells = "  ".join(f"{k} {100 * v['rate']:5.1f}% (n={v['n']})" for k, v in s["controllers"].items())
        gains = "  ".join(f"{k} {100 * v['diff']:+.1f} [{100 * v['ci95'][0]:+.1f}, {100 * v['ci95'][1]:+.1f}]"
                          for k, v in s["comparisons"].items())
        print(f"{mm:5g} mm / {yaw_for(mm):4g} deg | {cells} | {gains}", flush=True)
    out = Path(args.out)
    plot(levels, summaries, out / "noise_sweep.png")
    (out / "noise_sweep.json").write_text(json.dumps({"levels_mm": levels, "summaries": summaries}, indent=1))
    print(f"plot: {out / 'noise_sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
