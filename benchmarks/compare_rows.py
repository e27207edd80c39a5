"""Compare two runs' results.jsonl row for row: the outcome fields of every (trial, controller) both have.

    python benchmarks/compare_rows.py runs/before runs/after

Prints how many rows match and every difference; exits 1 if any outcome differs or a row is missing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

KEY = ("generator", "category", "occlusion", "seed", "trial", "controller", "run_seed")
OUTCOME = ("admitted", "stable_hold", "reason", "phase", "refinement_steps", "final_close_trigger",
           "post_close_ready", "final_residual", "proposal", "n_proposals", "n_admitted")


def load(run_dir: Path) -> dict[tuple, dict]:
    rows = {}
    for line in (run_dir / "results.jsonl").read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            rows[tuple(r.get(k) for k in KEY)] = r
    return rows


def main(a: str, b: str) -> int:
    ra, rb = load(Path(a)), load(Path(b))
    missing = sorted(set(ra) ^ set(rb), key=str)
    diffs = []
    for key in sorted(set(ra) & set(rb), key=str):
        for field in OUTCOME:
            if ra[key].get(field) != rb[key].get(field):
                diffs.append((key, field, ra[key].get(field), rb[key].get(field)))
    same = len(set(ra) & set(rb)) - len({d[0] for d in diffs})
    print(f"{a}: {len(ra)} rows; {b}: {len(rb)} rows; {same} identical on {', '.join(OUTCOME)}")
    for key in missing:
        print(f"  only in one run: {key}")
    for key, field, va, vb in diffs:
        print(f"  {key} {field}: {va!r} != {vb!r}")
    return 1 if (missing or diffs) else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
