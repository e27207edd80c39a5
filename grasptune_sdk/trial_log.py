"""Real-robot trial logs: one JSON line per executed trial, with the operator-confirmed outcome.

``grasptune run`` appends a :class:`TrialRecord` to a :class:`TrialLog` after each real grasp: what ran
(generator, operator-given category, controller, policy seed, trial id, the proposal), what the Refiner
reported (phase, reason, refinement steps, final residual), the automatic judge's guess, and the
operator's answer to "Stable hold for 3 s?" with a note. Only the operator's ``stable_hold`` counts.

:func:`summarize_logs` turns one or more logs into exactly the document
:func:`grasptune_sdk.bench.summary.summarize` makes for a simulated run (rates, 95 % intervals,
per-generator / per-class blocks), so the paper's real-robot tables come out of the same code.
Each record becomes one results row with ``occlusion`` 0.0 (the real protocol is a clean tabletop) and
``seed`` = the trial id: runs that share a trial id (the same placement executed by two controllers)
count as one trial in the proposal statistics, like a paired simulated trial.

numpy/json only: readable on any machine, no robot stack needed.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from .errors import GraspTuneError

if TYPE_CHECKING:  # pragma: no cover
    from .bench.rows import TrialRow

SCHEMA = 1
# paper order: baselines first, so comparisons read "grasptune-vs-raw"
CONTROLLER_ORDER = ("raw", "scripted", "grasptune")
_REQUIRED: dict[str, type] = {
    "trial_id": str, "generator": str, "category": str, "controller": str, "seed": int,
    "admitted": bool, "stable_hold": bool, "note": str,
}


class TrialLogError(GraspTuneError):
    """A trial log is missing, unreadable or holds a malformed line (the message names file and line)."""


def new_trial_id() -> str:
    """A unique, sortable trial id: local time to the second plus 6 random hex digits."""
    return time.strftime("%Y%m%d-%H%M%S") + "-" + uuid.uuid4().hex[:6]


def to_jsonable(value: Any) -> Any:
    """numpy scalars/arrays to lists and floats; non-finite floats to None (strict JSON)."""
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


@dataclass(frozen=True)
class TrialRecord:
    """One real-robot trial. ``stable_hold`` is the operator's confirmation; ``judge_*`` the automatic guess.

    ``proposal`` is the executed :meth:`GraspProposal.to_json` (base frame, metres) or None when no proposal
    was admitted; ``final_residual`` is ``(dx_m, dy_m, dz_m, dyaw_rad)`` in the proposal's TCP frame.
    Times are Unix seconds; ``wall_s`` is the execution's wall time.
    """

    trial_id: str
    generator: str
    category: str
    controller: str
    seed: int
    admitted: bool
    stable_hold: bool
    note: str = ""
    confirmed_by: str = "operator"  # "operator" (asked after the hold) or "flag" (--outcome)
    judge_stable_hold: bool | None = None
    judge_reason: str = ""
    reason: str = ""
    phase: str = ""
    refinement_steps: int = 0
    final_close_trigger: str = ""
    post_close_ready: bool | None = None
    final_residual: list[float] | None = None
    proposal: dict[str, Any] | None = None
    n_proposals: int | None = None
    n_admitted: int | None = None
    occlusion: float = 0.0
    checkpoint: str | None = None
    devices: dict[str, Any] = field(default_factory=dict)
    ticks_log: str = ""
    started_at: float | None = None
    finished_at: float | None = None
    wall_s: float | None = None
    schema: int = SCHEMA

    def to_json(self) -> dict[str, Any]:
        return to_jsonable(asdict(self))

    @classmethod
    def from_json(cls, doc: Any, where: str) -> "TrialRecord":
        """Parse and check one line's object; ``where`` ("file:line") prefixes every error."""
        if not isinstance(doc, dict):
            raise TrialLogError(f"{where}: expected a JSON object, got {type(doc).__name__}")
        for key, typ in _REQUIRED.items():
            if key not in doc:
                raise TrialLogError(f"{where}: missing field {key!r}")
            value = doc[key]
            # bool is an int subclass: a seed of true, or a stable_hold of 1, is a malformed line
            if not isinstance(value, typ) or (typ is int and isinstance(value, bool)):
                raise TrialLogError(f"{where}: field {key!r} is {json.dumps(value)}, expected {typ.__name__}")
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in doc.items() if k in known})

    def to_row(self) -> "TrialRow":
        """The :class:`~grasptune_sdk.bench.rows.TrialRow` the bench's summary reads (see the module docstring):
        the trial id stands in for the episode seed and trial index, ``policy_seed`` is the policy's seed."""
        from .bench.rows import TrialRow

        return TrialRow(
            generator=self.generator, category=self.category, occlusion=float(self.occlusion), seed=self.trial_id,
            trial=self.trial_id, policy_seed=self.seed, controller=self.controller, admitted=self.admitted,
            stable_hold=self.admitted and self.stable_hold, reason=self.reason, n_proposals=self.n_proposals,
            n_admitted=self.n_admitted, wall_s=self.wall_s, trial_wall_s=self.wall_s, finished_at=self.finished_at,
        )


