"""Runs evaluation trials: one MuJoCo world per process, every controller on the same proposal and seed.

A proposal source is any registered ``proposal`` component with
``propose_sim(world, scene, rng) -> list[GraspProposal]`` (best first). The runner screens the list with
the world, takes the top admitted proposal, and hands that same proposal to every controller, each on a
freshly reset world with the trial's seed. A trial that already has rows (resumed with controllers
missing) reuses the proposal recorded there instead of asking the generator again. Rows go back to the
caller, which appends them durably. The same :class:`TrialWorker` serves local processes and Ray actors.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from ..bank import select
from ..envelope import EnvelopeBounds
from ..execution import ExecutionTiming
from ..observers import Observers
from ..plugins import build_registry, get_plugin_manager
from ..refiner import Refiner
from ..types import GraspProposal, Outcome
from .components import generator_options, policy_options
from .config import EvalConfig
from .plan import Trial, bind
from .rows import TrialRow

_WORKER: "TrialWorker | None" = None  # one per local worker process
PROPOSAL_INFO = ("n_proposals", "n_admitted", "top_to_object_m", "occlusion_achieved", "screen_reason", "draw",
                 "truth_screen")


class TrialWorker:
    """One simulated world plus the run's generators and policies, built lazily and cached."""

    def __init__(self, config: EvalConfig, run_dir: str) -> None:
        from ..sim import SimWorld  # imported here: MuJoCo and EGL start only in workers

        self.config, self.run_dir = config, Path(run_dir)
        pm = get_plugin_manager()
        self.registry = build_registry(pm)
        self.observers = Observers(pm)  # every episode reports to the plugins' observer hooks
        self.world = SimWorld(tactile_shape=tuple(config.tactile_shape), objects_dir=config.objects_dir,
                              grip_force_n=config.grip_force_n, world=config.world, views=config.views)
        self.tactile = self.registry.make("tactile", config.tactile, world=self.world)
        self.timing = ExecutionTiming()  # the Refiner's timing; the screen checks the poses it executes
        self._sources: dict[str, Any] = {}
        self._policies: dict[tuple[str, str | None], Any] = {}

    def source(self, generator: str):
        if generator not in self._sources:
            self._sources[generator] = self.registry.make(
                "proposal", generator, generator_options(self.registry, self.config, generator))
        return self._sources[generator]

    def policy(self, name: str, checkpoint: str | None):
        key = (name, checkpoint)
        if key not in self._policies:
            self._policies[key] = self.registry.make("policy", name, policy_options(self.registry, name, checkpoint))
        return self._policies[key]

    def propose(self, trial: Trial) -> tuple[GraspProposal | None, dict[str, Any]]:
        from ..sim import EpisodeSpec

        scene = self.world.reset(EpisodeSpec(category=trial.category, seed=trial.seed, occlusion=trial.occlusion))
        rng = np.random.default_rng(trial.seed)
        picked = select(self.source(trial.generator).propose_sim(self.world, scene, rng),
                        self.world.screener(self.timing))
        admitted = picked.best
        surface = self.world.object_points_base()
        info = {
            "n_proposals": picked.n, "n_admitted": picked.n_admitted,
            "top_to_object_m": _box_distance(admitted.pose[:3, 3], surface) if admitted is not None else None,
            "occlusion_achieved": float(getattr(scene, "occlusion_achieved", float("nan"))),
            "screen_reason": picked.rejection,
            "draw": self.world.physics.to_json(),
            # what the true geometry says of the admitted proposal (the screen itself saw only the camera's cloud)
            "truth_screen": self.world.screen_truth(admitted, timing=self.timing).reason if admitted is not None else None,
        }
        return admitted, info

    def execute(self, trial: Trial, policy, proposal: GraspProposal, observer=None,
                bounds: EnvelopeBounds | None = None) -> Outcome:
        """One episode of ``trial`` on a freshly reset world, reported to the plugins' observer hooks and to
        ``observer`` (an object with ``@hookimpl`` methods, e.g. a replay recorder) when given. ``bounds``
        replaces the paper's envelope (for measuring what another envelope would allow; runs never pass it)."""
        from ..sim import EpisodeSpec

        scene = self.world.reset(EpisodeSpec(category=trial.category, seed=trial.seed, occlusion=trial.occlusion))
        refiner = Refiner(self.world.arm, self.tactile, policy, self.world.camera,
                          grip_force_n=scene.grip_force_n, judge=self.world.judge_hold, timing=self.timing,
                          observers=self.observers, bounds=bounds)
        with self.observers.attached(observer):
            return refiner.execute(proposal)

    def run_trial(self, trial: Trial, controllers: list[str], recorded: TrialRow | None = None,
                  observer=None) -> list[TrialRow]:
        """Run ``controllers`` on one trial; never raises (errors become rows with ``error: true``).

        ``observer`` (an extra observer plugin, e.g. a replay recorder) is attached to every episode."""
        t0 = time.perf_counter()
        try:
            proposal, info = self._proposal(trial, recorded)
        except Exception as exc:  # a generator crash fails this trial only
            return [base_row(trial, c).replace(error=True, reason=f"error in proposal: {exc!r}",
                                               traceback=traceback.format_exc(limit=5)) for c in controllers]
        bindings = bind(self.config, self.run_dir, trial.fold, trial.run_seed)
        rows = [self._execute_row(trial, bindings[c], proposal, info, observer) for c in controllers]
        return [r.replace(trial_wall_s=time.perf_counter() - t0) for r in rows]

    def _proposal(self, trial: Trial, recorded: TrialRow | None) -> tuple[GraspProposal | None, dict[str, Any]]:
        if recorded is None:
            return self.propose(trial)
        info = {k: getattr(recorded, k) for k in PROPOSAL_INFO}
        return (GraspProposal(**recorded.proposal) if recorded.proposal else None), info

    def _execute_row(self, trial: Trial, binding, proposal: GraspProposal | None, info: dict,
                     observer=None) -> TrialRow:
        row: dict[str, Any] = {**info, "admitted": proposal is not None, "checkpoint": binding.checkpoint or None}
        if proposal is None:
            row.update(stable_hold=False, reason=f"no admitted proposal ({info['screen_reason'] or 'none produced'})")
            return base_row(trial, binding.label).replace(**row)
        row["proposal"] = proposal.to_json()
        t1 = time.perf_counter()
        try:
            with episode_deadline(self.config.episode_timeout_s):
                out = self.execute(trial, self.policy(binding.policy, binding.checkpoint), proposal, observer)
            row.update(stable_hold=out.stable_hold, reason=out.reason, phase=out.phase.value,
                       refinement_steps=out.refinement_steps, final_close_trigger=out.final_close_trigger,
                       post_close_ready=out.post_close_ready,
                       final_residual=None if out.final_residual is None else [float(v) for v in out.final_residual],
                       **self._final_object_state())
        except Exception as exc:  # a controller crash (or a missing checkpoint) fails this episode only
            row.update(stable_hold=False, reason=f"error: {exc!r}", error=True, traceback=traceback.format_exc(limit=5))
        row["wall_s"] = time.perf_counter() - t1
        return base_row(trial, binding.label).replace(**row)


    def _final_object_state(self) -> dict[str, float]:
        """Where the object ended (sim truth, for failure analysis only): height above rest and rotation from
        its rest orientation in degrees (bench/failures.py reads them)."""
        truth = self.world.privileged()
        R0, R1 = self.world.scene.object_pose_base[:3, :3], truth.object_pose_base[:3, :3]
        cos = (np.trace(R0.T @ R1) - 1.0) / 2.0
        return {"final_height_m": float(truth.height_above_rest_m),
                "object_rotation_deg": float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))}


