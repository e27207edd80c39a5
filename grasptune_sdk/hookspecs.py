"""GraspTune's hook specifications: few, keyword-only, documented.

A plugin is a module (or object) listed under the ``grasptune`` entry-point group whose functions
are decorated with :data:`hookimpl`. Built-in components register through exactly the same path.
"""

from __future__ import annotations

from typing import Any

import pluggy

PROJECT = "grasptune"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def grasptune_register(registry: Any) -> None:
    """Add component classes: ``registry.add("arm", MyArm)``. Each class carries its ``name``."""


@hookspec
def grasptune_add_commands(app: Any) -> None:
    """Add Typer sub-commands to the ``grasptune`` CLI (e.g. ``grasptune xense calibrate``)."""


@hookspec
def grasptune_episode_start(proposal: Any, run: Any) -> None:
    """Observer: an episode begins with this (validated) proposal. Must not command the arm."""


@hookspec
def grasptune_step(record: Any) -> None:
    """Observer: one refinement tick finished (a :class:`~grasptune_sdk.types.StepRecord`)."""


@hookspec
def grasptune_tick(run: Any) -> None:
    """Observer: one control period elapsed, in any phase (approach, refine, final close, lift, hold).

    ``run`` is the :class:`~grasptune_sdk.refiner.Refiner` (``phase``, ``envelope.residual``,
    ``last_observation``, ``closure_trigger``). Called after the arm's ``sync()``; must not command the arm.
    """


@hookspec
def grasptune_episode_end(outcome: Any) -> None:
    """Observer: an episode ended with this :class:`~grasptune_sdk.types.Outcome`."""
