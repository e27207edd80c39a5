"""The report's PNG plots, drawn from the summary (never from anything but ``results.jsonl``).

Every plot shows rates in % with Wilson 95 % CI whiskers (:mod:`.stats`). Each function writes one PNG and
returns its file name, or ``None`` when the run has nothing to draw for it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _err(r: dict) -> tuple[float, float, float]:
    """(rate %, lower whisker, upper whisker) of a rate block; NaN-safe."""
    if not r["n"]:
        return float("nan"), 0.0, 0.0
    lo, hi = r["ci95"]
    return r["rate"] * 100, max(0.0, r["rate"] - lo) * 100, max(0.0, hi - r["rate"]) * 100


def level_offsets(levels: list[float], n_series: int, spread: float = 0.3) -> tuple[list[float], float]:
    """Horizontal offsets that set ``n_series`` markers side by side at each level, and the level spacing.

    The offsets span ``spread`` of the smallest gap between levels (so neighbouring levels never mix); with a
    single level there is no gap, and a unit spacing is used (the axis is then drawn around that level only).
    """
    gaps = [b - a for a, b in zip(sorted(levels), sorted(levels)[1:]) if b > a]
    spacing = min(gaps) if gaps else 1.0
    if n_series < 2:
        return [0.0], spacing
    step = spread * spacing / (n_series - 1)
    return [(i - (n_series - 1) / 2) * step for i in range(n_series)], spacing


def _bars(ax, groups: list[str], series: dict[str, list[dict]]) -> None:
    """Grouped bars with CI whiskers: ``series`` maps a legend label to one rate block per group."""
    width = 0.8 / max(len(series), 1)
    for i, (label, blocks) in enumerate(series.items()):
        vals = [_err(b) for b in blocks]
        xs = [j - 0.4 + width / 2 + i * width for j in range(len(groups))]
        ax.bar(xs, [v[0] for v in vals], width=width, label=label,
               yerr=[[v[1] for v in vals], [v[2] for v in vals]], capsize=2, error_kw={"elinewidth": 0.8})
        for x, v in zip(xs, vals):
            if v[0] != v[0]:  # no admitted trial: say so instead of leaving a gap that reads as 0 %
                ax.text(x, 2, "n=0", rotation=90, ha="center", va="bottom", fontsize=6, color="#777777")
    # labels are tilted whenever they could touch: a bar group is ~1 inch wide, a long class name is wider
    tilt = len(groups) > 4 or max((len(g) for g in groups), default=0) > 9
    ax.set_xticks(range(len(groups)), groups, rotation=35 if tilt else 0, ha="right" if tilt else "center",
                  rotation_mode="anchor")
    ax.set_xlim(-0.6, len(groups) - 0.4)
    ax.set(ylabel="stable hold | admitted (%)", ylim=(0, 110))
    _legend_above(ax, len(series))


def _legend_above(ax, n: int) -> None:
    """The legend in one row above the axes, where it can never hide a bar or a whisker."""
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=max(1, min(n, 6)), frameon=False)


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def plot_occlusion(out_dir: Path, summary: dict, controllers: list[str]) -> str:
    """Success by occlusion level: one panel per generator, one line per controller."""
    gens = summary["per_generator"]
    fig, axes = plt.subplots(1, len(gens), figsize=(4.2 * len(gens), 3.8), squeeze=False)
    for ax, (gen, g) in zip(axes[0], gens.items()):
        occ = g["per_occlusion"]
        xs = [float(k) * 100 for k in occ]
        # side by side by a fraction of the level spacing, so whiskers at one level stay readable and never
        # drift toward the next level (nor off a one-level axis)
        offsets, spacing = level_offsets(xs, len(controllers))
        for i, c in enumerate(controllers):
            vals = [_err(occ[k]["controllers"][c]) for k in occ]
            ax.errorbar([x + offsets[i] for x in xs], [v[0] for v in vals],
                        yerr=[[v[1] for v in vals], [v[2] for v in vals]], marker="o", capsize=4, label=c,
                        linestyle="-" if len(xs) > 1 else "none")
        ax.set_xticks(xs, [f"{x:g}" for x in xs])
        ax.set_xlim(min(xs) - 0.5 * spacing, max(xs) + 0.5 * spacing)
        ax.set(xlabel="nominal occlusion (%)", ylabel="stable hold | admitted (%)", ylim=(0, 110))
        ax.set_title(f"generator: {gen}", pad=22)
        _legend_above(ax, len(controllers))
    return _save(fig, out_dir / "success_by_occlusion.png")


def plot_classes(out_dir: Path, summary: dict, controllers: list[str]) -> str:
    """Per-class bars (all generators pooled)."""
    per = summary["per_class"]
    names = list(per)
    # room for every controller's bar and a tilted label per class
    fig, ax = plt.subplots(figsize=(max(6.0, len(names) * (0.45 + 0.25 * len(controllers))), 4.2))
    _bars(ax, names, {c: [per[n]["controllers"][c] for n in names] for c in controllers})
    return _save(fig, out_dir / "success_by_class.png")


def plot_heldout(out_dir: Path, summary: dict, controllers: list[str]) -> str | None:
    """Held-out folds: each fold's and the pooled success per controller."""
    folds = summary.get("per_fold")
    if not folds:
        return None
    groups = [f"fold {f}" for f in folds] + ["pooled"]
    blocks = list(folds.values()) + [summary]
    fig, ax = plt.subplots(figsize=(max(5, len(groups) * 1.3), 3.8))
    _bars(ax, groups, {c: [b["controllers"][c] for b in blocks] for c in controllers})
    ax.set_title("held-out categories (unseen in training)")
    return _save(fig, out_dir / "heldout_folds.png")


def plot_ablation(out_dir: Path, summary: dict, controllers: list[str]) -> str | None:
    """Ablation variants on the shared proposal bank (one bar each)."""
    if not any(c.startswith("grasptune:") for c in controllers):
        return None
    labels = [c.split(":", 1)[-1] for c in controllers]
    vals = [_err(summary["controllers"][c]) for c in controllers]
    fig, ax = plt.subplots(figsize=(max(5, len(labels) * 0.9), 4))
    ax.bar(labels, [v[0] for v in vals], yerr=[[v[1] for v in vals], [v[2] for v in vals]], capsize=3,
           color=["#888888" if not c.startswith("grasptune:") else "#1f77b4" for c in controllers])
    ax.set_xticks(range(len(labels)), labels, rotation=40, ha="right")
    ax.set(ylabel="stable hold | admitted (%)", ylim=(0, 110), title="component ablation (one proposal bank)")
    return _save(fig, out_dir / "ablation.png")


def plot_seeds(out_dir: Path, summary: dict) -> str | None:
    """Mean +- std across replicate seeds per controller."""
    seeds = summary.get("seeds")
    if not seeds:
        return None
    names = list(seeds["controllers"])
    fig, ax = plt.subplots(figsize=(max(4, len(names) * 1.1), 3.6))
    ax.bar(names, [seeds["controllers"][c]["mean"] * 100 for c in names],
           yerr=[seeds["controllers"][c]["std"] * 100 for c in names], capsize=4)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.set(ylabel="stable hold (%), mean +- std", ylim=(0, 110), title=f"{len(seeds['seeds'])} seeds")
    return _save(fig, out_dir / "seeds.png")