class EpisodeTimeout(Exception):
    """An episode ran past ``EvalConfig.episode_timeout_s`` (a hung policy or generator-side loop)."""


@contextlib.contextmanager
def episode_deadline(seconds: float):
    """Raise :class:`EpisodeTimeout` inside the block after ``seconds`` of wall time (0: no deadline).

    Uses SIGALRM, so it works in a worker's main thread (process pools, Ray actors' default executor) and is
    skipped elsewhere. The handler runs between Python bytecodes: a loop in Python code is interrupted, a
    single native call that never returns is not (the pool's crash handling covers a worker that dies).
    """
    usable = seconds > 0 and hasattr(signal, "SIGALRM") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def on_alarm(signum, frame):
        raise EpisodeTimeout(f"episode ran past {seconds:g} s (episode_timeout_s)")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _box_distance(point_m: np.ndarray, surface_m: np.ndarray) -> float:
    """Distance from a point to the object's axis-aligned bounding box (0 inside), metres."""
    lo, hi = surface_m.min(axis=0), surface_m.max(axis=0)
    return float(np.linalg.norm(np.maximum(np.maximum(lo - point_m, 0.0), point_m - hi)))


def base_row(trial: Trial, controller: str) -> TrialRow:
    """The identifying fields every row of a trial carries (not admitted, not held until said otherwise)."""
    return TrialRow(generator=trial.generator, category=trial.category, occlusion=trial.occlusion, seed=trial.seed,
                    trial=trial.index, controller=controller, run_seed=trial.run_seed, fold=trial.fold)


def crash_rows(trial: Trial, controllers: list[str], reason: str) -> list[TrialRow]:
    """Rows for a trial whose worker process died (segfault, kill): recorded as errors, never lost."""
    return [base_row(trial, c).replace(error=True, reason=reason) for c in controllers]


def init_worker(config_json: dict, run_dir: str) -> None:
    """Process initializer: build this process's world (and die with the parent, see ``watch_parent``)."""
    global _WORKER
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER = TrialWorker(EvalConfig.from_json(config_json), run_dir)


def run_trial(trial: Trial, controllers: list[str], recorded: TrialRow | None = None) -> list[TrialRow]:
    """Entry point for pool workers: run one trial in this process's world (tests inject their own through
    :class:`~grasptune_sdk.bench.pool.WorkerFns`, e.g. one that crashes the worker on chosen trials)."""
    assert _WORKER is not None, "call init_worker first"
    return _WORKER.run_trial(trial, controllers, recorded)
