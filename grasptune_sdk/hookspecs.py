"""GraspTune's hook specifications: few, keyword-only, documented.

A plugin is a module (or object) listed under the ``grasptune`` entry-point group whose functions
are decorated with :data:`hookimpl`. Built-in components register through exactly the same path.

Two kinds of hook:

* **Registration** (called once per plugin manager): ``grasptune_register`` by
  :func:`~grasptune_sdk.plugins.build_registry`, ``grasptune_add_commands`` by the ``grasptune`` CLI.
* **Observers** (called by the Refiner through :class:`~grasptune_sdk.observers.Observers` in every
  episode it runs: eval workers, collect, the RL env, ``grasptune run``). Observers receive read-only
  descriptions, never the Refiner, and must not command the arm. They run on the control thread, so keep
  them cheap (the real loop has an 8 ms period). An observer that raises is logged and skipped for the rest
  of that episode; the episode itself is never affected.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pluggy

if TYPE_CHECKING:  # pragma: no cover
    from .observers import RunInfo, TickInfo
    from .plugins import Registry
    from .types import GraspProposal, Outcome, StepRecord

PROJECT = "grasptune"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def grasptune_register(registry: "Registry") -> None:
    """Add component classes: ``registry.add("arm", MyArm)``.

    Called by :func:`~grasptune_sdk.plugins.build_registry`, once per plugin, when a registry is built.
    Each class carries its ``name`` and may carry ``Options`` (a frozen dataclass of its constructor
    options; derived from the constructor otherwise) and ``resources`` (the names of live objects, such as
    ``world`` or ``gripper``, that :meth:`~grasptune_sdk.plugins.Registry.make` passes besides the options).
    May import heavy modules; must not open devices.
    """


@hookspec
def grasptune_add_commands(app: Any) -> None:
    """Add Typer sub-commands to the ``grasptune`` CLI (e.g. ``grasptune xense calibrate``).

    Called once when the CLI starts; ``app`` is the root ``typer.Typer``. Import command modules lazily.
    """


@hookspec
def grasptune_episode_start(proposal: "GraspProposal", run: "RunInfo") -> None:
    """Observer: an episode begins, before the pre-grasp move.

    ``proposal`` is the validated proposal (base frame); ``run`` the read-only
    :class:`~grasptune_sdk.observers.RunInfo` (component names, gripper, period, grip force, timing).
    """


@hookspec
def grasptune_tick(tick: "TickInfo") -> None:
    """Observer: one control period elapsed, in any phase (approach, refine, final close, lift, hold).

    Called after the arm's ``sync()`` with a :class:`~grasptune_sdk.observers.TickInfo` (phase, residual,
    closure trigger, latest observation). Sim observers may read the world (e.g. ``peek()``) but never step it.
    """


@hookspec
def grasptune_step(record: "StepRecord") -> None:
    """Observer: one refinement tick was sent (a :class:`~grasptune_sdk.types.StepRecord`).

    Called once per refinement tick, after the envelope and before the arm's ``sync()``; the Refiner adds
    ``latency_s["sync_s"]`` to the record afterwards.
    """


@hookspec
def grasptune_episode_end(outcome: "Outcome") -> None:
    """Observer: an episode ended (held, dropped or aborted) with this :class:`~grasptune_sdk.types.Outcome`."""
