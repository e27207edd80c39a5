"""``DIR/report.md`` with the run's tables and PNG plots, recomputed from the summary every time.

Plots: success by occlusion per generator and controller with 95 % CI whiskers, and per-class bars.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _pct(x: float) -> str:
    return f"{x * 100:.1f}"


def _rate_cell(r: dict) -> str:
    lo, hi = r["ci95"]
    return f"{_pct(r['rate'])} [{_pct(lo)}, {_pct(hi)}] (n={r['n']})" if r["n"] else "-"


def _table(title: str, groups: dict[str, Any], controllers: list[str]) -> list[str]:
    comps = next(iter(groups.values()))["comparisons"].keys() if groups else []
    head = ["group", *controllers, *comps]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g, block in groups.items():
        cells = [_rate_cell(block["controllers"][c]) for c in controllers]
        for k in comps:
            d = block["comparisons"][k]
            lo, hi = d["ci95"]
            cells.append(f"{d['diff'] * 100:+.1f} [{lo * 100:+.1f}, {hi * 100:+.1f}]")
        lines.append("| " + " | ".join([g, *cells]) + " |")
    return lines + [""]


def _plot_occlusion(path: Path, summary: dict, controllers: list[str]) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    occ = summary["per_occlusion"]
    xs = [float(k) * 100 for k in occ]
    for c in controllers:
        ys = [occ[k]["controllers"][c]["rate"] * 100 for k in occ]
        err = [[(occ[k]["controllers"][c]["rate"] - occ[k]["controllers"][c]["ci95"][0]) * 100 for k in occ],
               [(occ[k]["controllers"][c]["ci95"][1] - occ[k]["controllers"][c]["rate"]) * 100 for k in occ]]
        ax.errorbar(xs, ys, yerr=err, marker="o", capsize=4, label=c)
    gens = ", ".join(summary["per_generator"].keys())
    ax.set(xlabel="nominal occlusion (%)", ylabel="stable hold | admitted (%)", title=f"generator: {gens}",
           ylim=(0, 105))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_classes(path: Path, summary: dict, controllers: list[str]) -> None:
    per = summary["per_class"]
    names = list(per)
    fig, ax = plt.subplots(figsize=(max(6, len(names) * 0.5), 4))
    width = 0.8 / max(len(controllers), 1)
    for i, c in enumerate(controllers):
        ax.bar([j + i * width for j in range(len(names))], [per[n]["controllers"][c]["rate"] * 100 for n in names],
               width=width, label=c)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(names))], names, rotation=60, ha="right")
    ax.set(ylabel="stable hold (%)", ylim=(0, 105))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(out_dir: Path, summary: dict, config) -> Path:
    """Write ``report.md`` and its PNGs into ``out_dir``; returns the report path."""
    out_dir = Path(out_dir)
    controllers = list(config.controllers)
    _plot_occlusion(out_dir / "success_by_occlusion.png", summary, controllers)
    _plot_classes(out_dir / "success_by_class.png", summary, controllers)
    p = summary["proposals"]
    lines = [
        "# GraspTune evaluation report", "",
        f"Generator `{config.generator}`, controllers {', '.join(controllers)}, {config.trials} trial(s) per "
        f"(class, occlusion) cell, base seed {config.seed}, oracle noise {config.noise_mm} mm / {config.noise_deg} deg, "
        f"tactile {config.tactile_shape[0]}x{config.tactile_shape[1]}.", "",
        f"Trials {p['trials']}; with an admitted proposal {p['trials_with_admitted']}; proposals produced "
        f"{p['produced']}, admitted {p['admitted_total']}; errored episodes {p['errors']}.", "",
        "Rates are P(stable hold | proposal admitted), in %, with normal-approximation 95 % intervals; "
        "differences use the interval for two independent binomial proportions.", "",
        *_table("Overall", {"all": summary}, controllers),
        *_table("By generator", summary["per_generator"], controllers),
        *_table("By occlusion", summary["per_occlusion"], controllers),
        *_table("By class", summary["per_class"], controllers),
        "![success by occlusion](success_by_occlusion.png)", "",
        "![success by class](success_by_class.png)", "",
    ]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
