"""The Refiner: executes one proposal with tactile refinement. The public entry point.

``execute(proposal)`` runs: validate, pre-grasp and approach, refinement ticks (policy residuals through
the envelope, fingers by the closure schedule), final closure, post-close assessment, lift and hold, and
returns an :class:`~grasptune_sdk.types.Outcome`. The stepwise form ``begin / step / finish`` is the same
code path, so reinforcement learning trains on exactly the deployed loop::

    obs = refiner.begin(proposal)          # None when the policy does not refine (raw)
    while not refiner.done:
        result = refiner.step()            # or step(action) to act from outside (PPO)
    outcome = refiner.finish()

The proposal stays fixed throughout; all residuals are relative to it. The Refiner never sleeps: the
arm backend's ``sync()`` owns the clock (simulation steps physics, hardware waits for the period).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .closure import ClosureConfig, ClosureSchedule
from .contact import ContactTare, features, post_close_ready
from .envelope import Envelope, EnvelopeBounds
from .errors import GraspTuneError, InvalidInputError
from .execution import ExecutionTiming, default_judge
from .geometry import translation
from .observation import STATE_OPENING, Observation, ObservationBuilder
from .observers import Observers, RunInfo, TickInfo, component_name
from .types import GraspProposal, Outcome, Phase, StepRecord


@dataclass(frozen=True)
class StepResult:
    """``obs`` is the next observation (None when refinement is over); ``record`` the tick just done."""

    obs: Observation | None
    record: StepRecord
    done: bool


class _Abort(Exception):
    pass


def _require(component, protocol: str, attributes: tuple[str, ...]) -> None:
    """A clear error for a backend that lacks an attribute its protocol declares (grasptune_sdk.protocols)."""
    missing = [a for a in attributes if not hasattr(component, a)]
    if missing:
        raise InvalidInputError(type(component).__name__, f"no {missing[0]!r}",
                                f"a {protocol} declaring {', '.join(attributes)} (grasptune_sdk.protocols)")


class Refiner:
    """Executes grasp proposals on ``arm`` with ``tactile`` maps, ``camera`` depth and a ``policy``.

    ``judge()`` returns ``(stable_hold, reason)`` after the hold (simulation: the world's judge; default:
    the fingers still hold something). ``observers`` is the hook relay every episode reports to (default:
    one built from the ``grasptune`` entry points; :mod:`grasptune_sdk.observers`). ``privileged()`` (simulation only) is attached to step records for
    training targets and reward, and never reaches the policy. ``tare_frames`` tactile reads at the
    pre-grasp pose, before anything can touch, build the episode's :class:`~grasptune_sdk.contact.ContactTare`.
    """

    def __init__(self, arm, tactile, policy, camera=None, *, grip_force_n: float = 10.0,
                 closure: ClosureConfig | None = None, bounds: EnvelopeBounds | None = None,
                 timing: ExecutionTiming | None = None, judge: Callable[[], tuple[bool, str]] | None = None,
                 privileged: Callable[[], object] | None = None, observers: Observers | None = None,
                 tare_frames: int = 4) -> None:
        if not (0.0 < float(grip_force_n) <= 200.0):
            raise InvalidInputError("grip_force_n", grip_force_n, "(0, 200] newtons")
        _require(arm, "ArmBackend", ("control_period_s", "gripper_spec", "scripted_speed_m_s"))
        _require(tactile, "TactileBackend", ("area_threshold_m",))
        self.arm, self.tactile, self.policy, self.camera = arm, tactile, policy, camera
        self.grip_force_n = float(grip_force_n)
        self.closure_cfg = (closure or ClosureConfig()).for_period(arm.control_period_s)
        self.bounds = bounds or EnvelopeBounds()
        self.timing = timing or ExecutionTiming()
        self.judge = judge or (lambda: default_judge(arm))
        self.privileged = privileged
        self.observers = observers if observers is not None else Observers()
        self.area_threshold_m = float(tactile.area_threshold_m)  # TactileBackend protocol
        if not 1 <= int(tare_frames) <= 100:
            raise InvalidInputError("tare_frames", tare_frames, "1..100 tactile reads")
        self.tare_frames = int(tare_frames)
        self.tare = ContactTare.untared(self.area_threshold_m)  # replaced by each episode's own in begin()
        self._reset_episode()

    # ------------------------------------------------------------------ episode state
    def _reset_episode(self) -> None:
        self.proposal: GraspProposal | None = None
        self.done = True
        self._phase = Phase.VALIDATE
        self._trace: list[StepRecord] = []
        self._pending: Observation | None = None
        self._abort_reason = ""
        self._trigger = ""
        self._step = 0
        self._tick = 0
        self.post_close_ready = None
        self._opening_cmd_m = float("nan")

    @property
    def phase(self) -> Phase:
        return self._phase

    @property
    def last_observation(self) -> Observation | None:
        """The latest refinement observation built (the one that triggered final closure once refinement is over)."""
        return self._pending

    @property
    def closure_trigger(self) -> str:
        """Why final closure fired ("strict", "soft", "limit"), or "" while refining / for raw execution."""
        return self._trigger

    def execute(self, proposal: GraspProposal) -> Outcome:
        """Run one complete grasp and return its outcome."""
        self.begin(proposal)
        while not self.done:
            self.step()
        return self.finish()

    # ------------------------------------------------------------------ begin
    def begin(self, proposal: GraspProposal) -> Observation | None:
        """Validate, move to the pre-grasp, approach; return the first observation (None for raw)."""
        self._validate(proposal)
        self._reset_episode()
        self.proposal = proposal
        self.envelope = Envelope(self.arm, proposal, self.bounds)
        self.schedule = ClosureSchedule(self.closure_cfg)
        self.builder = ObservationBuilder(self.arm.gripper_spec.max_opening_m, self.closure_cfg, self.bounds)
        self.policy.reset(proposal)
        self._opening_cmd_m = self.timing.approach_opening_m(proposal.width_m, self.arm.gripper_spec.max_opening_m)
        self.observers.episode_start(self._run_info(proposal))
        try:
            self._phase = Phase.APPROACH
            self._approach(proposal)
            self._phase = Phase.REFINE
            self.done = not self.policy.refines
            if not self.done:
                self._unwind_fingers()
                self._pending = self._observe()
                self.done = self._pending.closure.final_close
                self._trigger = self._pending.closure.trigger
            return self._pending if not self.done else None
        except (_Abort, GraspTuneError) as exc:
            self._fail(str(exc))
            return None

    def _validate(self, proposal: GraspProposal) -> None:
        if not isinstance(proposal, GraspProposal):
            raise InvalidInputError("proposal", type(proposal).__name__, "a GraspProposal")
        max_open = self.arm.gripper_spec.max_opening_m
        if proposal.width_m > max_open:
            raise InvalidInputError("width_m", proposal.width_m, f"(0, {max_open}] metres for gripper {self.arm.gripper_spec.name}")

    def _approach(self, proposal: GraspProposal) -> None:
        pre = proposal.pose @ translation(0.0, 0.0, -self.timing.pregrasp_back_m)
        self.arm.command_fingers(self._opening_cmd_m, self.grip_force_n)
        self.envelope.move_free(pre)
        self._take_tare()
        n = self._paced_ticks(self.timing.approach_s, self.timing.pregrasp_back_m)
        for k in range(1, n + 1):
            self.envelope.scripted(proposal.pose @ translation(0.0, 0.0, -self.timing.pregrasp_back_m * (1 - k / n)))
            self._sync_checked()

    def _take_tare(self) -> None:
        """The no-contact baseline at the pre-grasp pose (fingers open, 5 cm from the proposal)."""
        maps = []
        for _ in range(self.tare_frames):
            frame = self._read_tactile()
            maps.append((frame.left_m, frame.right_m))
        self.tare = ContactTare.from_maps(maps, self.area_threshold_m)

    def _read_tactile(self):
        frame = self.tactile.read()
        if not (np.all(np.isfinite(frame.left_m)) and np.all(np.isfinite(frame.right_m))):
            raise _Abort("tactile frame is not finite (NaN or inf in the indentation maps)")
        return frame

    @property
    def opening_command_m(self) -> float:
        """The finger opening (metres) the closure schedule last commanded."""
        return float(self._opening_cmd_m)

    def _unwind_fingers(self) -> None:
        """Start the closure schedule from where the fingers are when the approach left them wider than commanded.

        A proposal that is off laterally can land a finger on the object's side during the approach, which
        holds it open against its force-limited servo. Closing on from the old command would leave that finger
        preloaded: the moment refinement relieves the contact it snaps shut and flings a light object (seen
        with balls at 25 mm proposal error). Refinement needs the schedule to own the closing speed.
        """
        measured_m = float(self.arm.state().finger_width_m)
        if measured_m > self._opening_cmd_m:
            self._opening_cmd_m = min(measured_m, self.arm.gripper_spec.max_opening_m)
            self.arm.command_fingers(self._opening_cmd_m, self.grip_force_n)

    # ------------------------------------------------------------------ refinement ticks
    def _observe(self) -> Observation:
        t0 = time.perf_counter()
        frame = self._read_tactile()
        t1 = time.perf_counter()
        depth = self.camera.local_depth() if self.camera is not None else np.zeros((64, 64), np.float32)
        t2 = time.perf_counter()
        left_m, right_m = self.tare.apply(frame.left_m, frame.right_m)
        f = features(left_m, right_m, self.tare.threshold_m)
        decision = self.schedule.update(f, self._step)
        state = self.arm.state()
        obs = self.builder.build(depth_m=depth, left_m=left_m, right_m=right_m, f=f, decision=decision,
                                 residual=self.envelope.residual, opening_m=state.finger_width_m, step=self._step)
        self._obs_latency = {"tactile_s": t1 - t0, "depth_s": t2 - t1, "preprocess_s": time.perf_counter() - t2}
        return obs

    def step(self, action: np.ndarray | None = None, cue: np.ndarray | None = None) -> StepResult:
        """Apply one action (the policy's when ``action`` is None), advance one period, observe the next tick."""
        if self.done or self._pending is None:
            raise GraspTuneError("step() called with no refinement in progress (call begin() first)")
        obs, latency = self._pending, dict(self._obs_latency)
        t0 = time.perf_counter()
        if action is None:
            out = self.policy.act(obs)
            action, cue = out.action, out.cue
        t1 = time.perf_counter()
        sent = self.envelope.refine(action, obs.closure.forward_scale)
        if not sent.abort:
            self._opening_cmd_m = max(self._opening_cmd_m - obs.closure.close_increment_m, 0.0)
            self.arm.command_fingers(self._opening_cmd_m, self.grip_force_n)
        t2 = time.perf_counter()
        latency.update(policy_s=t1 - t0, command_s=t2 - t1)
        record = StepRecord(
            step=self._step, phase=Phase.REFINE, action=np.asarray(action, dtype=np.float64).reshape(-1).copy()
            if np.size(action) else np.zeros(0), sent_delta=sent.delta, residual=sent.residual,
            clip_reasons=sent.reasons, finger_width_m=float(obs.state[STATE_OPENING] * self.arm.gripper_spec.max_opening_m),
            area_left_px=obs.features.left.area_px, area_right_px=obs.features.right.area_px,
            balance=obs.features.balance, latency_s=latency, cue=cue,
            privileged=self.privileged() if self.privileged else None,
        )
        self._trace.append(record)
        self.observers.step(record)
        if sent.abort:
            self._fail(sent.abort)
            return StepResult(None, record, True)
        try:
            self._sync_checked()
            record.latency_s["sync_s"] = time.perf_counter() - t2
            self._step += 1
            self._pending = self._observe()
        except (_Abort, GraspTuneError) as exc:
            self._fail(str(exc))
            return StepResult(None, record, True)
        if self._pending.closure.final_close:
            self.done, self._trigger = True, self._pending.closure.trigger
        return StepResult(None if self.done else self._pending, record, self.done)

    # ------------------------------------------------------------------ finish
    def finish(self) -> Outcome:
        """Final closure, post-close assessment, lift, hold and the verdict."""
        if self.proposal is None:
            raise GraspTuneError("finish() called before begin()")
        if self._abort_reason:
            return self._outcome(False, self._abort_reason)
        if not self.done:
            raise GraspTuneError("finish() called while refinement is still running (step until done)")
        try:
            self._phase = Phase.FINAL_CLOSE
            self.arm.command_fingers(0.0, self.grip_force_n)
            self._hold_for(self.timing.final_close_s)
            self._phase = Phase.POST_CLOSE
            frame = self.tactile.read()
            self.post_close_features = features(*self.tare.apply(frame.left_m, frame.right_m), self.tare.threshold_m)
            self.post_close_ready = post_close_ready(self.post_close_features)
            self._phase = Phase.LIFT
            self._lift()
            self._phase = Phase.HOLD
            self._hold_for(self.timing.hold_s)
        except (_Abort, GraspTuneError) as exc:
            self._fail(str(exc))
            return self._outcome(False, self._abort_reason)
        stable, reason = self.judge()
        self._phase = Phase.DONE
        return self._outcome(bool(stable), reason)

    def _lift(self) -> None:
        start = self.arm.state().tcp_pose_base.copy()
        n = self._paced_ticks(self.timing.lift_s, self.timing.lift_m)
        for k in range(1, n + 1):
            target = start.copy()
            target[2, 3] += self.timing.lift_m * k / n  # base-frame +z
            self.envelope.scripted(target)
            self._sync_checked()

    def _hold_for(self, seconds: float) -> None:
        for _ in range(self._ticks(seconds)):
            self._sync_checked()

    # ------------------------------------------------------------------ helpers
    def _ticks(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.arm.control_period_s)))

    def _paced_ticks(self, seconds: float, distance_m: float) -> int:
        """Ticks for a scripted motion: the nominal duration, stretched to the arm's speed limit if it has one
        (the UR5e moves at 0.012 m/s, so its 10 cm lift takes ~8 s instead of 1 s)."""
        speed = self.arm.scripted_speed_m_s  # ArmBackend protocol: None for an arm without a speed limit
        n = self._ticks(seconds)
        if speed:
            n = max(n, int(np.ceil(distance_m / speed / self.arm.control_period_s)))
        return n

    def _sync_checked(self) -> None:
        self.arm.sync()
        self._tick += 1
        if self.observers.wants("grasptune_tick"):
            self.observers.tick(TickInfo(self._tick, self._phase, self.envelope.residual.copy(), self._outcome_trigger(),
                                         bool(self.policy.refines), self._pending))
        fault = self.arm.state().fault
        if fault:
            raise _Abort(f"arm fault: {fault}")

    def _fail(self, reason: str) -> None:
        self._abort_reason = f"aborted in {self._phase.value}: {reason}"
        self.done = True
        try:
            self.arm.stop()
        except Exception as exc:  # stopping must never mask the original reason
            self._abort_reason += f" (stop also failed: {exc})"

    def _outcome(self, stable: bool, reason: str) -> Outcome:
        outcome = Outcome(
            stable_hold=stable, phase=self._phase, refinement_steps=len(self._trace), reason=reason,
            trace=tuple(self._trace), final_residual=self.envelope.residual.copy(), held_s=self.timing.hold_s if stable else 0.0,
            final_close_trigger=self._outcome_trigger(), post_close_ready=self.post_close_ready,
        )
        self.observers.episode_end(outcome)
        return outcome

    def _outcome_trigger(self) -> str:
        return self._trigger if self.policy.refines else "raw"

    def _run_info(self, proposal: GraspProposal) -> RunInfo:
        spec = self.arm.gripper_spec
        return RunInfo(proposal=proposal, arm=component_name(self.arm), tactile=component_name(self.tactile),
                       camera=None if self.camera is None else component_name(self.camera),
                       policy=component_name(self.policy), refines=bool(self.policy.refines), gripper=spec.name,
                       max_opening_m=float(spec.max_opening_m), control_period_s=float(self.arm.control_period_s),
                       grip_force_n=self.grip_force_n, timing=self.timing)
