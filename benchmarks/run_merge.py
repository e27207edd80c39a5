"""Reading and writing a run folder's rows, for the scripts that merge a rerun into a finished run
(patch_classes.py, patch_controller.py). ``grasptune eval --resume OUT`` then recomputes the summary and report."""

from __future__ import annotations

import json
from pathlib import Path

from grasptune_sdk.bench.config import EvalConfig


def read_rows(run: Path) -> list[dict]:
    """Every results row of ``run`` as stored."""
    return [json.loads(line) for line in (run / "results.jsonl").read_text().splitlines() if line.strip()]


def read_config(run: Path) -> EvalConfig:
    return EvalConfig.from_json(json.loads((run / "run.json").read_text()))


def write_run(out: Path, config: EvalConfig, rows: list[dict]) -> None:
    """A run folder holding ``config`` and ``rows`` (then resumable like any other)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "run.json").write_text(json.dumps(config.to_json(), indent=2))
    with open(out / "results.jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
