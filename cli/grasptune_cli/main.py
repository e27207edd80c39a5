"""The ``grasptune`` command line: wiring only; one module per command."""

from __future__ import annotations

import typer

app = typer.Typer(help="GraspTune: tactile-driven refinement of visual grasp proposals.", no_args_is_help=True)


def main() -> None:
    app()
