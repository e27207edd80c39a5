"""``grasptune export``: write a demonstration store in another format (LeRobot)."""

from __future__ import annotations

from pathlib import Path

import typer

from .output import emit_json, json_stdout, user_errors

FORMATS = ("lerobot",)


def export(
    store: Path = typer.Argument(..., help="A demonstration store folder (from `grasptune collect`)."),
    out: Path = typer.Option(..., help="Output dataset folder (must not exist yet)."),
    format: str = typer.Option("lerobot", "--format", help="Output format: lerobot (needs the 'lerobot' extra)."),
    repo_id: str = typer.Option("grasptune/demonstrations", help="The LeRobot repo id recorded in the dataset."),
    json_out: bool = typer.Option(False, "--json", help="Print the export summary as JSON only."),
) -> None:
    """Export demonstrations as a LeRobot dataset (states, actions, tactile and depth image streams, tasks)."""
    from grasptune_sdk.errors import InvalidInputError

    with user_errors(), json_stdout(json_out):
        if format not in FORMATS:
            raise InvalidInputError("format", format, " | ".join(FORMATS))
        doc = run_export(store, out, repo_id)
    if json_out:
        emit_json(doc)
    else:
        typer.echo(f"wrote {doc['episodes']} episodes, {doc['frames']} frames as a LeRobot dataset in "
                   f"{doc['wall_s']:.0f} s -> {out}")


def run_export(store: Path, out: Path, repo_id: str) -> dict:
    from grasptune_sdk.learn.lerobot_export import export_lerobot

    result = export_lerobot(store, out, repo_id)
    return {"root": str(result.root), "repo_id": result.repo_id, "episodes": result.episodes,
            "frames": result.frames, "wall_s": result.wall_s}
