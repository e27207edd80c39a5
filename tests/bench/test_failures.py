"""Failure modes from results rows."""

import pytest

from grasptune_sdk.bench.failures import failure_mode, per_class_failures
from grasptune_sdk.bench.rows import TrialRow
from grasptune_sdk.errors import InvalidInputError


def row(**kw):
    base = {"generator": "oracle", "admitted": True, "stable_hold": False, "controller": "raw", "category": "apple",
            "post_close_ready": True, "reason": "dropped: object touches neither finger, 0.0 cm above rest",
            "object_rotation_deg": 3.0}
    return TrialRow(**{**base, **kw})


def test_modes():
    assert failure_mode(row(stable_hold=True)) is None
    assert failure_mode(row(admitted=False)) is None
    assert failure_mode(row(post_close_ready=False)) == "push-out"
    assert failure_mode(row(post_close_ready=False, top_to_object_m=0.02)) == "off-object"
    assert failure_mode(row(post_close_ready=False, reason="dropped: object touches left finger only, 0.1 cm")) == "one-sided"
    assert failure_mode(row()) == "slip"
    assert failure_mode(row(object_rotation_deg=60.0)) == "rotation"
    assert failure_mode(row(error=True)) == "error"


def test_per_class_counts_one_controller():
    rows = [row(), row(object_rotation_deg=40.0), row(controller="scripted"), row(category="lemon", stable_hold=True)]
    assert per_class_failures(rows, "raw") == {"apple": {"slip": 1, "rotation": 1}}


def test_stored_rows_are_read_typed_and_checked():
    stored = {**row().to_json(), "schema": 1}
    assert failure_mode(stored) == "slip"  # a JSON row from results.jsonl reads as the same TrialRow
    assert TrialRow.from_json(stored) == row()
    with pytest.raises(InvalidInputError, match="'stable_hlod'"):
        TrialRow.from_json({**stored, "stable_hlod": True})
    with pytest.raises(InvalidInputError, match="schema"):
        TrialRow.from_json({**stored, "schema": 2})
