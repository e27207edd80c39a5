"""Why episodes failed, from what every results row records (the paper's Table V discussion).

A heuristic over the row's post-close assessment, the judge's reason and where the object ended (sim truth):

* ``off-object``: no bilateral post-close contact, the object touches neither finger, and the proposal's TCP lies
  more than ``OFF_OBJECT_M`` outside the object's bounding box: the fingers closed beside or above it;
* ``push-out``: the same on a proposal at the object: squeezed or pushed out while the fingers closed;
* ``one-sided``: no bilateral post-close contact, one finger still on the object: a shallow or one-sided hold;
* ``rotation``: bilateral contact after closing, then lost with the object turned more than
  ``ROTATION_DEG`` from its rest orientation: it pivoted about the grasp axis and fell;
* ``slip``: bilateral contact after closing, then lost (or left below 5 cm) without turning that far;
* ``no proposal`` / ``error`` for rows that never executed.
"""

from __future__ import annotations

from collections import Counter, defaultdict

from .rows import TrialRow, as_rows

ROTATION_DEG = 20.0
OFF_OBJECT_M = 0.01
MODES = ("off-object", "push-out", "one-sided", "slip", "rotation", "error")


def failure_mode(row: TrialRow | dict) -> str | None:
    """The failure mode of one executed row, or None when it held or was not admitted."""
    (row,) = as_rows([row])
    if not row.admitted or row.stable_hold:
        return None
    if row.error:
        return "error"
    if not row.post_close_ready:
        if "neither finger" not in row.reason:
            return "one-sided"
        return "off-object" if (row.top_to_object_m or 0.0) > OFF_OBJECT_M else "push-out"
    turned = (row.object_rotation_deg or 0.0) > ROTATION_DEG
    return "rotation" if turned else "slip"


def per_class_failures(rows: list[TrialRow] | list[dict], controller: str) -> dict[str, Counter]:
    """``{category: Counter(mode)}`` for one controller's failed rows."""
    out: dict[str, Counter] = defaultdict(Counter)
    for r in as_rows(rows):
        if r.controller == controller:
            mode = failure_mode(r)
            if mode:
                out[r.category][mode] += 1
    return dict(out)
