"""`grasptune eval --objects DIR`: time to the first trial on a fresh cache and again on a warm one, before / after.

    python benchmarks/mesh_prepare.py                        # baseline = main before issue 14
    python benchmarks/mesh_prepare.py --workers 2 --generator oracle

Writes the four meshes of ``examples/make_test_meshes.py`` to a temporary folder, then runs
``grasptune eval --objects DIR --classes all --trials 1 --controllers raw,scripted,grasptune`` with
``--workers`` workers four times: the ``--baseline`` revision's code (exported with ``git archive``) and this
checkout's, each first with an empty ``$GRASPTUNE_CACHE`` and then again with the cache the first run left,
in the order before-cold, after-cold, before-warm, after-warm. Per run it prints the seconds from launch to
the estimate line, to the start of the first trial (``finished_at - trial_wall_s`` of the earliest row) and to
the end, the estimate itself, the decomposition cache files, and the load average.
"""

from __future__ import annotations

import argparse
import atexit
import json
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import sidebyside


def run_eval(root: Path, objects: Path, cache: Path, out: Path, workers: int, generator: str) -> dict:
    cmd = [sys.executable, "-m", "grasptune_cli", "eval", "--generator", generator, "--objects", str(objects),
           "--classes", "all", "--controllers", "raw,scripted,grasptune", "--trials", "1",
           "--workers", str(workers), "--out", str(out)]
    env = sidebyside.tree_env(root, {"GRASPTUNE_CACHE": str(cache), "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"})
    t0 = time.time()
    proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen: dict[str, float | str] = {}

    def read() -> None:
        for line in proc.stderr:
            if "estimated" in line and "estimate_s" not in seen:
                seen["estimate_s"] = time.time() - t0
                m = re.search(r"~([\d.]+ (?:s|min|h)) estimated", line)
                seen["estimate"] = m.group(1) if m else line.strip()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    code = proc.wait()
    reader.join(timeout=5)
    end = time.time() - t0
    if code != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {code} (in {root})")
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines() if line.strip()]
    first = min(r["finished_at"] - r["trial_wall_s"] for r in rows) - t0
    return {"to_estimate_s": seen.get("estimate_s"), "estimate": seen.get("estimate", "?"), "to_first_trial_s": first,
            "total_s": end, "rows": len(rows), "cache_files": len(list(cache.rglob("*.npz"))),
            "held": sum(bool(r.get("stable_hold")) for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=sidebyside.DEFAULT_BASELINE, help="git revision to compare with")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--generator", default="vgn")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="grasptune-meshbench-"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    objects = tmp / "meshes"
    subprocess.run([sys.executable, str(sidebyside.REPO / "examples" / "make_test_meshes.py"), str(objects)],
                   check=True, stdout=subprocess.DEVNULL)
    roots = {"before": sidebyside.export(args.baseline), "after": sidebyside.REPO}
    print(f"grasptune eval --objects (4 meshes of examples/make_test_meshes.py) --generator {args.generator} "
          f"--classes all --trials 1 --workers {args.workers}; before = {args.baseline}, after = this checkout")
    print(f"  {'run':<14} {'estimate':>10} {'to estimate s':>14} {'to 1st trial s':>15} {'total s':>8} "
          f"{'cache files':>12}  load average")
    for phase in ("cold", "warm"):
        for side, root in roots.items():
            res = run_eval(root, objects, tmp / f"cache_{side}", tmp / f"out_{side}_{phase}", args.workers,
                           args.generator)
            to_est = "-" if res["to_estimate_s"] is None else f"{res['to_estimate_s']:.1f}"
            print(f"  {side + ' ' + phase:<14} {res['estimate']:>10} {to_est:>14} {res['to_first_trial_s']:15.1f} "
                  f"{res['total_s']:8.1f} {res['cache_files']:12d}  {sidebyside.load_average()}", flush=True)


if __name__ == "__main__":
    main()
