"""Stage III's learning record: one CSV row per PPO iteration and a PNG learning curve beside the checkpoint.

The curve shows, per iteration, the share of the rollout's finished episodes that held (with its Wilson 95 %
interval), the mean episode return, and the KL to the warm start with the anchor weight in force, so a reader
sees at a glance whether PPO moved the policy and whether that helped.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..bench.stats import wilson

CSV_FIELDS = ("iteration", "steps", "episodes", "held", "success_rate", "success_low", "success_high",
              "mean_return", "anchor_kl", "anchor_coef", "teacher_mse", "teacher_coef", "approx_kl", "v_loss",
              "pg_loss", "clipfrac", "std", "reward_mean")


def _interval(it: dict) -> tuple[float, float]:
    n, k = int(it.get("episodes", 0)), int(it.get("held", 0))
    return wilson(k, n) if n else (math.nan, math.nan)


def write_iterations_csv(path: str | Path, iterations: list[dict]) -> Path:
    """``iterations`` (PPOTrainer's per-iteration statistics) as CSV, Wilson bounds of the success rate added."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for it in iterations:
            lo, hi = _interval(it)
            w.writerow({**{k: it.get(k, "") for k in CSV_FIELDS}, "success_low": lo, "success_high": hi})
    return path


def save_learning_curve(path: str | Path, iterations: list[dict], title: str = "Stage III PPO") -> Path:
    """Three panels over iterations: success with its interval, mean return, KL to the warm start."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x = np.array([it["iteration"] for it in iterations], dtype=float)
    fig = Figure(figsize=(9, 3.2), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    rate = np.array([it.get("success_rate", math.nan) for it in iterations], dtype=float)
    bounds = np.array([_interval(it) for it in iterations], dtype=float).reshape(-1, 2)
    axes[0].plot(x, rate, marker="o", color="tab:green")
    axes[0].fill_between(x, bounds[:, 0], bounds[:, 1], color="tab:green", alpha=0.2, label="Wilson 95 %")
    axes[0].set_ylim(0, 1)
    axes[0].set_title("episodes held")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[1].plot(x, [it.get("mean_return", math.nan) for it in iterations], marker="o")
    axes[1].set_title("mean episode return")
    axes[2].plot(x, [it.get("anchor_kl", math.nan) for it in iterations], marker="o", label="KL to warm start")
    axes[2].plot(x, [it.get("anchor_coef", math.nan) for it in iterations], ls="--", label="anchor weight")
    axes[2].set_title("anchor")
    axes[2].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(str(path))
    return Path(path)
