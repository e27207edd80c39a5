"""Runs evaluation trials: one MuJoCo world per process, every controller on the same proposal and seed.

A proposal source is any registered ``proposal`` component with
``propose_sim(world, scene, rng) -> list[GraspProposal]`` (best first). The runner screens the list with
the world, takes the top admitted proposal, and hands that same proposal to every controller, each on a
freshly reset world with the trial's seed. Rows go back to the parent, which appends them durably.
"""

from __future__ import annotations

import os
import time
import traceback
from typing import Any

import numpy as np

from ..plugins import build_registry
from ..refiner import Refiner
from ..types import GraspProposal, Outcome
from .plan import EvalConfig, Trial

_WORKER: "_Worker | None" = None  # one per process; built lazily in the worker


def build_component(registry, kind: str, name: str, config: EvalConfig):
    """Instantiate a component, passing the run's options to those that take them (``from_eval_config``)."""
    cls = registry.get(kind, name)
    factory = getattr(cls, "from_eval_config", None)
    return factory(config) if factory else cls()


class _Worker:
    def __init__(self, config: EvalConfig) -> None:
        from ..sim import SimWorld  # imported here: MuJoCo and EGL start only in workers

        self.config = config
        registry = build_registry()
        self.world = SimWorld(tactile_shape=tuple(config.tactile_shape), objects_dir=config.objects_dir,
                              grip_force_n=config.grip_force_n)
        self.source = build_component(registry, "proposal", config.generator, config)
        self.policies = {name: build_component(registry, "policy", name, config) for name in config.controllers}

    def propose(self, trial: Trial) -> tuple[GraspProposal | None, dict[str, Any]]:
        from ..sim import EpisodeSpec

        scene = self.world.reset(EpisodeSpec(category=trial.category, seed=trial.seed, occlusion=trial.occlusion))
        rng = np.random.default_rng(trial.seed)
        proposals = list(self.source.propose_sim(self.world, scene, rng))
        admitted, reasons = None, []
        n_admitted = 0
        for p in proposals:
            verdict = self.world.screen(p)
            if verdict.admitted:
                n_admitted += 1
                admitted = admitted or p
            else:
                reasons.append(verdict.reason)
        surface = self.world.object_points_base()
        info = {
            "n_proposals": len(proposals), "n_admitted": n_admitted,
            "top_to_object_m": _box_distance(admitted.pose[:3, 3], surface) if admitted is not None else None,
            "occlusion_achieved": float(getattr(scene, "occlusion_achieved", float("nan"))),
            "screen_reason": reasons[0] if (reasons and admitted is None) else "",
        }
        return admitted, info

    def execute(self, trial: Trial, controller: str, proposal: GraspProposal) -> Outcome:
        from ..sim import EpisodeSpec

        self.world.reset(EpisodeSpec(category=trial.category, seed=trial.seed, occlusion=trial.occlusion))
        refiner = Refiner(self.world.arm, self.world.tactile, self.policies[controller], self.world.camera,
                          grip_force_n=self.config.grip_force_n, judge=self.world.judge_hold)
        return refiner.execute(proposal)


def _box_distance(point_m: np.ndarray, surface_m: np.ndarray) -> float:
    """Distance from a point to the object's axis-aligned bounding box (0 inside), metres."""
    lo, hi = surface_m.min(axis=0), surface_m.max(axis=0)
    return float(np.linalg.norm(np.maximum(np.maximum(lo - point_m, 0.0), point_m - hi)))


def _init_worker(config_json: dict) -> None:
    global _WORKER
    os.environ.setdefault("MUJOCO_GL", "egl")
    _WORKER = _Worker(EvalConfig.from_json(config_json))


def _base_row(trial: Trial, controller: str) -> dict[str, Any]:
    return {"generator": trial.generator, "category": trial.category, "occlusion": trial.occlusion,
            "seed": trial.seed, "trial": trial.index, "controller": controller}


def run_trial(trial: Trial, controllers: list[str]) -> list[dict[str, Any]]:
    """Run ``controllers`` on one trial in this process; never raises (errors become rows)."""
    assert _WORKER is not None, "call _init_worker first"
    t0 = time.perf_counter()
    try:
        proposal, info = _WORKER.propose(trial)
    except Exception as exc:  # a generator crash fails this trial only
        err = f"error in proposal: {exc!r}"
        return [{**_base_row(trial, c), "admitted": False, "stable_hold": False, "reason": err, "error": True,
                 "traceback": traceback.format_exc(limit=5)} for c in controllers]
    rows = []
    for c in controllers:
        row = {**_base_row(trial, c), **info, "admitted": proposal is not None}
        if proposal is None:
            row.update(stable_hold=False, reason=f"no admitted proposal ({info['screen_reason'] or 'none produced'})")
            rows.append(row)
            continue
        row["proposal"] = proposal.to_json()
        t1 = time.perf_counter()
        try:
            out = _WORKER.execute(trial, c, proposal)
            row.update(stable_hold=out.stable_hold, reason=out.reason, phase=out.phase.value,
                       refinement_steps=out.refinement_steps, final_close_trigger=out.final_close_trigger,
                       post_close_ready=out.post_close_ready,
                       final_residual=None if out.final_residual is None else [float(v) for v in out.final_residual])
        except Exception as exc:
            row.update(stable_hold=False, reason=f"error: {exc!r}", error=True,
                       traceback=traceback.format_exc(limit=5))
        row["wall_s"] = time.perf_counter() - t1
        rows.append(row)
    for r in rows:
        r["trial_wall_s"] = time.perf_counter() - t0
    return rows
