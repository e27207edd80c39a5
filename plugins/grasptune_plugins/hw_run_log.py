"""What ``grasptune run`` records while a grasp executes: the per-tick JSONL log, and the dry-run guard.

The tick log gets one ``{"event": "tick", ...}`` line per refinement tick, between an ``episode_start``
and an ``episode_end`` line. A tick holds the contact summary the policy saw (areas in reference pixels,
balance, peaks in metres, centroids in [-1, 1]), the closure decision, the policy's normalised action,
the increment the envelope sent ``(dx_m, dy_m, dz_m, dyaw_rad)`` in the proposal TCP frame with its clip
reasons, the commanded residual, the measured finger opening and the latency split in seconds
(:attr:`~grasptune_sdk.types.StepRecord.latency_s`).

The log is fed by the observer hooks (:class:`RunObserver` is registered with the episode's plugin manager, beside
any entry-point observers); the
Refiner adds ``sync_s`` to a tick's latency after announcing it, so each tick is written when the next one
(or the episode end) arrives. :class:`PolicyTap` keeps the observation the policy acted on, which holds
the peaks and the closure decision that a StepRecord does not carry.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from grasptune_sdk import hookimpl
from grasptune_sdk.protocols import PolicyOutput
from grasptune_sdk.trial_log import to_jsonable


class TickLog:
    """An append-only JSONL file, flushed after every line (a crash loses at most the tick in progress)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "a", encoding="utf-8")

    def write(self, event: str, **fields: Any) -> None:
        doc = {"event": event, "wall_time": time.time(), **fields}
        self._fh.write(json.dumps(to_jsonable(doc), allow_nan=False) + "\n")
        self._fh.flush()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


class PolicyTap:
    """Wraps a policy and keeps the last observation it acted on. With ``observe_only`` a non-refining policy
    (raw) is stood in for by zero actions, so that a dry run still reads ticks; otherwise all passes through."""

    def __init__(self, policy: Any, observe_only: bool = False) -> None:
        self.policy = policy
        self.name = getattr(policy, "name", type(policy).__name__)
        self._zeros = observe_only and not getattr(policy, "refines", True)
        self.refines = True if self._zeros else bool(getattr(policy, "refines", True))
        self.last_obs: Any = None

    def reset(self, proposal: Any) -> None:
        self.last_obs = None
        self.policy.reset(proposal)

    def act(self, obs: Any) -> Any:
        self.last_obs = obs
        return PolicyOutput(np.zeros(4)) if self._zeros else self.policy.act(obs)


def contact_summary(record: Any, obs: Any) -> dict[str, Any]:
    """Areas and balance from the StepRecord; peaks and centroids from the observation it was computed on."""
    out: dict[str, Any] = {"area_left_px": record.area_left_px, "area_right_px": record.area_right_px,
                           "balance": record.balance}
    if obs is not None and getattr(obs, "step", None) == record.step:
        f = obs.features
        out.update(peak_left_m=f.left.peak_m, peak_right_m=f.right.peak_m,
                   centroid_left=[f.left.centroid_row, f.left.centroid_col],
                   centroid_right=[f.right.centroid_row, f.right.centroid_col])
    return out


def closure_summary(obs: Any) -> dict[str, Any] | None:
    if obs is None:
        return None
    c = obs.closure
    return {"close_increment_m": c.close_increment_m, "forward_scale": c.forward_scale, "freeze": c.freeze,
            "strong_unilateral": c.strong_unilateral, "strict_ready": c.strict_ready, "soft_ready": c.soft_ready,
            "final_close": c.final_close, "trigger": c.trigger}


class RunObserver:
    """An observer plugin for one episode: writes the tick log. Never commands the arm."""

    def __init__(self, log: TickLog, tap: PolicyTap, *, dry_run: bool = False, context: dict | None = None) -> None:
        self.log, self.tap, self.dry_run = log, tap, dry_run
        self.context = context or {}
        self.records: list = []  # every StepRecord of the episode, in order
        self._pending: tuple[Any, Any] | None = None

    @hookimpl
    def grasptune_episode_start(self, proposal: Any, run: Any) -> None:
        self.log.write("episode_start", dry_run=self.dry_run, proposal=proposal.to_json(), **self.context)

    @hookimpl
    def grasptune_step(self, record: Any) -> None:
        self.flush()
        self.records.append(record)
        self._pending = (record, self.tap.last_obs)

    @hookimpl
    def grasptune_episode_end(self, outcome: Any) -> None:
        self.flush()
        self.log.write("episode_end", stable_hold_judge=outcome.stable_hold, phase=outcome.phase.value,
                       reason=outcome.reason, refinement_steps=outcome.refinement_steps,
                       final_close_trigger=outcome.final_close_trigger, final_residual=outcome.final_residual)

    def flush(self) -> None:
        """Write the tick held back for its ``sync_s`` (also called when an episode stops early)."""
        if self._pending is None:
            return
        record, obs = self._pending
        self._pending = None
        self.log.write(
            "tick", step=record.step, phase=record.phase.value, dry_run=self.dry_run, sent=not self.dry_run,
            contact=contact_summary(record, obs), closure=closure_summary(obs), finger_width_m=record.finger_width_m,
            action=np.asarray(record.action), sent_delta=np.asarray(record.sent_delta),
            clip_reasons=list(record.clip_reasons),
            residual=np.asarray(record.residual), latency_s=dict(record.latency_s),
        )


class DryRunArm:
    """The arm as a dry run hands it to the Refiner: reads pass through, motion never does.

    ``state``, ``sync`` and the arm's constants come from the real backend; ``servo_tcp``, ``move_free``,
    ``command_fingers`` and ``stop`` are recorded in ``blocked`` and go nowhere. Only these names exist,
    so a method added to some backend later cannot reach the robot through here by accident.
    """

    name: ClassVar[str] = "dry-run"

    def __init__(self, arm: Any) -> None:
        self._arm = arm
        self.action_scale = arm.action_scale
        self.control_period_s = arm.control_period_s
        self.gripper_spec = arm.gripper_spec
        self.scripted_speed_m_s = None  # nothing moves, so nothing needs pacing
        self.blocked: list[str] = []

    def state(self):
        return self._arm.state()

    def sync(self) -> None:
        self._arm.sync()

    def servo_tcp(self, pose_base: np.ndarray) -> None:
        self.blocked.append("servo_tcp")

    def move_free(self, pose_base: np.ndarray) -> None:
        self.blocked.append("move_free")

    def command_fingers(self, width_m: float, force_n: float) -> None:
        self.blocked.append("command_fingers")

    def stop(self) -> None:
        self.blocked.append("stop")

    def close(self) -> None:
        pass  # the real arm is closed by whoever opened it
