"""``grasptune eval --record-failures N``: replays of a run's first N failing episodes, kept beside the report.

Files go to ``RUN_DIR/replays/`` with ``index.json`` listing them (paths relative to the run directory, so
report.html links work when the folder is moved). Resumable: episodes already in the index are not replayed again.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Callable

from .trial import RunRows, replay_trial

REPLAYS = "replays"
INDEX = "index.json"


def replay_name(key: str, controller: str) -> str:
    """A file stem for a trial key and controller (``oracle/apple/0/3`` + ``raw`` -> ``oracle_apple_0_3__raw``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{key}__{controller}")


def load_index(run_dir: str | Path) -> list[dict]:
    path = Path(run_dir) / REPLAYS / INDEX
    return json.loads(path.read_text()) if path.is_file() else []


def record_failures(run_dir: str | Path, n: int, every: int = 4,
                    log: Callable[[str], None] = lambda m: None) -> list[dict]:
    """Replay the first ``n`` failing episodes (results-file order) into ``RUN_DIR/replays``; returns the index."""
    from ..bench.runner import TrialWorker

    run_dir = Path(run_dir)
    run = RunRows.load(run_dir)
    index = load_index(run_dir)
    done = {(e["key"], e["controller"]) for e in index}
    worker = None
    for row in run.failing()[:max(0, n)]:
        key, ctrl = run.key(row), row["controller"]
        if (key, ctrl) in done:
            continue
        worker = worker or TrialWorker(run.config, str(run_dir.resolve()))
        stem = run_dir / REPLAYS / replay_name(key, ctrl)
        result = replay_trial(run_dir, key, stem.with_suffix(".mp4"), ctrl, every=every, run=run, worker=worker)
        log(f"replayed {key} ({ctrl}): {'matches' if result.matches else 'DOES NOT match'} the results row; "
            f"{result.frames} frames in {result.wall_s:.0f} s")
        index.append({"key": key, "controller": ctrl, "reason": row.get("reason", ""), "matches": result.matches,
                      "mismatches": {k: list(v) for k, v in result.mismatches.items()},
                      **{kind: str(p.relative_to(run_dir)) for kind, p in result.files.items()}})
        (run_dir / REPLAYS / INDEX).write_text(json.dumps(index, indent=1))
    return index
