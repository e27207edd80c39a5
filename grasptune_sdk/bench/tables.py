"""The report's tables, shaped like the paper's Tables I-V but filled from this run's summary.

I   stable success per generator x controller by occlusion level, and the gains with 95 % CIs
II  held-out-category transfer: pooled success, gain, and each fold's gain
III component ablation: each variant on the one proposal bank, and its difference from the full model
IV  multi-seed mean +- std, and k/n counts of the scripted and learned controllers
V   per-class success (the simulated counterpart of the paper's per-category table)
plus the proposal counts per generator and the measured training time of each trained policy.
Every function returns a :class:`Table` (or ``None`` when the run has nothing for it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .stats import SMALL_N

VARIANT_TITLES = {
    "full": "Full model", "no-semantic": "w/o contact-semantic representation",
    "no-tactile": "w/o policy-visible tactile observations", "no-privileged": "w/o privileged-cue distillation",
    "no-action-conditioning": "w/o action-conditioned contact prediction",
    "bc-ppo": "w/ single-step BC actor -> PPO", "no-adaptation": "w/o policy adaptation",
    "no-pretraining": "w/o residual policy pretraining",
}


@dataclass(frozen=True)
class Table:
    title: str
    head: list[str]
    rows: list[list[str]]


def pct(x: float) -> str:
    return "-" if x != x else f"{x * 100:.1f}"


SMALL_MARK = "\u2020"  # dagger: fewer than stats.SMALL_N admitted trials behind the cell
SMALL_NOTE = (f"{SMALL_MARK} fewer than {SMALL_N} admitted trials (on either side of a difference): the interval is "
              "wide, and the normal approximation of a difference is unreliable there.")


def _mark(block: dict) -> str:
    return SMALL_MARK if block.get("small_n") else ""


def rate_cell(r: dict) -> str:
    """``rate [Wilson 95 % interval] (n=...)``, marked when n is small."""
    lo, hi = r["ci95"]
    return f"{pct(r['rate'])} [{pct(lo)}, {pct(hi)}] (n={r['n']}){_mark(r)}" if r["n"] else "-"


def diff_cell(d: dict) -> str:
    """``difference [normal-approximation 95 % interval]`` in percentage points, marked when n is small."""
    lo, hi = d["ci95"]
    if d["diff"] != d["diff"]:
        return "-"
    return f"{d['diff'] * 100:+.1f} [{lo * 100:+.1f}, {hi * 100:+.1f}]{_mark(d)}"


def _occ_label(key: str) -> str:
    return f"{float(key) * 100:.0f} %"


def table_main(summary: dict, controllers: list[str]) -> Table:
    """Table I: generator x controller rows, one column per occlusion level plus Overall."""
    levels = list(summary["per_occlusion"])
    rows = []
    for gen, g in summary["per_generator"].items():
        for c in controllers:
            cells = [rate_cell(g["per_occlusion"][lv]["controllers"][c]) for lv in levels]
            rows.append([f"{gen} {c}", *cells, rate_cell(g["controllers"][c])])
    return Table("Table I: stable grasp execution across proposal generators and occlusion levels (%, Wilson 95 % CI)",
                 ["method", *map(_occ_label, levels), "overall"], rows)


def table_gains(summary: dict) -> Table:
    """The paired gains of Table I: each comparison per generator, per level and overall (pp, 95 % CI)."""
    levels = list(summary["per_occlusion"])
    rows = []
    for gen, g in summary["per_generator"].items():
        for k, d in g["comparisons"].items():
            rows.append([f"{gen} {k}", *[diff_cell(g["per_occlusion"][lv]["comparisons"][k]) for lv in levels],
                         diff_cell(d)])
    return Table("Gains (percentage points, 95 % CI for a difference of independent proportions)",
                 ["comparison", *map(_occ_label, levels), "overall"], rows)


def table_heldout(summary: dict, controllers: list[str]) -> Table | None:
    """Table II: pooled held-out success and gain, then one row per fold."""
    folds = summary.get("per_fold")
    if not folds:
        return None
    comps = list(summary["comparisons"])
    head = ["execution", "classes", *controllers, *comps]
    rows = [["all folds (pooled)", str(sum(len(b["classes"]) for b in folds.values())),
             *[rate_cell(summary["controllers"][c]) for c in controllers],
             *[diff_cell(summary["comparisons"][k]) for k in comps]]]
    for f, b in folds.items():
        rows.append([f"fold {f}", ", ".join(b["classes"]), *[rate_cell(b["controllers"][c]) for c in controllers],
                     *[diff_cell(b["comparisons"][k]) for k in comps]])
    return Table("Table II: held-out-category transfer (policy trained without the fold's classes)", head, rows)


def table_ablation(summary: dict, controllers: list[str]) -> Table | None:
    """Table III: each ablation variant's overall success and its difference from the full model."""
    variants = [c for c in controllers if c.startswith("grasptune:")]
    if not variants:
        return None
    rows = []
    for c in controllers:
        name = c.split(":", 1)[1] if ":" in c else c
        vs_full = summary["comparisons"].get(f"{c}-vs-grasptune:full")
        rows.append([VARIANT_TITLES.get(name, name), rate_cell(summary["controllers"][c]),
                     diff_cell(vs_full) if vs_full else "-"])
    return Table("Table III: component ablation on one fixed proposal bank", ["variant", "overall success",
                                                                               "vs full model (pp)"], rows)


