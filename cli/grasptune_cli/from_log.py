"""``grasptune eval --from-log LOG [LOG ...]``: the real-robot summary from ``grasptune run`` trial logs.

The summary is :func:`grasptune_sdk.trial_log.summarize_logs`, the same document (rates, 95 % CIs,
per-generator and per-class blocks) a simulated ``grasptune eval`` writes, plus a ``run`` block naming the
logs and how often the automatic judge agreed with the operator. Printed: the same table as a simulated run
and the per-category success counts. ``--out DIR`` writes ``summary.json`` and ``report.md`` (the paper's
real-robot tables: overall success with the gain, and per-category counts) with a per-class plot.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Optional

import typer

from .output import emit_json, json_stdout, user_errors


def table_overall(summary: dict, controllers: list[str]):
    """The paper's real-robot table: per generator and controller, k/n, rate [95 % CI], gain over the first."""
    from grasptune_sdk.bench.tables import Table, diff_cell, rate_cell

    rows = []
    for gen, g in summary["per_generator"].items():
        for c in controllers:
            r = g["controllers"][c]
            gain = g["comparisons"].get(f"{c}-vs-{controllers[0]}")
            rows.append([f"{gen} + {c}", f"{r['successes']}/{r['n']}", rate_cell(r), diff_cell(gain) if gain else "-"])
    return Table("Real-robot stable grasp execution (operator-confirmed 3 s hold)",
                 ["execution", "success trials", "success rate % [95 % CI]", f"gain vs {controllers[0]} (pp)"], rows)


def table_class_counts(summary: dict, controllers: list[str]):
    """The paper's per-category table: successful trials out of admitted trials, per controller."""
    from grasptune_sdk.bench.tables import Table

    rows = [[cls, *[f"{b['controllers'][c]['successes']}/{b['controllers'][c]['n']}" for c in controllers]]
            for cls, b in summary["per_class"].items()]
    return Table("Per-category real-robot stable-grasp success (successes/trials)", ["category", *controllers], rows)


def render_text(table) -> str:
    """A Table as aligned plain-text columns."""
    grid = [table.head, *table.rows]
    widths = [max(len(str(row[i])) for row in grid) for i in range(len(table.head))]
    lines = [table.title] + ["  ".join(str(v).ljust(w) for v, w in zip(row, widths)).rstrip() for row in grid]
    return "\n".join(lines)


def _run_block(logs: list[Path], records: list, controllers: list[str]) -> dict[str, Any]:
    from grasptune_sdk.trial_log import judge_agreement

    agree = judge_agreement(records)
    note = (f"Outcomes are the operator's confirmations; the automatic judge agreed on {agree['agree']} of "
            f"{agree['judged']} judged trials.")
    return {"protocol": "real", "logs": [str(p) for p in logs], "controllers": controllers,
            "trials_logged": len(records), "judge_agreement": agree, "notes": [note]}


def write_outputs(out: Path, summary: dict, controllers: list[str]) -> Path:
    """``summary.json``, ``report.md`` and the per-class plot into ``out``; returns the report's path."""
    from grasptune_sdk.bench import plots, tables
    from grasptune_sdk.bench.report import Heading, Image, Para, render_markdown

    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    p, run = summary["proposals"], summary["run"]
    intro = [f"Trial logs: {', '.join(f'`{x}`' for x in run['logs'])}; controllers {', '.join(controllers)}; "
             f"{run['trials_logged']} logged runs over {p['trials']} trials, {p['trials_with_admitted']} with an "
             "admitted proposal.",
             "Rates are P(stable hold | proposal admitted), in %, with normal-approximation 95 % intervals; "
             "differences use the interval for two independent binomial proportions.", *run["notes"]]
    blocks = [Heading("GraspTune real-robot report"), *[Para(x) for x in intro], table_overall(summary, controllers),
              table_class_counts(summary, controllers), tables.table_classes(summary, controllers),
              tables.table_proposals(summary), Image(plots.plot_classes(out, summary, controllers), "success by class")]
    path = out / "report.md"
    path.write_text(render_markdown(blocks))
    return path


def collect_logs(from_log: Optional[list[Path]], more_logs: Optional[list[Path]]) -> Optional[list[Path]]:
    """The logs of ``--from-log A [B ...]``: the option's values plus the arguments after it; None without
    ``--from-log`` (a simulated run). Arguments without ``--from-log`` are a usage error."""
    from .output import fail

    if not from_log:
        if more_logs:
            fail(f"unexpected argument {str(more_logs[0])!r} (trial logs go after --from-log)")
        return None
    return [*from_log, *(more_logs or [])]


def from_log_command(logs: list[Path], out: Optional[Path] = None, json_out: bool = False) -> None:
    """Summarize real-robot trial logs like a simulated run; with ``json_out`` print only the summary JSON."""
    from grasptune_sdk.bench.summary import format_table
    from grasptune_sdk.trial_log import controller_order, load_logs, summarize_records

    with user_errors(), json_stdout(json_out):
        records = load_logs([str(p) for p in logs])
        controllers = controller_order(records)
        summary = summarize_records(records, controllers)
        summary["run"] = _run_block(logs, records, controllers)
        report = write_outputs(out, summary, controllers) if out is not None else None
    if json_out:
        emit_json(summary)
        return
    typer.echo(format_table(summary))
    typer.echo("")
    typer.echo(render_text(table_class_counts(summary, controllers)))
    if report is not None:
        typer.echo(f"summary: {out / 'summary.json'}\nreport: {report}")
