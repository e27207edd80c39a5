"""Trial results that are never lost: an append-only ``results.jsonl`` plus the run's configuration.

Each finished trial is one JSON line, flushed and fsynced before the next starts. Reading discards a
half-written last line (a kill -9 mid-write), so that trial is simply run again on resume. The run's
configuration lives in ``run.json``; starting a different run in a directory that holds another run's
results is refused, while unrelated files in the directory are left alone.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterator

from ..errors import ResultsDirError

from .rows import TrialRow

RESULTS = "results.jsonl"
RUN_CONFIG = "run.json"


class ResultsStore:
    """The results directory of one evaluation run."""

    def __init__(self, out_dir: str | os.PathLike[str]) -> None:
        self.dir = Path(out_dir)
        self.results_path = self.dir / RESULTS
        self.config_path = self.dir / RUN_CONFIG

    def open_run(self, config: dict[str, Any], resume: bool) -> None:
        """Create or re-open the run; refuse to mix two different runs in one directory."""
        self.dir.mkdir(parents=True, exist_ok=True)
        if self.config_path.exists():
            stored = json.loads(self.config_path.read_text())
            if stored != config and not resume:
                raise ResultsDirError(
                    f"{self.dir} already holds results of a different run (see {self.config_path}); "
                    "use a new --out directory, or --resume DIR to continue that run"
                )
        elif self.results_path.exists() and self.results_path.stat().st_size > 0:
            raise ResultsDirError(f"{self.results_path} exists without {RUN_CONFIG}; refusing to mix results")
        else:
            self.config_path.write_text(json.dumps(config, indent=2, sort_keys=True))
        self._truncate_partial_line()

    def load_config(self) -> dict[str, Any]:
        if not self.config_path.exists():
            raise ResultsDirError(f"{self.dir} holds no {RUN_CONFIG}: nothing to resume")
        return json.loads(self.config_path.read_text())

    def _truncate_partial_line(self) -> None:
        if not self.results_path.exists():
            return
        data = self.results_path.read_bytes()
        if data and not data.endswith(b"\n"):
            keep = data.rfind(b"\n") + 1
            with open(self.results_path, "r+b") as fh:
                fh.truncate(keep)

    def trial_rows(self, default_run_seed: int = 0) -> Iterator[TrialRow]:
        """Every complete row as a :class:`~.rows.TrialRow` (rows of runs before replicates carry no
        ``run_seed``: they get ``default_run_seed``, the run's first base seed)."""
        for i, d in enumerate(self.rows()):
            d.setdefault("run_seed", default_run_seed)
            yield TrialRow.from_json(d, where=f"{self.results_path.name} row {i + 1}")

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every complete trial row as stored (JSON objects), in file order; :meth:`trial_rows` types them."""
        if not self.results_path.exists():
            return
        with open(self.results_path, "rb") as fh:
            for line in fh:
                if not line.endswith(b"\n"):
                    break  # a half-written last line
                try:
                    yield json.loads(line)
                except json.JSONDecodeError:
                    continue

    def append(self, rows: list[TrialRow] | list[dict[str, Any]]) -> None:
        """Append rows (all controllers of one trial) durably: TrialRows from the bench, or JSON objects from a
        tool that splices stored rows."""
        payload = "".join(json.dumps(r.to_json() if isinstance(r, TrialRow) else r, sort_keys=True) + "\n"
                          for r in rows)
        with open(self.results_path, "a", encoding="utf-8") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
