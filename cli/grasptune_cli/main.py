"""The ``grasptune`` command line: wiring only; one module per command.

Plugins add their own sub-commands through the ``grasptune_add_commands(app)`` hook: the built-in hardware
plugin adds ``run``, ``hw check`` and ``xense calibrate`` exactly as a third-party plugin would.
"""

from __future__ import annotations

import os

import typer

from .bench_cmd import bench_app
from .collect_cmd import collect
from .eval_cmd import eval_command
from .export_cmd import export
from .plugins_cmd import plugins
from .propose_cmd import propose
from .replay_cmd import replay
from .train_cmd import train

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering before anything imports mujoco

app = typer.Typer(help="GraspTune: tactile-driven refinement of visual grasp proposals.", no_args_is_help=True,
                  pretty_exceptions_enable=False, add_completion=False)
app.command("eval")(eval_command)
app.command("plugins")(plugins)
app.command("propose")(propose)
app.command("collect")(collect)
app.command("train")(train)
app.command("replay")(replay)
app.command("export")(export)
app.add_typer(bench_app, name="bench")


def _plugin_commands() -> None:
    from grasptune_sdk.plugins import get_plugin_manager

    try:
        get_plugin_manager().hook.grasptune_add_commands(app=app)
    except Exception as exc:  # a broken plugin must not take the whole CLI down
        typer.echo(f"warning: a plugin failed to add its commands: {exc}", err=True)


_plugin_commands()


def main() -> None:
    app()
