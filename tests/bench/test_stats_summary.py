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
    z = 1.96  # Wilson score interval for a single proportion, by hand
    centre, half = (0.3 + z * z / 80) / (1 + z * z / 40), z * math.sqrt(0.3 * 0.7 / 40 + z * z / 6400) / (1 + z * z / 40)
    assert raw["ci95"] == pytest.approx([centre - half, centre + half], abs=1e-4)
    assert raw["ci95"] == pytest.approx([0.1807, 0.4543], abs=1e-4)
    assert raw["interval"] == "wilson" and not raw["small_n"]
    d = s["comparisons"]["scripted-vs-raw"]
    pa, pb = 31 / 40, 12 / 40
    h = 1.96 * math.sqrt(pa * (1 - pa) / 40 + pb * (1 - pb) / 40)
    assert d["diff"] == pa - pb
    assert d["ci95"] == pytest.approx([pa - pb - h, pa - pb + h], abs=1e-4)  # differences: normal approximation
    assert d["interval"] == "normal" and (d["n_a"], d["n_b"]) == (40, 40) and not d["small_n"]
    assert "scripted-vs-raw" in format_table(s)


def test_wilson_intervals_are_not_degenerate_at_small_n():
    s = summarize(rows("raw", 1, 1) + rows("scripted", 0, 2), ["raw", "scripted"])
    one, zero = s["controllers"]["raw"], s["controllers"]["scripted"]
    assert one["ci95"] == pytest.approx([0.2065, 1.0], abs=1e-4)  # 1/1: not "100 [100, 100]"
    assert zero["ci95"] == pytest.approx([0.0, 0.6576], abs=1e-4)  # 0/2: not "0 [0, 0]"
    assert one["small_n"] and zero["small_n"] and s["comparisons"]["scripted-vs-raw"]["small_n"]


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


def trial_rows(controller, outcomes, **fields):
    """One row per outcome, with the identifying fields a real run writes."""
    base = {"generator": "vgn", "category": "apple", "occlusion": 0.0, "fold": "", "run_seed": 0}
    return [{**base, **fields, "seed": i, "controller": controller, "admitted": True, "stable_hold": bool(o),
             "reason": ""} for i, o in enumerate(outcomes)]


def test_per_fold_gains_by_hand():
    data = (trial_rows("raw", [1, 0, 0, 0], fold="A", category="lemon")
            + trial_rows("grasptune", [1, 1, 1, 0], fold="A", category="lemon")
            + trial_rows("raw", [1, 1, 0, 0, 0], fold="B", category="pear")
            + trial_rows("grasptune", [1, 1, 0, 0, 0], fold="B", category="pear"))
    s = summarize(data, ["raw", "grasptune"])
    a = s["per_fold"]["A"]["comparisons"]["grasptune-vs-raw"]
    assert a["diff"] == pytest.approx(0.75 - 0.25)
    h = 1.96 * math.sqrt(0.75 * 0.25 / 4 + 0.25 * 0.75 / 4)
    assert a["ci95"] == pytest.approx([0.5 - h, 0.5 + h], abs=1e-4)
    assert s["per_fold"]["B"]["comparisons"]["grasptune-vs-raw"]["diff"] == 0.0
    assert s["per_fold"]["A"]["classes"] == ["lemon"]
    pooled = s["comparisons"]["grasptune-vs-raw"]  # aggregate over folds = pooled counts
    assert pooled["diff"] == pytest.approx(5 / 9 - 3 / 9)


def test_seed_mean_and_sample_std():
    data = []
    for seed, k in ((0, 3), (1, 1), (2, 2)):  # raw holds k of 4 per seed
        data += trial_rows("raw", [1] * k + [0] * (4 - k), run_seed=seed)
    s = summarize(data, ["raw"])
    m = s["seeds"]["controllers"]["raw"]
    assert m["values"] == [0.75, 0.25, 0.5] and m["mean"] == pytest.approx(0.5)
    assert m["std"] == pytest.approx(0.25)  # sample std (n - 1) of 0.75, 0.25, 0.5
    assert set(s["per_seed"]) == {"0", "1", "2"}


def test_per_generator_has_its_own_occlusion_breakdown():
    data = (trial_rows("raw", [1, 1], generator="vgn", occlusion=0.0) + trial_rows("raw", [0, 1], generator="vgn", occlusion=0.4)
            + trial_rows("raw", [0, 0], generator="antipodal", occlusion=0.4))
    s = summarize(data, ["raw"])
    assert s["per_generator"]["vgn"]["per_occlusion"]["0.4"]["controllers"]["raw"]["rate"] == 0.5
    assert s["per_generator"]["antipodal"]["controllers"]["raw"]["n"] == 2
    assert s["per_occlusion"]["0.4"]["controllers"]["raw"]["successes"] == 1
    assert "per_fold" not in s and "seeds" not in s


def test_comparison_pairs():
    from grasptune_sdk.bench.summary import comparison_pairs

    assert comparison_pairs(["raw", "scripted", "grasptune"]) == [
        ("scripted", "raw"), ("grasptune", "raw"), ("grasptune", "scripted")]
    many = ["raw", "grasptune:full", "grasptune:no-tactile", "grasptune:bc-ppo", "grasptune:no-semantic"]
    pairs = comparison_pairs(many)
    assert ("grasptune:no-tactile", "raw") in pairs and ("grasptune:no-tactile", "grasptune:full") in pairs
    assert ("grasptune:full", "grasptune:full") not in pairs and len(pairs) == 4 + 3


def test_wilson_ends_are_exact_at_all_and_none():
    from grasptune_sdk.bench.stats import wilson

    for n in range(1, 60):
        assert wilson(n, n)[1] == 1.0 and wilson(0, n)[0] == 0.0  # plot whiskers never go negative


def test_paired_difference_by_hand():
    from grasptune_sdk.bench.stats import PairedDifference

    # v6 against scripted on the 1,291 fresh hard trials (docs/results.md): 6 held by v6 only, 14 by scripted only
    pd = PairedDifference(1291, 6, 14)
    assert pd.diff == pytest.approx(-8 / 1291)
    half = 1.959963984540054 * math.sqrt(20 - 64 / 1291) / 1291
    assert pd.ci95 == pytest.approx((-8 / 1291 - half, -8 / 1291 + half))
    assert (round(pd.ci95[0] * 100, 1), round(pd.ci95[1] * 100, 1)) == (-1.3, 0.1)
    # six losses and no win: exact two-sided p = 2 / 2^6
    assert PairedDifference(300, 0, 6).mcnemar_p == pytest.approx(2 / 64)
    assert PairedDifference(300, 3, 3).mcnemar_p == 1.0
    assert PairedDifference(300, 0, 0).mcnemar_p == 1.0
    assert math.isnan(PairedDifference(0, 0, 0).diff)
