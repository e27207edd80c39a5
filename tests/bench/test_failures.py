"""Failure modes from results rows."""

from grasptune_sdk.bench.failures import failure_mode, per_class_failures


def row(**kw):
    base = {"admitted": True, "stable_hold": False, "controller": "raw", "category": "apple",
            "post_close_ready": True, "reason": "dropped: object touches neither finger, 0.0 cm above rest",
            "object_rotation_deg": 3.0}
    return {**base, **kw}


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
