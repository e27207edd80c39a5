"""Compare two runs' results.jsonl row for row: the outcome fields of every (trial, controller) both have.

    python benchmarks/compare_rows.py runs/before runs/after
    python benchmarks/compare_rows.py --all runs/before runs/after

``--all`` compares every field of the rows read as TrialRows (a field a row does not store takes its default,
so rows from before the schema compare with rows after it), except the timing fields. Prints how many rows
match and every difference; exits 1 if any compared field differs or a row is missing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

KEY = ("generator", "category", "occlusion", "seed", "trial", "controller", "run_seed")
OUTCOME = ("admitted", "stable_hold", "reason", "phase", "refinement_steps", "final_close_trigger",
           "post_close_ready", "final_residual", "proposal", "n_proposals", "n_admitted")


from grasptune_sdk.bench.rows import TIMING_FIELDS as TIMING  # noqa: E402


def load(run_dir: Path, typed: bool = False) -> dict[tuple, dict]:
    rows = {}
    for line in (run_dir / "results.jsonl").read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            if typed:
                from grasptune_sdk.bench.rows import TrialRow

                r = {k: v for k, v in TrialRow.from_json(r).to_json().items() if k not in TIMING}
            rows[tuple(r.get(k) for k in KEY)] = r
    return rows


def differences(ra: dict[tuple, dict], rb: dict[tuple, dict], fields=None) -> tuple[list[tuple], list[tuple]]:
    """Keys in only one of two keyed row sets, and ``(key, field, a, b)`` for every differing field of the
    keys in both (``fields``: the ones compared; default every field but timing)."""
    missing = sorted(set(ra) ^ set(rb), key=str)
    diffs = []
    for key in sorted(set(ra) & set(rb), key=str):
        names = fields if fields is not None else sorted((set(ra[key]) | set(rb[key])) - set(TIMING))
        for field in names:
            if ra[key].get(field) != rb[key].get(field):
                diffs.append((key, field, ra[key].get(field), rb[key].get(field)))
    return missing, diffs


def main(a: str, b: str, every_field: bool = False) -> int:
    ra, rb = load(Path(a), every_field), load(Path(b), every_field)
    missing, diffs = differences(ra, rb, None if every_field else OUTCOME)
    same = len(set(ra) & set(rb)) - len({d[0] for d in diffs})
    what = f"every field except {', '.join(TIMING)}" if every_field else ", ".join(OUTCOME)
    print(f"{a}: {len(ra)} rows; {b}: {len(rb)} rows; {same} identical on {what}")
    for key in missing:
        print(f"  only in one run: {key}")
    for key, field, va, vb in diffs:
        print(f"  {key} {field}: {va!r} != {vb!r}")
    return 1 if (missing or diffs) else 0


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--all"]
    if len(args) != 2:
        sys.exit(__doc__)
    sys.exit(main(args[0], args[1], every_field="--all" in sys.argv[1:]))
