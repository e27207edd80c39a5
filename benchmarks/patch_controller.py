"""Replace one controller's rows of a finished run with a rerun of that controller alone, into a new run folder.

    grasptune eval ... --controllers grasptune --checkpoint NEW.pt --out PATCH_RUN     # same generators, seeds
    python benchmarks/patch_controller.py BASE_RUN PATCH_RUN OUT_RUN
    grasptune eval --resume OUT_RUN            # recomputes summary.json and the report from the merged rows

For a new policy measured against raw and scripted rows already run: every trial is seeded and simulated on its
own, and each controller's episode starts from the same reset, so the other controllers' rows are what a full
rerun would write. The script refuses a patch whose trials or proposals differ from the base run's (a changed
world or generator would show there). OUT_RUN's configuration is BASE_RUN's with the patch's checkpoint and its
controllers added.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from grasptune_sdk.bench.plan import row_key
from run_merge import read_config, read_rows, write_run


def main(base: str, patch: str, out: str) -> None:
    b, p, o = Path(base), Path(patch), Path(out)
    base_cfg, patch_cfg = read_config(b), read_config(p)
    base_rows, patch_rows = read_rows(b), read_rows(p)
    controllers = {r["controller"] for r in patch_rows}
    proposals = {row_key(r, base_cfg.seed): r.get("proposal") for r in base_rows}
    for r in patch_rows:
        key = row_key(r, patch_cfg.seed)
        if key not in proposals:
            sys.exit(f"patch trial {key} is not in {b}")
        if r.get("proposal") != proposals[key]:
            sys.exit(f"trial {key}: the patch's proposal differs from the base run's; the world or generator changed")
    kept = [r for r in base_rows if r["controller"] not in controllers]
    added = tuple(c for c in patch_cfg.controllers if c not in base_cfg.controllers)
    config = replace(base_cfg, checkpoint=patch_cfg.checkpoint, controllers=tuple(base_cfg.controllers) + added)
    write_run(o, config, kept + patch_rows)
    print(f"{len(kept)} rows from {b}, {len(patch_rows)} rows of {sorted(controllers)} from {p} -> {o}")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
