"""How the Refiner reports to observer plugins: through the plugin manager's hooks, never through itself.

Every episode the Refiner runs (eval workers, ``grasptune collect``, the RL env, the real cell) calls the
``grasptune_episode_start`` / ``grasptune_tick`` / ``grasptune_step`` / ``grasptune_episode_end`` hooks of
one :class:`Observers` relay, which wraps a pluggy manager built from the ``grasptune`` entry points (plus
any observer object a caller registers, such as the replay recorder or ``grasptune run``'s tick log).

Observers see read-only descriptions (:class:`RunInfo`, :class:`TickInfo`, the frozen
:class:`~grasptune_sdk.types.StepRecord` and :class:`~grasptune_sdk.types.Outcome`), never the Refiner,
so an observer cannot command the arm. Each implementation is called on its own: one that raises is
logged once and skipped for the rest of that episode, and the episode goes on exactly as without it.
"""

from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np
import pluggy

from .execution import ExecutionTiming
from .types import GraspProposal, Phase

if TYPE_CHECKING:  # pragma: no cover
    from .observation import Observation

LOG = logging.getLogger("grasptune.observers")
HOOKS = ("grasptune_episode_start", "grasptune_tick", "grasptune_step", "grasptune_episode_end")


@dataclass(frozen=True)
class RunInfo:
    """What an episode is about to execute, for ``grasptune_episode_start``.

    ``proposal`` is the validated proposal (pose in the robot base frame, metres); ``arm``, ``tactile``,
    ``camera`` and ``policy`` are the components' registered names (``camera`` None without one);
    ``control_period_s`` the arm's period in seconds; ``grip_force_n`` the force limit in newtons.
    """

    proposal: GraspProposal
    arm: str
    tactile: str
    camera: str | None
    policy: str
    refines: bool
    gripper: str
    max_opening_m: float
    control_period_s: float
    grip_force_n: float
    timing: ExecutionTiming


@dataclass(frozen=True)
class TickInfo:
    """One elapsed control period, for ``grasptune_tick`` (called after the arm's ``sync()``).

    ``tick`` counts the episode's control periods from 1; ``residual`` is a copy of the envelope's
    ``(dx_m, dy_m, dz_m, dyaw_rad)`` in the proposal's TCP frame; ``closure_trigger`` is why final closure
    fired (``""`` while refining, ``"raw"`` for a policy that does not refine); ``observation`` the latest
    refinement observation (None before the first one).
    """

    tick: int
    phase: Phase
    residual: np.ndarray
    closure_trigger: str
    refines: bool
    observation: "Observation | None"


def component_name(obj: Any) -> str:
    """A component's registered ``name`` (the class name for an unregistered stand-in)."""
    name = getattr(type(obj), "name", None) or getattr(obj, "name", None)
    return str(name) if name else type(obj).__name__


class Observers:
    """Calls the observer hooks of ``pm`` (default: a fresh manager from the ``grasptune`` entry points).

    ``failures`` lists ``(plugin, hook, repr(exception))`` for every observer call that raised.
    """

    def __init__(self, pm: pluggy.PluginManager | None = None) -> None:
        if pm is None:
            from .plugins import get_plugin_manager

            pm = get_plugin_manager()
        self.pm = pm
        self.failures: list[tuple[str, str, str]] = []
        self._skipped: set[int] = set()

    @contextlib.contextmanager
    def attached(self, *observers: Any) -> Iterator["Observers"]:
        """Register ``observers`` (objects whose methods are marked ``@hookimpl``) for the block's duration."""
        added = [o for o in observers if o is not None and not self.pm.is_registered(o)]
        for o in added:
            self.pm.register(o)
        try:
            yield self
        finally:
            for o in added:
                self.pm.unregister(o)

    def wants(self, hook: str) -> bool:
        """Whether any plugin implements ``hook`` (the Refiner builds a :class:`TickInfo` only then)."""
        return bool(getattr(self.pm.hook, hook).get_hookimpls())

    def episode_start(self, info: RunInfo) -> None:
        self._skipped.clear()
        self._call("grasptune_episode_start", proposal=info.proposal, run=info)

    def tick(self, info: TickInfo) -> None:
        self._call("grasptune_tick", tick=info)

    def step(self, record: Any) -> None:
        self._call("grasptune_step", record=record)

    def episode_end(self, outcome: Any) -> None:
        self._call("grasptune_episode_end", outcome=outcome)

    def _call(self, hook: str, **kwargs: Any) -> None:
        for impl in getattr(self.pm.hook, hook).get_hookimpls():
            if id(impl.function) in self._skipped:
                continue
            try:
                impl.function(**{k: kwargs[k] for k in impl.argnames})
            except Exception as exc:  # an observer must never break the episode it watches
                self._skipped.add(id(impl.function))
                who = self.pm.get_name(impl.plugin) or repr(impl.plugin)
                self.failures.append((who, hook, repr(exc)))
                LOG.warning("observer %s raised in %s: %r; skipped for the rest of this episode", who, hook, exc)
