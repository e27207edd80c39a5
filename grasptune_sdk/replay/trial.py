"""Replaying one trial of an evaluation run: find its results row, re-run it through the bench, compare, record.

A trial key is ``GENERATOR/CATEGORY/OCCLUSION/INDEX`` (e.g. ``oracle/apple/0/3``), prefixed ``FOLD:`` in a
held-out run and suffixed ``@RUN_SEED`` when the run has several seeds; any trailing part of it that names one
trial is accepted (``apple/0/3``). The replay runs :meth:`~grasptune_sdk.bench.runner.TrialWorker.run_trial` on the
row's recorded proposal and episode seed, with an :class:`~.recorder.EpisodeRecorder` attached to the Refiner.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..bench.config import EvalConfig
from ..bench.plan import Trial
from ..bench.results import ResultsStore
from ..bench.rows import TrialRow
from ..errors import InvalidInputError

COMPARED = ("stable_hold", "reason", "phase", "refinement_steps", "final_close_trigger", "post_close_ready",
            "final_residual")


def trial_key(row: dict, several_seeds: bool = False) -> str:
    """The key of a results row's trial (see the module docstring)."""
    key = f"{row['generator']}/{row['category']}/{float(row['occlusion']):g}/{row['trial']}"
    if row.get("fold"):
        key = f"{row['fold']}:{key}"
    return f"{key}@{row.get('run_seed', 0)}" if several_seeds else key


def _matches(full: str, wanted: str) -> bool:
    return full == wanted or full.endswith("/" + wanted) or full.split(":", 1)[-1] == wanted


@dataclass(frozen=True)
class RunRows:
    """A run's configuration and rows, for looking trials up."""

    config: EvalConfig
    rows: list[dict]

    @classmethod
    def load(cls, run_dir: str | Path) -> "RunRows":
        store = ResultsStore(run_dir)
        return cls(EvalConfig.from_json(store.load_config()), list(store.rows()))

    @property
    def several_seeds(self) -> bool:
        return len(self.config.seeds) > 1

    def key(self, row: dict) -> str:
        return trial_key(row, self.several_seeds)

    def find(self, key: str, controller: str | None = None) -> dict:
        """The row of trial ``key`` for ``controller`` (default: its first failing controller, else the last)."""
        hits: dict[str, list[dict]] = {}
        for r in self.rows:
            if _matches(self.key(r), key):
                hits.setdefault(self.key(r), []).append(r)
        if len(hits) != 1:
            sample = ", ".join(sorted({self.key(r) for r in self.rows})[:8])
            raise InvalidInputError("trial", key, f"one trial key of this run, e.g. {sample}" if not hits else
                                    f"a key naming one trial, not {len(hits)}: {', '.join(sorted(hits)[:6])}")
        rows = next(iter(hits.values()))
        by_ctrl = {r["controller"]: r for r in rows}
        if controller is not None:
            if controller not in by_ctrl:
                raise InvalidInputError("controller", controller, ", ".join(by_ctrl))
            return by_ctrl[controller]
        ordered = [by_ctrl[c] for c in self.config.controllers if c in by_ctrl]
        failing = [r for r in ordered if not r.get("stable_hold")]
        return (failing or ordered)[0 if failing else -1]

    def failing(self) -> list[dict]:
        """Rows whose episode ran and did not hold, in file order."""
        return [r for r in self.rows if r.get("admitted") and not r.get("error") and not r.get("stable_hold")]


def trial_of(row: dict, config: EvalConfig) -> Trial:
    return Trial(row["generator"], row["category"], float(row["occlusion"]), int(row["trial"]), int(row["seed"]),
                 int(row.get("run_seed", config.seed)), row.get("fold", ""))


@dataclass(frozen=True)
class ReplayResult:
    """What a replay did: the recorded and replayed rows, whether they agree, and the files written."""

    key: str
    controller: str
    recorded: dict
    replayed: dict
    mismatches: dict[str, tuple[Any, Any]]
    files: dict[str, Path] = field(default_factory=dict)
    frames: int = 0
    wall_s: float = 0.0

    @property
    def matches(self) -> bool:
        return not self.mismatches

    def to_json(self) -> dict:
        return {"key": self.key, "controller": self.controller, "matches": self.matches,
                "recorded": {k: self.recorded.get(k) for k in COMPARED},
                "replayed": {k: self.replayed.get(k) for k in COMPARED},
                "mismatches": {k: list(v) for k, v in self.mismatches.items()},
                "files": {k: str(v) for k, v in self.files.items()}, "frames": self.frames, "wall_s": self.wall_s}


def compare(recorded: dict, replayed: dict) -> dict[str, tuple[Any, Any]]:
    """Fields of :data:`COMPARED` that differ (exactly: JSON keeps every float bit)."""
    return {k: (recorded.get(k), replayed.get(k)) for k in COMPARED if recorded.get(k) != replayed.get(k)}


def replay_trial(run_dir: str | Path, key: str, out: str | Path, controller: str | None = None, every: int = 4,
                 video: bool = True, rerun: bool = True, run: RunRows | None = None, worker=None,
                 scene_size: tuple[int, int] = (480, 360)) -> ReplayResult:
    """Re-simulate trial ``key`` of the run in ``run_dir`` and write ``out`` (.mp4) and ``out`` with .rrd.

    ``every``: capture every N-th control tick outside refinement (4 = 25 frames per simulated second, the
    video's rate; refinement ticks are all captured); ``scene_size`` the offscreen render (width, height) in px.
    ``worker`` (a :class:`~grasptune_sdk.bench.runner.TrialWorker` of this run) is reused when given.
    """
    from ..bench.runner import TrialWorker
    from .recorder import EpisodeRecorder
    from .scene_view import SceneView

    t0 = time.perf_counter()
    run = run or RunRows.load(run_dir)
    row = run.find(key, controller)
    if not row.get("admitted") or "proposal" not in row:
        raise InvalidInputError("trial", key, "a trial with an admitted proposal (this one executed nothing: "
                                f"{row.get('reason', '')})")
    worker = worker or TrialWorker(run.config, str(Path(run_dir).resolve()))
    view = SceneView(worker.world, *scene_size) if video else None
    recorder = EpisodeRecorder(worker.world, every=every, render=video, view=view)
    replayed = worker.run_trial(trial_of(row, run.config), [row["controller"]], recorded=TrialRow.from_json(row),
                                observer=recorder)[0].to_json()
    rec = recorder.recording
    full_key = run.key(row)
    title = f"{full_key}  {row['controller']}  recorded: {'held' if row.get('stable_hold') else 'failed'}"
    out = Path(out)
    base = str(out.with_suffix("") if out.suffix.lower() in (".mp4", ".rrd") else out)
    files: dict[str, Path] = {}
    if video:
        from .video import write_mp4

        files["mp4"] = write_mp4(rec.frames, base + ".mp4", title)
    if rerun:
        from .rerun_log import write_rrd

        files["rrd"] = write_rrd(rec, base + ".rrd", title)
    return ReplayResult(full_key, row["controller"], row, replayed, compare(row, replayed), files, len(rec.frames),
                        time.perf_counter() - t0)
