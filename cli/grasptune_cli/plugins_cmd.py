"""``grasptune plugins``: every registered component, its kind, distribution and availability."""

from __future__ import annotations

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
    from rich.console import Console
    from rich.table import Table

    table = Table(title="GraspTune components")
    for col in ("kind", "name", "distribution", "available", "summary"):
        table.add_column(col)
    for c in comps:
        avail = "yes" if c.available else f"no (needs {', '.join(c.missing)})"
        table.add_row(c.kind, c.name, c.distribution, avail, c.summary)
    Console().print(table)
