"""``grasptune plugins``: every registered component, its kind, distribution and availability."""

from __future__ import annotations

import shutil

import typer

from .output import emit_json, json_stdout, user_errors


def plugins(json_out: bool = typer.Option(False, "--json", help="Print a JSON list instead of a table.")) -> None:
    """List registered components (kind, name, distribution, whether their optional dependencies import)."""
    from grasptune_sdk.plugins import build_registry

    with user_errors(), json_stdout(json_out):
        comps = build_registry().components()
    if json_out:
        emit_json([c.to_json() for c in comps])
        return
    for line in format_rows(comps, shutil.get_terminal_size((80, 24)).columns):
        typer.echo(line)
    typer.echo("distributions and full summaries: grasptune plugins --json")


def format_rows(comps, width: int) -> list[str]:
    """One line per component, never wider than ``width``: aligned kind / name / availability, then as much
    of the summary as fits (cut with an ellipsis)."""
    kind_w = max(len("kind"), *(len(c.kind) for c in comps))
    name_w = max(len("name"), *(len(c.name) for c in comps))
    avail = ["yes" if c.available else f"no: {', '.join(c.missing)}" for c in comps]
    avail_w = min(24, max(len("available"), *(len(a) for a in avail)))

    def line(kind: str, name: str, available: str, summary: str) -> str:
        available = available if len(available) <= avail_w else available[:avail_w - 1] + "\u2026"
        head = f"{kind:<{kind_w}}  {name:<{name_w}}  {available:<{avail_w}}  "
        room = max(width - len(head), 0)
        return head + (summary if len(summary) <= room else summary[:max(room - 1, 0)] + "\u2026")

    return [line("kind", "name", "available", "summary")] + [line(c.kind, c.name, a, c.summary)
                                                             for c, a in zip(comps, avail)]
