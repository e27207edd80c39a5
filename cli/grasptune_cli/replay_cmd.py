"""``grasptune replay``: re-simulate one trial of an evaluation run and record it (MP4 and Rerun .rrd)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .output import emit_json, fail, json_stdout, user_errors


def replay(
    run_dir: Path = typer.Argument(..., help="An evaluation run directory (results.jsonl and run.json)."),
    trial: Optional[str] = typer.Option(None, "--trial", help="Trial key GENERATOR/CATEGORY/OCCLUSION/INDEX, e.g. "
                                        "oracle/apple/0/3 (a unique trailing part is enough: apple/0/3)."),
    controller: Optional[str] = typer.Option(None, help="Which controller's episode (default: the trial's first "
                                             "failing controller, else the last one)."),
    out: Optional[Path] = typer.Option(None, help="Output MP4; the .rrd is written beside it with the same name."),
    every: int = typer.Option(4, help="Record every N-th control tick outside refinement (4: 25 frames per simulated "
                              "second, the video's rate; refinement ticks are all recorded)."),
    no_video: bool = typer.Option(False, "--no-video", help="Skip the MP4 (the .rrd only)."),
    no_rerun: bool = typer.Option(False, "--no-rerun", help="Skip the .rrd (the MP4 only)."),
    list_trials: bool = typer.Option(False, "--list", help="List the run's failing trials' keys and exit."),
    json_out: bool = typer.Option(False, "--json", help="Print the replay's result as JSON only."),
) -> None:
    """Re-simulate a trial from its recorded seed and proposal; check the outcome equals the results row."""
    from grasptune_sdk.errors import InvalidInputError
    from grasptune_sdk.replay.trial import RunRows, replay_trial

    with user_errors(), json_stdout(json_out):
        run = RunRows.load(run_dir)
        if list_trials:
            for r in run.failing():
                typer.echo(f"{run.key(r)}  {r['controller']}  {r.get('reason', '')}")
            return
        if trial is None or out is None:
            fail("--trial KEY and --out FILE are required (or --list)")
        if every < 1:
            raise InvalidInputError("every", every, "an integer >= 1")
        result = replay_trial(run_dir, trial, out, controller, every=every, video=not no_video, rerun=not no_rerun,
                              run=run)
    if json_out:
        emit_json(result.to_json())
        return
    rec, rep = result.recorded, result.replayed
    typer.echo(f"trial {result.key} ({result.controller}): recorded {_verdict(rec)}, replayed {_verdict(rep)}")
    if result.matches:
        typer.echo("replayed outcome equals the results row (hold, reason, phase, steps, trigger, final residual)")
    else:
        typer.echo("WARNING: the replay does NOT match the results row:", err=True)
        for k, (a, b) in result.mismatches.items():
            typer.echo(f"  {k}: recorded {a!r}, replayed {b!r}", err=True)
    for kind, path in result.files.items():
        typer.echo(f"{kind}: {path}")
    typer.echo(f"{result.frames} frames in {result.wall_s:.1f} s")
    if not result.matches:
        raise typer.Exit(3)


def _verdict(row: dict) -> str:
    return f"{'held' if row.get('stable_hold') else 'failed'} ({row.get('reason', '')}, " \
           f"{row.get('refinement_steps', 0)} steps, trigger {row.get('final_close_trigger') or '-'})"
