"""One line of ``results.jsonl``: the typed, frozen :class:`TrialRow` (schema :data:`SCHEMA_VERSION`).

Written by the eval runner (one row per trial and controller), read back by the summary, the tables, the
failure analysis, ``--resume``, replays and ``grasptune eval --from-log`` (real-robot trial records become rows
through :meth:`grasptune_sdk.trial_log.TrialRecord.to_row`). The fields and their units are documented in
docs/benchmark.md ("results.jsonl rows"). A row on disk is :meth:`TrialRow.to_json`: every field, ``null`` where
it does not apply, plus ``"schema"``; rows written before the schema field are version 1.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidInputError

SCHEMA_VERSION = 1
# seconds and clock stamps: never part of an outcome, so row comparisons (same code, other order, Ray) skip them
TIMING_FIELDS = ("wall_s", "trial_wall_s", "finished_at")


@dataclass(frozen=True)
class TrialRow:
    """One controller's episode of one trial.

    Identity: ``generator``, ``category``, nominal ``occlusion`` (fraction), episode ``seed``, ``trial`` index,
    ``controller`` label, replicate ``run_seed``, held-out ``fold`` ("" outside heldout).
    Proposal bank (shared by the trial's controllers): ``n_proposals`` produced, ``n_admitted``, ``admitted``
    (whether one was executed), ``proposal`` (its :meth:`~grasptune_sdk.types.GraspProposal.to_json`, base frame,
    metres), ``top_to_object_m`` (its TCP to the object's bounding box, metres), ``occlusion_achieved``,
    ``screen_reason`` (why nothing was admitted), ``truth_screen`` (the true geometry's verdict), ``draw`` (the
    trial's physics draw). Outcome: ``stable_hold``, ``reason``, ``phase``, ``refinement_steps``,
    ``final_close_trigger``, ``post_close_ready``, ``final_residual`` ``(dx_m, dy_m, dz_m, dyaw_rad)`` in the
    proposal's TCP frame, ``final_height_m`` / ``object_rotation_deg`` (sim truth, failure analysis only),
    ``checkpoint``, ``policy_seed`` (real-robot rows: the policy's seed; their ``seed`` and ``trial`` are the trial
    id), ``error`` / ``traceback``. Timing (seconds; never part of an outcome): ``wall_s`` (episode),
    ``trial_wall_s``, ``finished_at`` (Unix time of the append).
    """

    generator: str
    category: str
    controller: str
    occlusion: float = 0.0
    seed: int | str = 0
    trial: int | str = 0
    run_seed: int = 0
    fold: str = ""
    admitted: bool = False
    stable_hold: bool = False
    reason: str = ""
    n_proposals: int | None = None
    n_admitted: int | None = None
    proposal: dict | None = None
    top_to_object_m: float | None = None
    occlusion_achieved: float | None = None
    screen_reason: str | None = None
    truth_screen: str | None = None
    draw: dict | None = None
    phase: str | None = None
    refinement_steps: int | None = None
    final_close_trigger: str | None = None
    post_close_ready: bool | None = None
    final_residual: list | None = None
    final_height_m: float | None = None
    object_rotation_deg: float | None = None
    checkpoint: str | None = None
    policy_seed: int | None = None
    error: bool = False
    traceback: str | None = None
    wall_s: float | None = None
    trial_wall_s: float | None = None
    finished_at: float | None = None

    def replace(self, **changes: Any) -> "TrialRow":
        return dataclasses.replace(self, **changes)

    @property
    def key(self) -> tuple:
        """The row's trial (not its controller): ``(fold, run_seed, generator, category, occlusion, seed)``."""
        return (self.fold, self.run_seed, self.generator, self.category, self.occlusion, self.seed)

    def to_json(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "schema": SCHEMA_VERSION}

    @classmethod
    def from_json(cls, d: dict[str, Any], where: str = "row") -> "TrialRow":
        """A row read back; an unknown field or a newer schema is an error naming it."""
        d = dict(d)
        schema = d.pop("schema", 1)
        if not isinstance(schema, int) or not 1 <= schema <= SCHEMA_VERSION:
            raise InvalidInputError(f"{where} schema", schema, f"1..{SCHEMA_VERSION} (this grasptune's rows)")
        names = FIELDS
        unknown = sorted(k for k in d if k not in names)
        if unknown:
            raise InvalidInputError(f"{where} field", unknown[0], "a TrialRow field (docs/benchmark.md)")
        missing = [k for k in ("generator", "category", "controller") if k not in d]
        if missing:
            raise InvalidInputError(f"{where} field", missing[0], "present: every row names its trial")
        return cls(**d)


FIELDS = frozenset(f.name for f in dataclasses.fields(TrialRow))


def as_rows(rows: Any) -> list[TrialRow]:
    """``rows`` as TrialRows (mappings are read with :meth:`TrialRow.from_json`)."""
    return [r if isinstance(r, TrialRow) else TrialRow.from_json(r) for r in rows]
