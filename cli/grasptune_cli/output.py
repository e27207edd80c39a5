"""Output discipline shared by every command.

With ``--json`` a command writes exactly one JSON document to standard output and nothing else there:
:func:`json_stdout` points file descriptor 1 at standard error while the command runs (so progress, logs
and anything a vendor library prints land on stderr), then restores it for the document itself.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from typing import Any, Iterator

import typer

from grasptune_sdk.errors import GraspTuneError


@contextlib.contextmanager
def json_stdout(enabled: bool) -> Iterator[None]:
    if not enabled:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def emit_json(doc: Any) -> None:
    sys.stdout.write(json.dumps(doc, allow_nan=True) + "\n")
    sys.stdout.flush()


def fail(message: str, code: int = 2) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Turn GraspTune's own errors into a one-line message and exit code 2, never a traceback."""
    try:
        yield
    except GraspTuneError as exc:
        fail(str(exc))