def table_seeds(summary: dict, controllers: list[str]) -> Table | None:
    """Table IV: mean +- std across seeds, and k/n for the scripted and learned controllers."""
    rows = []
    seeds = summary.get("seeds")
    if seeds:
        n = len(seeds["seeds"])
        for c, m in seeds["controllers"].items():
            rows.append([f"{c} ({n} seeds)", f"{m['mean'] * 100:.2f} +- {m['std'] * 100:.2f} %"])
        for k, m in seeds["comparisons"].items():
            rows.append([f"{k} ({n} seeds)", f"{m['mean'] * 100:+.2f} +- {m['std'] * 100:.2f} pp"])
    for c in controllers:
        if c == "scripted" or c.startswith("grasptune"):
            r = summary["controllers"][c]
            rows.append([f"{c} (all trials)", f"{r['successes']}/{r['n']} = {pct(r['rate'])} %"])
    if not rows:
        return None
    return Table("Table IV: multi-seed evaluation and scripted-controller comparison", ["setting", "stable success"], rows)


def table_classes(summary: dict, controllers: list[str]) -> Table:
    """Table V: per-class success and gains."""
    comps = list(summary["comparisons"])
    rows = [[cls, *[rate_cell(b["controllers"][c]) for c in controllers], *[diff_cell(b["comparisons"][k]) for k in comps]]
            for cls, b in summary["per_class"].items()]
    return Table("Table V: per-class stable success (%)", ["class", *controllers, *comps], rows)


def table_proposals(summary: dict) -> Table:
    """How many proposals each generator produced and how many were admitted."""
    rows = []
    for gen, g in summary["per_generator"].items():
        p: dict[str, Any] = g["proposals"]
        rows.append([gen, str(p["trials"]), str(p["produced"]), str(p["admitted_total"]), str(p["trials_with_admitted"]),
                     str(p["top_within_3cm"]), str(p["errors"])])
    return Table("Proposals", ["generator", "trials", "produced", "admitted", "trials with an admitted proposal",
                               "top within 3 cm of the object", "errored episodes"], rows)


def table_training(summary: dict) -> Table | None:
    """Measured wall time of each training job's stages (heldout / ablation)."""
    jobs = (summary.get("run") or {}).get("training") or {}
    if not jobs:
        return None
    rows = []
    for job, stages in jobs.items():
        walls = [stages.get(k, {}).get("wall_s") for k in ("1", "2", "3")]
        cells = ["-" if w is None else f"{w / 60:.1f}" for w in walls]
        total = sum(w for w in walls if w is not None)
        rows.append([job, *cells, f"{total / 60:.1f}" if any(w is not None for w in walls) else "provided"])
    return Table("Training (measured wall time, minutes)", ["job", "stage I", "stage II", "stage III + PPO", "total"], rows)
