"""``summary.json`` and the printed tables, always recomputed from ``results.jsonl`` (typed :class:`~.rows.TrialRow` s).

Rates are P(stable hold | proposal admitted): rows without an admitted proposal count in the proposal
statistics but not in any controller's ``n``. A trial that errored counts as a failure. The top-level
``controllers`` / ``comparisons`` pool every row of the run; breakdowns live under ``per_generator``
(each with its own ``per_occlusion``, the paper's Table I), ``per_occlusion``, ``per_class``, ``per_fold``
(heldout), ``per_seed`` and ``seeds`` (mean +- sample std across replicate seeds, when there are several).
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from itertools import combinations
from typing import Any, Iterable

from .rows import TrialRow, as_rows
from .stats import Difference, Rate

ALL_PAIRS_MAX = 4  # with more controllers (ablations), compare each with the first and with the full model


def comparison_pairs(controllers: list[str]) -> list[tuple[str, str]]:
    """(treatment, baseline) pairs: every later-vs-earlier pair, or vs the first / ``grasptune:full``."""
    if len(controllers) <= ALL_PAIRS_MAX:
        return [(controllers[j], controllers[i]) for i, j in combinations(range(len(controllers)), 2)]
    pairs = [(c, controllers[0]) for c in controllers[1:]]
    full = "grasptune:full"
    if full in controllers:
        pairs += [(c, full) for c in controllers[1:] if c != full]
    return pairs


def _rates(rows: Iterable[TrialRow], controllers: list[str]) -> dict[str, Rate]:
    n: dict[str, int] = defaultdict(int)
    k: dict[str, int] = defaultdict(int)
    for r in rows:
        if r.admitted:
            n[r.controller] += 1
            k[r.controller] += int(bool(r.stable_hold))
    return {c: Rate(n[c], k[c]) for c in controllers}


def block(rows: list[TrialRow], controllers: list[str], pairs: list[tuple[str, str]]) -> dict[str, Any]:
    """Rates per controller and the differences for ``pairs`` over ``rows``."""
    rates = _rates(rows, controllers)
    comps = {f"{a}-vs-{b}": Difference(rates[a], rates[b]).to_json() for a, b in pairs}
    return {"controllers": {c: r.to_json() for c, r in rates.items()}, "comparisons": comps}


def _groups(rows: list[TrialRow], key: str) -> dict[str, list[TrialRow]]:
    groups: dict[str, list[TrialRow]] = defaultdict(list)
    for r in rows:
        groups[str(getattr(r, key))].append(r)
    return dict(sorted(groups.items()))


def _by(rows: list[TrialRow], key: str, controllers: list[str], pairs) -> dict[str, Any]:
    return {g: block(rs, controllers, pairs) for g, rs in _groups(rows, key).items()}


def _mean_std(values: list[float]) -> dict[str, Any]:
    vals = [v for v in values if v == v]  # drop NaN (a seed without admitted trials)
    return {"values": values, "mean": statistics.fmean(vals) if vals else float("nan"),
            "std": statistics.stdev(vals) if len(vals) > 1 else 0.0}


def across_seeds(per_seed: dict[str, Any]) -> dict[str, Any]:
    """Mean and sample standard deviation (n - 1) across seeds of every rate and difference."""
    first = next(iter(per_seed.values()))
    return {
        "seeds": list(per_seed),
        "controllers": {c: _mean_std([b["controllers"][c]["rate"] for b in per_seed.values()])
                        for c in first["controllers"]},
        "comparisons": {k: _mean_std([b["comparisons"][k]["diff"] for b in per_seed.values()])
                        for k in first["comparisons"]},
    }


def _proposals(rows: list[TrialRow]) -> dict[str, Any]:
    seen: dict[tuple, TrialRow] = {}
    for r in rows:
        seen.setdefault(r.key, r)
    trials = list(seen.values())
    dists = sorted(r.top_to_object_m for r in trials if r.top_to_object_m is not None)
    return {
        "top_within_3cm": sum(1 for d in dists if d <= 0.03),
        "top_to_object_median_m": dists[len(dists) // 2] if dists else None,
        "trials": len(trials),
        "produced": sum(int(r.n_proposals or 0) for r in trials),
        "admitted_total": sum(int(r.n_admitted or 0) for r in trials),
        "trials_with_admitted": sum(int(bool(r.admitted)) for r in trials),
        "errors": sum(int(bool(r.error)) for r in rows),
        # draws no grasp can hold (2 mu F < m g) and admitted proposals the true geometry would have rejected
        "unholdable": sum(1 for r in trials if r.admitted and (r.draw or {}).get("holdable") is False),
        "truth_collisions": sum(1 for r in trials if r.admitted and r.truth_screen not in (None, "admitted")),
    }


def _timing(rows: list[TrialRow]) -> dict[str, Any]:
    """Measured cost: episodes, their summed wall time, and the wall-clock span of the appends."""
    stamps = [r.finished_at for r in rows if r.finished_at]
    trial_walls = {r.key: r.trial_wall_s for r in rows if r.trial_wall_s is not None}
    episodes = [r.wall_s for r in rows if r.wall_s is not None]
    return {"episodes": len(episodes), "episode_wall_s_total": sum(episodes),
            "episode_wall_s_mean": (sum(episodes) / len(episodes)) if episodes else None,
            "trial_wall_s_total": sum(trial_walls.values()),
            "appends_span_s": (max(stamps) - min(stamps)) if len(stamps) > 1 else None}


def summarize(rows: Iterable[TrialRow | dict], controllers: list[str],
              pairs: list[tuple[str, str]] | None = None) -> dict[str, Any]:
    """The summary document: overall ``controllers`` / ``comparisons`` plus breakdowns under new keys.

    ``rows`` are :class:`~.rows.TrialRow` s (stored JSON rows are read with ``TrialRow.from_json``)."""
    rows = as_rows(rows)
    pairs = comparison_pairs(controllers) if pairs is None else pairs
    out = block(rows, controllers, pairs)
    out["per_generator"] = {g: {**block(rs, controllers, pairs), "per_occlusion": _by(rs, "occlusion", controllers, pairs),
                                "proposals": _proposals(rs)}
                            for g, rs in _groups(rows, "generator").items()}
    out["per_occlusion"] = _by(rows, "occlusion", controllers, pairs)
    out["per_class"] = _by(rows, "category", controllers, pairs)
    folds = _groups(rows, "fold")
    if set(folds) - {""}:
        out["per_fold"] = {f: {**block(rs, controllers, pairs), "classes": sorted({r.category for r in rs})}
                           for f, rs in folds.items()}
    seeds = _groups(rows, "run_seed")
    if len(seeds) > 1:
        out["per_seed"] = {s: block(rs, controllers, pairs) for s, rs in seeds.items()}
        out["seeds"] = across_seeds(out["per_seed"])
    out["proposals"] = _proposals(rows)
    out["timing"] = _timing(rows)
    return out


def format_table(summary: dict[str, Any]) -> str:
    """A plain-text table: success, n, 95 % CI per controller, then the differences (and seed spread)."""
    lines = [f"{'controller':<26}{'success':>9}{'n':>7}   95% CI"]
    for name, r in summary["controllers"].items():
        lo, hi = r["ci95"]
        lines.append(f"{name:<26}{r['rate'] * 100:>8.1f}%{r['n']:>7}   [{lo * 100:.1f}, {hi * 100:.1f}]")
    for name, d in summary["comparisons"].items():
        lo, hi = d["ci95"]
        lines.append(f"{name:<40}{d['diff'] * 100:>+7.1f} pts   95% CI [{lo * 100:+.1f}, {hi * 100:+.1f}]")
    for fold, b in summary.get("per_fold", {}).items():
        diffs = ", ".join(f"{k} {d['diff'] * 100:+.1f} [{d['ci95'][0] * 100:+.1f}, {d['ci95'][1] * 100:+.1f}]"
                          for k, d in b["comparisons"].items())
        lines.append(f"fold {fold}: {diffs}")
    if "seeds" in summary:
        s = summary["seeds"]
        lines.append(f"across seeds {', '.join(s['seeds'])}: " + ", ".join(
            f"{c} {m['mean'] * 100:.2f} +- {m['std'] * 100:.2f} %" for c, m in s["controllers"].items()))
    p = summary["proposals"]
    lines.append(f"trials {p['trials']}, with an admitted proposal {p['trials_with_admitted']}, "
                 f"proposals produced {p['produced']}, admitted {p['admitted_total']}, top admitted within 3 cm of the object "
                 f"{p['top_within_3cm']}, errors {p['errors']}")
    if p.get("unholdable") or p.get("truth_collisions"):
        lines.append(f"admitted trials whose draw no grasp can hold (2 mu F < m g): {p['unholdable']}; admitted "
                     f"proposals the true geometry would have rejected: {p['truth_collisions']}")
    return "\n".join(lines)
