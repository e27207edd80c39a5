"""Replace some classes' rows of a finished run with a rerun of just those classes, into a new run folder.

    python benchmarks/patch_classes.py BASE_RUN PATCH_RUN OUT_RUN
    grasptune eval --resume OUT_RUN            # recomputes summary.json and the report from the merged rows

For a world change that only touches some classes (the realistic shapes: mustard bottle, strawberry): every
trial is seeded and simulated on its own, so the other classes' rows are what a full rerun would write
(`benchmarks/compare_rows.py` checks that on any subset). BASE_RUN's configuration is kept, its
``world_params`` rewritten as the current code defines the world.
"""

from __future__ import annotations

import sys
from pathlib import Path

from run_merge import read_config, read_rows, write_run


def main(base: str, patch: str, out: str) -> None:
    b, p, o = Path(base), Path(patch), Path(out)
    patch_rows = read_rows(p)
    classes = {r["category"] for r in patch_rows}
    kept = [r for r in read_rows(b) if r["category"] not in classes]
    # the run's config, with world_params as the current code defines its world (the patched classes' world)
    write_run(o, read_config(b), kept + patch_rows)
    print(f"{len(kept)} rows from {b}, {len(patch_rows)} rows of {sorted(classes)} from {p} -> {o}")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
