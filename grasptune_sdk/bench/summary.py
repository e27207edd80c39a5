"""``summary.json`` and the printed tables, always recomputed from ``results.jsonl``.

Rates are P(stable hold | proposal admitted): rows without an admitted proposal count in the proposal
statistics but not in any controller's ``n``. A trial that errored counts as a failure.
"""

from __future__ import annotations

from collections import defaultdict
from itertools import combinations
from typing import Any, Iterable

from .stats import Difference, Rate


def _rates(rows: Iterable[dict], controllers: list[str]) -> dict[str, Rate]:
    n: dict[str, int] = defaultdict(int)
    k: dict[str, int] = defaultdict(int)
    for r in rows:
        if r.get("admitted"):
            n[r["controller"]] += 1
            k[r["controller"]] += int(bool(r["stable_hold"]))
    return {c: Rate(n[c], k[c]) for c in controllers}


def _block(rows: list[dict], controllers: list[str]) -> dict[str, Any]:
    rates = _rates(rows, controllers)
    comps = {}
    for a_i, b_i in combinations(range(len(controllers)), 2):
        a, b = controllers[b_i], controllers[a_i]  # later controller vs earlier (e.g. scripted-vs-raw)
        comps[f"{a}-vs-{b}"] = Difference(rates[a], rates[b]).to_json()
    return {"controllers": {c: r.to_json() for c, r in rates.items()}, "comparisons": comps}


def _by(rows: list[dict], key: str, controllers: list[str]) -> dict[str, Any]:
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        groups[str(r[key])].append(r)
    return {g: _block(rs, controllers) for g, rs in sorted(groups.items())}


def _proposals(rows: list[dict]) -> dict[str, Any]:
    seen: dict[tuple, dict] = {}
    for r in rows:
        seen.setdefault((r["generator"], r["category"], r["occlusion"], r["seed"]), r)
    trials = list(seen.values())
    dists = sorted(r["top_to_object_m"] for r in trials if r.get("top_to_object_m") is not None)
    return {
        "top_within_3cm": sum(1 for d in dists if d <= 0.03),
        "top_to_object_median_m": dists[len(dists) // 2] if dists else None,
        "trials": len(trials),
        "produced": sum(int(r.get("n_proposals", 0)) for r in trials),
        "admitted_total": sum(int(r.get("n_admitted", 0)) for r in trials),
        "trials_with_admitted": sum(int(bool(r.get("admitted"))) for r in trials),
        "errors": sum(int(bool(r.get("error"))) for r in rows),
    }


def summarize(rows: list[dict], controllers: list[str]) -> dict[str, Any]:
    """The summary document: overall ``controllers`` / ``comparisons`` plus breakdowns under new keys."""
    out = _block(rows, controllers)
    out["per_generator"] = _by(rows, "generator", controllers)
    out["per_occlusion"] = _by(rows, "occlusion", controllers)
    out["per_class"] = _by(rows, "category", controllers)
    out["proposals"] = _proposals(rows)
    return out


def format_table(summary: dict[str, Any]) -> str:
    """A plain-text table: success, n, 95 % CI per controller, then the differences."""
    lines = [f"{'controller':<14}{'success':>9}{'n':>7}   95% CI"]
    for name, r in summary["controllers"].items():
        lo, hi = r["ci95"]
        lines.append(f"{name:<14}{r['rate'] * 100:>8.1f}%{r['n']:>7}   [{lo * 100:.1f}, {hi * 100:.1f}]")
    for name, d in summary["comparisons"].items():
        lo, hi = d["ci95"]
        lines.append(f"{name:<24}{d['diff'] * 100:>+7.1f} pts   95% CI [{lo * 100:+.1f}, {hi * 100:+.1f}]")
    p = summary["proposals"]
    lines.append(f"trials {p['trials']}, with an admitted proposal {p['trials_with_admitted']}, "
                 f"proposals produced {p['produced']}, admitted {p['admitted_total']}, top admitted within 3 cm of the object "
                 f"{p['top_within_3cm']}, errors {p['errors']}")
    return "\n".join(lines)