class TrialLog:
    """An append-only JSONL file of :class:`TrialRecord` s; each append is flushed and fsynced."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    def append(self, record: TrialRecord) -> None:
        """Write one line durably. A torn last line (a crash mid-write) is left for readers to report, but is
        first terminated so this record stays a line of its own."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps(record.to_json(), allow_nan=False) + "\n"
        with open(self.path, "a+b") as fh:
            fh.seek(0, os.SEEK_END)
            if fh.tell() > 0:
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":
                    fh.write(b"\n")
            fh.write(line.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())

    def records(self) -> list[TrialRecord]:
        return list(read_records(self.path))


def read_records(path: str | os.PathLike[str]) -> Iterator[TrialRecord]:
    """Every record of one log, in file order; blank lines are skipped, anything else malformed raises."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TrialLogError(f"{p}: no such trial log") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TrialLogError(f"{p}: cannot read trial log ({exc})") from None
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        where = f"{p}:{lineno}"
        try:
            doc = json.loads(line)
        except json.JSONDecodeError as exc:
            raise TrialLogError(f"{where}: not valid JSON ({exc.msg} at column {exc.colno})") from None
        yield TrialRecord.from_json(doc, where)


def controller_order(records: list[TrialRecord]) -> list[str]:
    """Controllers in the paper's order (raw, scripted, grasptune), then any other in order of appearance."""
    seen = list(dict.fromkeys(r.controller for r in records))
    return [c for c in CONTROLLER_ORDER if c in seen] + [c for c in seen if c not in CONTROLLER_ORDER]


def load_logs(paths: list[str]) -> list[TrialRecord]:
    """All records of ``paths``; the same trial (id, controller, generator, category) twice is an error,
    because passing a log twice would otherwise double-count it."""
    if not paths:
        raise TrialLogError("no trial log given")
    records: list[TrialRecord] = []
    where: dict[tuple, str] = {}
    for path in paths:
        for i, rec in enumerate(read_records(path), start=1):
            key = (rec.trial_id, rec.controller, rec.generator, rec.category)
            here = f"{path} record {i}"
            if key in where:
                raise TrialLogError(f"trial {rec.trial_id!r} ({rec.controller}, {rec.generator}, {rec.category}) "
                                    f"appears twice: {where[key]} and {here}")
            where[key] = here
            records.append(rec)
    if not records:
        raise TrialLogError(f"no trials in {', '.join(map(str, paths))}")
    return records


def summarize_logs(paths: list[str], controllers: list[str] | None = None) -> dict[str, Any]:
    """The :func:`~grasptune_sdk.bench.summary.summarize` document of the trials in ``paths``.

    ``controllers`` fixes the order (and so the comparisons); default :func:`controller_order`.
    """
    return summarize_records(load_logs([str(p) for p in paths]), controllers)


def summarize_records(records: list[TrialRecord], controllers: list[str] | None = None) -> dict[str, Any]:
    """:func:`summarize_logs` for records already read."""
    from .bench.summary import summarize  # stats only: no simulator, no torch

    return summarize([r.to_row() for r in records], controllers or controller_order(records))


def judge_agreement(records: list[TrialRecord]) -> dict[str, int]:
    """How often the automatic judge's guess matched the operator, over admitted trials with a guess."""
    judged = [r for r in records if r.admitted and r.judge_stable_hold is not None]
    agree = sum(1 for r in judged if r.judge_stable_hold == r.stable_hold)
    return {"judged": len(judged), "agree": agree,
            "judge_held_operator_dropped": sum(1 for r in judged if r.judge_stable_hold and not r.stable_hold),
            "judge_dropped_operator_held": sum(1 for r in judged if not r.judge_stable_hold and r.stable_hold)}
