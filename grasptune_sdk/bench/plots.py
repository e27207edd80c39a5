"""The report's PNG plots, drawn from the summary (never from anything but ``results.jsonl``).

Every plot shows rates in % with normal-approximation 95 % CI whiskers. Each function writes one PNG and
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
    return r["rate"] * 100, (r["rate"] - lo) * 100, (hi - r["rate"]) * 100


def _bars(ax, groups: list[str], series: dict[str, list[dict]]) -> None:
    """Grouped bars with CI whiskers: ``series`` maps a legend label to one rate block per group."""
    width = 0.8 / max(len(series), 1)
    for i, (label, blocks) in enumerate(series.items()):
        vals = [_err(b) for b in blocks]
        xs = [j + i * width for j in range(len(groups))]
        ax.bar(xs, [v[0] for v in vals], width=width, label=label,
               yerr=[[v[1] for v in vals], [v[2] for v in vals]], capsize=2, error_kw={"elinewidth": 0.8})
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(groups))], groups, rotation=60 if len(groups) > 6 else 0,
                  ha="right" if len(groups) > 6 else "center")
    ax.set(ylabel="stable hold | admitted (%)", ylim=(0, 110))
    ax.legend(fontsize=7)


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
        for i, c in enumerate(controllers):
            vals = [_err(occ[k]["controllers"][c]) for k in occ]
            dodge = (i - (len(controllers) - 1) / 2) * 0.8  # side by side, so overlapping whiskers stay readable
            ax.errorbar([x + dodge for x in xs], [v[0] for v in vals], yerr=[[v[1] for v in vals], [v[2] for v in vals]], marker="o",
                        capsize=4, label=c)
        ax.set(xlabel="nominal occlusion (%)", ylabel="stable hold | admitted (%)", title=f"generator: {gen}",
               ylim=(0, 110))
        ax.legend(fontsize=7)
    return _save(fig, out_dir / "success_by_occlusion.png")


def plot_classes(out_dir: Path, summary: dict, controllers: list[str]) -> str:
    """Per-class bars (all generators pooled)."""
    per = summary["per_class"]
    names = list(per)
    fig, ax = plt.subplots(figsize=(max(6, len(names) * 0.55), 4))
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
