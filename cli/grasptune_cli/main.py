"""The ``grasptune`` command line: wiring only; one module per command.

Plugins add their own sub-commands through the ``grasptune_add_commands(app)`` hook.
"""

from __future__ import annotations

import os

import typer

from .eval_cmd import eval_command
from .plugins_cmd import plugins

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering before anything imports mujoco

app = typer.Typer(help="GraspTune: tactile-driven refinement of visual grasp proposals.", no_args_is_help=True,
                  pretty_exceptions_enable=False, add_completion=False)
app.command("eval")(eval_command)
app.command("plugins")(plugins)


def _not_yet(name: str, issue: str):
    def cmd() -> None:
        typer.echo(f"error: `grasptune {name}` is not implemented yet ({issue})", err=True)
        raise typer.Exit(2)

    cmd.__doc__ = f"Not implemented yet: {issue}."
    return cmd


def _optional(module: str, attr: str, name: str, issue: str) -> None:
    try:
        mod = __import__(f"grasptune_cli.{module}", fromlist=[attr])
        app.command(name)(getattr(mod, attr))
    except ImportError:
        app.command(name)(_not_yet(name, issue))


_optional("propose_cmd", "propose", "propose", "the proposal-adapters issue")
_optional("collect_cmd", "collect", "collect", "the learned-policy issue")
_optional("train_cmd", "train", "train", "the learned-policy issue")
_optional("run_cmd", "run", "run", "the hardware issue")
_optional("replay_cmd", "replay", "replay", "the replay issue")
_optional("export_cmd", "export", "export", "the LeRobot export issue")
from .bench_cmd import bench_app  # noqa: E402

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
