"""summary.json matches a hand computation from the counts."""

import math

import pytest

from grasptune_sdk.bench.summary import format_table, summarize


def rows(controller, successes, n, category="apple", occ=0.0):
    return [{"generator": "oracle", "category": category, "occlusion": occ, "seed": i, "controller": controller,
             "admitted": True, "stable_hold": i < successes, "reason": ""} for i in range(n)]


def test_rates_and_difference_ci_by_hand():
    data = rows("raw", 12, 40) + rows("scripted", 31, 40)
    s = summarize(data, ["raw", "scripted"])
    raw, scr = s["controllers"]["raw"], s["controllers"]["scripted"]
    assert raw["n"] == 40 and raw["successes"] == 12 and raw["rate"] == 12 / 40
    half = 1.96 * math.sqrt(0.3 * 0.7 / 40)
    assert raw["ci95"] == pytest.approx([0.3 - half, 0.3 + half], abs=1e-4)
    d = s["comparisons"]["scripted-vs-raw"]
    pa, pb = 31 / 40, 12 / 40
    h = 1.96 * math.sqrt(pa * (1 - pa) / 40 + pb * (1 - pb) / 40)
    assert d["diff"] == pa - pb
    assert d["ci95"] == pytest.approx([pa - pb - h, pa - pb + h], abs=1e-4)
    assert "scripted-vs-raw" in format_table(s)


def test_unclipped_interval_and_unadmitted_rows_excluded():
    data = rows("raw", 0, 3) + rows("scripted", 3, 3)
    data.append({**data[0], "seed": 99, "admitted": False, "stable_hold": False})
    s = summarize(data, ["raw", "scripted"])
    assert s["controllers"]["raw"]["n"] == 3
    lo, hi = s["comparisons"]["scripted-vs-raw"]["ci95"]
    assert lo == hi == 1.0  # zero variance on both sides: no clipping games
    assert s["proposals"]["trials"] == 4


def test_breakdowns_present():
    data = rows("raw", 1, 2, "apple", 0.0) + rows("raw", 2, 2, "pear", 0.2)
    s = summarize(data, ["raw"])
    assert set(s["per_class"]) == {"apple", "pear"} and set(s["per_occlusion"]) == {"0.0", "0.2"}
    assert s["per_class"]["pear"]["controllers"]["raw"]["rate"] == 1.0
